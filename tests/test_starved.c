/* Issue 36: a model COLMAP builds that holds a small share of the capture is no model of it. The
 * generator's granite table, 16 frames, of which frames 5-16 are replaced by noise (nothing in
 * them matches anything): the plane tracks through frames 1-4 only, COLMAP's own matching
 * registers those 4, and the run stops with exit 4 and one line naming the share (before: exit 0,
 * "12 of 16 frames not registered", and every later stage built on 4 frames). With
 * sfm.min_registered_share = 0.25 the same model passes the share and the run goes on. Real COLMAP. */
#include "testutil.h"

#include "core/rng.h"
#include "io/cv.h"
#include "io/fs.h"
#include "synth_scene.h"

static char tmp[256], cap[512];

static int setup(void **s)
{
    (void)s;
    if (system("command -v colmap > /dev/null") != 0) return 0;
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(cap, sizeof cap, "%s/starved", tmp);
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = 16;
    if (jm_synth_render(&o, cap)) return -1;
    jm_rng r;
    jm_rng_seed(&r, 7);
    jm_image img;
    if (jm_image_alloc(&img, o.width, o.height, 3)) return -1;
    for (int f = 5; f <= o.frames; f++) {
        for (size_t q = 0; q < (size_t)img.height * img.stride; q++) {
            double v = 90 + 25 * jm_rng_normal(&r);
            img.data[q] = (unsigned char)(v < 0 ? 0 : v > 255 ? 255 : v);
        }
        char p[700];
        snprintf(p, sizeof p, "%s/images/frame_%04d.png", cap, f);
        if (jm_image_write(p, &img)) return -1;
    }
    jm_image_free(&img);
    return 0;
}

static int teardown(void **s)
{
    (void)s;
    if (tmp[0]) jm_remove_tree(tmp);
    return 0;
}

static void test_quarter_registered_is_refused(void **s)
{
    (void)s;
    if (!tmp[0]) jm_test_skip("colmap is not installed");
    char args[2048], err[4096], ws[600], p[700];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    snprintf(args, sizeof args, "run %s/images -o %s --until plane -q", cap, ws);
    int ec = jm_test_jolimas(tmp, NULL, args, err, sizeof err);
    if (ec != 4) fail_msg("exit %d, want 4: %s", ec, err);
    const char *line = strstr(err, "jolimas: error: ");
    if (!line || !strstr(line, "the reconstruction fails its check: it registers 4 of 16 keyframes (sfm.min_registered_share = 50%)"))
        fail_msg("%s", err);
    assert_ptr_equal(strchr(line, '\n'), err + strlen(err) - 1); /* one line, the last */
    snprintf(p, sizeof p, "%s/sparse", ws);
    assert_false(jm_is_dir(p)); /* no partial output */
    snprintf(p, sizeof p, "%s/plane.json", ws);
    assert_false(jm_is_file(p));
    /* the line names the database the refused model was built from, kept under logs/ */
    snprintf(p, sizeof p, "%s/logs/database.db: the reconstruction fails", ws);
    if (!strstr(line, p)) fail_msg("%s", line);
    snprintf(p, sizeof p, "%s/logs/database.db", ws);
    assert_true(jm_is_file(p));

    /* a quarter allowed: the same 4 frames pass the share, and the others are named unregistered */
    snprintf(args, sizeof args, "run %s/images -o %s --until sfm --set sfm.min_registered_share=0.25", cap, ws);
    ec = jm_test_jolimas(tmp, NULL, args, err, sizeof err);
    if (ec != 0) fail_msg("with a quarter allowed: exit %d: %s", ec, err);
    assert_non_null(strstr(err, "sfm: 12 of 16 frames not registered"));
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_quarter_registered_is_refused)};
    return cmocka_run_group_tests(tests, setup, teardown);
}
