/* io/image.c: PNG writing, read back by OpenCV (what COLMAP and our stages read with). */
#include "testutil.h"

#include "io/cv.h"
#include "io/fs.h"
#include "io/image.h"
#include "core/status.h"

static char tmp[64];

/* An image with every byte value in every channel, odd width (rows not 4-byte aligned). */
static void pattern(jm_image *im, int channels)
{
    assert_int_equal(jm_image_alloc(im, 257, 31, channels), 0);
    for (int y = 0; y < im->height; y++)
        for (size_t x = 0; x < im->stride; x++) im->data[(size_t)y * im->stride + x] = (unsigned char)(x * 7 + y * 13 + (x % 3) * 101);
}

static void test_round_trip(void **s)
{
    (void)s;
    char p[256];
    jm_test_tmpdir(tmp, sizeof tmp);
    static const int levels[] = {0, 1, 9};
    for (int c = 1; c <= 3; c += 2)
        for (int k = 0; k < 3; k++) {
            int level = levels[k];
            jm_image im, back;
            pattern(&im, c);
            snprintf(p, sizeof p, "%s/l%d_c%d.png", tmp, level, c);
            FILE *f = fopen(p, "wb");
            assert_non_null(f);
            assert_int_equal(jm_png_write(f, p, &im, level), 0);
            assert_int_equal(fclose(f), 0);
            assert_int_equal(jm_image_read(p, c, 0, &back), 0);
            assert_int_equal(back.width, im.width);
            assert_int_equal(back.height, im.height);
            assert_memory_equal(back.data, im.data, im.stride * (size_t)im.height);
            jm_image_free(&back);
            jm_image_free(&im);
        }
    /* jm_image_write (temp file, then rename): the same bytes back */
    jm_image im, back;
    pattern(&im, 3);
    snprintf(p, sizeof p, "%s/w.png", tmp);
    assert_int_equal(jm_image_write(p, &im), 0);
    assert_int_equal(jm_image_read(p, 3, 0, &back), 0);
    assert_memory_equal(back.data, im.data, im.stride * (size_t)im.height);
    jm_image_free(&back);
    jm_image_free(&im);
    assert_int_equal(jm_remove_tree(tmp), 0);
}

/* A full device: JM_ERR_IO and a message naming the file. */
static void test_write_error(void **s)
{
    (void)s;
    jm_image im;
    pattern(&im, 3);
    FILE *f = fopen("/dev/full", "wb");
    if (!f) jm_test_skip("/dev/full cannot be opened");
    assert_int_equal(jm_png_write(f, "/dev/full", &im, 0), JM_ERR_IO);
    fclose(f);
    assert_non_null(strstr(jm_last_error(), "/dev/full: cannot write PNG: "));
    jm_image_free(&im);
}

/* jm_cv_dilate_disc against the definition: a pixel is set iff some set pixel's centre lies
 * within the radius of its centre; at the border, and with an empty mask. */
static void test_dilate_disc(void **s)
{
    (void)s;
    jm_image m;
    enum { W = 61, H = 47 };
    static const int set[][2] = {{30, 20}, {0, 0}, {60, 46}, {45, 10}, {31, 20}};
    static const double radii[] = {0.5, 1, 3.2, 7, 12.5};
    for (size_t r = 0; r < sizeof radii / sizeof *radii; r++) {
        assert_int_equal(jm_image_alloc(&m, W, H, 1), 0);
        for (size_t k = 0; k < sizeof set / sizeof *set; k++) m.data[set[k][1] * W + set[k][0]] = 255;
        assert_int_equal(jm_cv_dilate_disc(&m, radii[r]), 0);
        long on = 0;
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                int want = 0;
                for (size_t k = 0; k < sizeof set / sizeof *set; k++) {
                    double dx = x - set[k][0], dy = y - set[k][1];
                    want |= dx * dx + dy * dy <= radii[r] * radii[r];
                }
                if (m.data[y * W + x] != (want ? 255 : 0)) fail_msg("radius %g: pixel (%d, %d) is %d", radii[r], x, y, m.data[y * W + x]);
                on += want;
            }
        assert_true(on >= 5);
        jm_image_free(&m);
    }
    assert_int_equal(jm_image_alloc(&m, W, H, 1), 0); /* nothing set: nothing to grow */
    assert_int_equal(jm_cv_dilate_disc(&m, 10), 0);
    for (int q = 0; q < W * H; q++) assert_int_equal(m.data[q], 0);
    jm_image_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_dilate_disc),
        cmocka_unit_test(test_write_error),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
