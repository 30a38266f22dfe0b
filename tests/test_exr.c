#include "testutil.h"

#include "io/exr.h"
#include "io/fs.h"
#include "core/status.h"

static char dir[256];

static void test_roundtrip_channels_and_attributes(void **s)
{
    (void)s;
    jm_test_tmpdir(dir, sizeof dir);
    enum { W = 37, H = 45 }; /* a 32-line PIZ chunk and a shorter one */
    static float r[W * H], g[W * H], m[W * H], l0[W * H], l10[W * H];
    static uint16_t l10h[W * H]; /* light_10 handed over as HALF bits */
    for (int i = 0; i < W * H; i++) {
        r[i] = (float)(i % 7) * 0.125f; /* exactly representable in HALF */
        g[i] = (float)(i % 3) * 0.5f;
        m[i] = (i % 5 == 0) ? 1.0f : 0.0f;
        l0[i] = (i % 2) ? 1.0f : 0.0f;
        l10[i] = (float)(i % 9) * 0.25f - 0.5f;
        l10h[i] = jm_exr_half(l10[i]);
    }
    /* the HALF patterns IEEE 754 binary16 gives these values, rounding to even */
    assert_int_equal(jm_exr_half(1.0f), 0x3c00);
    assert_int_equal(jm_exr_half(-0.5f), 0xb800);
    assert_int_equal(jm_exr_half(0.0f), 0);
    assert_int_equal(jm_exr_half(65504.0f), 0x7bff);
    assert_int_equal(jm_exr_half(1.0f + 1.0f / 2048), 0x3c00); /* a tie: to the even mantissa */
    assert_int_equal(jm_exr_half(1.0f + 3.0f / 2048), 0x3c02);
    jm_exr_plane pl[5] = {{"R", r, NULL}, {"G", g, NULL}, {"detect.Y", m, NULL}, {"light_0.Y", l0, NULL}, {"light_10.Y", NULL, l10h}};
    jm_exr_attr at[4] = {{.name = "jolimas/lights", .type = JM_EXR_STRING, .s = "{\"lights\": []}"},
                         {.name = "jolimas/camFromWorld", .type = JM_EXR_M44D, .m = {0.1, 0.2, 0.3, 1.0 / 3.0, 1, 2, 3, 4, 5, 6, 7, 8, 0, 0, 0, 1}},
                         {.name = "jolimas/frame", .type = JM_EXR_INT, .i = 12},
                         {.name = "jolimas/time", .type = JM_EXR_DOUBLE, .m = {2.4000000000000004}}};
    char path[512];
    snprintf(path, sizeof path, "%s/f.exr", dir);
    assert_int_equal(jm_exr_write(path, W, H, pl, 5, at, 4, JM_EXR_PIZ), 0);
    /* no temp file left, only the target */
    char cmd[600];
    snprintf(cmd, sizeof cmd, "test \"$(ls -A %s)\" = f.exr", dir);
    assert_int_equal(system(cmd), 0);
    jm_exr_image img;
    assert_int_equal(jm_exr_read(path, 0, &img), 0);
    assert_int_equal(img.width, W);
    assert_int_equal(img.height, H);
    assert_int_equal(img.nchannels, 5);
    /* stored in sorted order */
    const char *order[5] = {"G", "R", "detect.Y", "light_0.Y", "light_10.Y"};
    for (int c = 0; c < 5; c++) assert_string_equal(img.names[c], order[c]);
    for (int c = 0; c < 5; c++) {
        const float *got = jm_exr_channel(&img, pl[c].name);
        assert_non_null(got);
        assert_memory_equal(got, pl[c].data ? pl[c].data : l10, sizeof(float) * W * H);
    }
    assert_null(jm_exr_channel(&img, "B"));
    jm_exr_free(&img);
    char *sbuf;
    assert_int_equal(jm_exr_read_attr_string(path, "jolimas/lights", &sbuf), 0);
    assert_string_equal(sbuf, "{\"lights\": []}");
    free(sbuf);
    double M[16];
    assert_int_equal(jm_exr_read_attr_num(path, "jolimas/camFromWorld", JM_EXR_M44D, M), 0);
    assert_memory_equal(M, at[1].m, sizeof M);
    assert_int_equal(jm_exr_read_attr_num(path, "nope", JM_EXR_M44D, M), JM_ERR_INPUT);
    double v;
    assert_int_equal(jm_exr_read_attr_num(path, "jolimas/time", JM_EXR_DOUBLE, &v), 0);
    assert_true(v == 2.4000000000000004);
    assert_int_equal(jm_exr_read_attr_num(path, "jolimas/frame", JM_EXR_INT, &v), 0);
    assert_true(v == 12);
    assert_int_equal(jm_exr_read_attr_num(path, "jolimas/frame", JM_EXR_DOUBLE, &v), JM_ERR_INPUT); /* an int, not a double */
    /* too large for the reader's limit: refused before allocating */
    assert_int_equal(jm_exr_read(path, 16, &img), JM_ERR_INPUT);
    jm_remove_tree(dir);
}

static void test_bad_files(void **s)
{
    (void)s;
    jm_test_tmpdir(dir, sizeof dir);
    char path[512];
    snprintf(path, sizeof path, "%s/bad.exr", dir);
    jm_test_write(path, "not an exr file at all");
    jm_exr_image img;
    assert_int_equal(jm_exr_read(path, 0, &img), JM_ERR_INPUT);
    assert_non_null(strstr(jm_last_error(), path));
    float d[4] = {0};
    jm_exr_plane pl[1] = {{"Y", d, NULL}};
    assert_int_equal(jm_exr_write("/nonexistent-jm/x.exr", 2, 2, pl, 1, NULL, 0, JM_EXR_PIZ), JM_ERR_IO);
    assert_non_null(strstr(jm_last_error(), "/nonexistent-jm/x.exr: cannot create"));
    jm_remove_tree(dir);
}

/* A data window smaller than the image: only its pixels are stored (each compression), readers
 * get the whole display window with 0 outside it, and exrheader reports both windows. */
static void test_data_window(void **s)
{
    (void)s;
    jm_test_tmpdir(dir, sizeof dir);
    enum { W = 50, H = 70 };
    static float y[W * H], want[W * H];
    const int win[4] = {7, 33, 41, 68}; /* a chunk of 32 lines that starts at line 33 */
    for (int i = 0; i < W * H; i++) {
        const int px = i % W, py = i / W, in = px >= win[0] && px <= win[2] && py >= win[1] && py <= win[3];
        y[i] = (float)(1 + i % 11) * 0.25f; /* non-zero everywhere: what lies outside must not be stored */
        want[i] = in ? y[i] : 0.0f;
    }
    jm_exr_plane pl[1] = {{"spec.Y", y, NULL}};
    char path[512], cmd[700];
    for (int c = JM_EXR_PIZ; c <= JM_EXR_NONE; c++) {
        snprintf(path, sizeof path, "%s/w%d.exr", dir, c);
        assert_int_equal(jm_exr_write_window(path, W, H, win, pl, 1, NULL, 0, c), 0);
        jm_exr_image img;
        assert_int_equal(jm_exr_read(path, 0, &img), 0);
        assert_int_equal(img.width, W);
        assert_int_equal(img.height, H);
        assert_memory_equal(jm_exr_channel(&img, "spec.Y"), want, sizeof want);
        jm_exr_free(&img);
    }
    snprintf(cmd, sizeof cmd, "exrheader %s | grep -q 'dataWindow (type box2i): (7 33) - (41 68)' && exrheader %s | grep -q 'displayWindow (type box2i): (0 0) - (49 69)'", path, path);
    assert_int_equal(system(cmd), 0);
    /* a window beyond the image is refused, and nothing is written */
    const int out[4] = {0, 0, W, H - 1};
    snprintf(path, sizeof path, "%s/bad.exr", dir);
    assert_int_equal(jm_exr_write_window(path, W, H, out, pl, 1, NULL, 0, JM_EXR_PIZ), JM_ERR_INTERNAL);
    assert_non_null(strstr(jm_last_error(), "data window (0, 0)-(50, 69) not in the 50x70 image"));
    assert_false(jm_is_file(path));
    snprintf(cmd, sizeof cmd, "test \"$(ls -A %s | wc -l)\" = 5", dir); /* nor a temp file left */
    assert_int_equal(system(cmd), 0);
    jm_remove_tree(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_roundtrip_channels_and_attributes), cmocka_unit_test(test_bad_files), cmocka_unit_test(test_data_window)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
