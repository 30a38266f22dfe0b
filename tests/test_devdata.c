/* The full pipeline, with real COLMAP, on the rendered development captures in
 * ../shared/dev-data (Blender Cycles, GGX). Skipped, with a message, when they are absent. */
#include "testeval.h"

#include "io/cv.h"
#include "io/exr.h"
#include "io/fs.h"
#include "io/json.h"
#include "core/status.h"

#include <sys/wait.h>

#define DEV JM_SOURCE_DIR "/../shared/dev-data"

static char tmp[256];

static int have_dev(void) { return jm_is_dir(DEV "/dev_bulb_slate") && jm_is_dir(DEV "/dev_pair_switch"); }
#define NEED_DEV()                                                                                                \
    do {                                                                                                          \
        if (!have_dev()) jm_test_skip("%s not found (these tests need the development captures beside the checkout)", DEV); \
    } while (0)

static int run(const char *args)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s/jolimas %s -q > %s/log.txt 2>&1", JM_BINARY_DIR, args, tmp);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static double num(const json_t *o, const char *path)
{
    double v = jm_json_num(o, path);
    if (isnan(v)) fail_msg("eval.json: %s is not a number", path);
    return v;
}

/* Poses (all registered, median rotation / centre error, plane normal) and detection. */
static void check_poses_detection(const char *cap, const json_t *r)
{
    double mc = num(r, "poses.centre_error_median_m"), ext = num(r, "poses.extent_m"), mr = num(r, "poses.rotation_error_median_deg");
    double nerr = num(r, "plane_normal_error_deg");
    print_message("%s: %.0f/%.0f registered, centre error median %.2f mm (%.3f %% of %.2f m), rotation median %.3f deg, plane normal %.3f deg\n",
                  cap, num(r, "poses.registered"), num(r, "poses.frames"), 1000 * mc, 100 * mc / ext, ext, mr, nerr);
    assert_true(num(r, "poses.registered") == num(r, "poses.frames"));
    assert_true(mr <= 0.2);
    assert_true(mc <= 0.01 * ext);
    assert_true(nerr <= 0.5);
    double mi = num(r, "detect.iou_median"), found = num(r, "detect.highlights_found"), total = num(r, "detect.highlights_total");
    double falsef = num(r, "detect.frames_with_false_blob"), n = num(r, "detect.frames");
    print_message("%s: detection median IoU %.3f, highlights >= 200 px found %.0f/%.0f, frames with a false blob %.0f/%.0f "
                  "(threshold baseline: IoU %.3f, false blobs in %.0f frames)\n",
                  cap, mi, found, total, falsef, n, num(r, "baseline.iou_median"), num(r, "baseline.frames_with_false_blob"));
    assert_true(mi >= 0.70);
    assert_true(found >= 0.95 * total);
    assert_true(falsef <= 0.05 * n);
}

static const json_t *light(const json_t *r, int truth)
{
    return json_array_get(json_object_get(json_object_get(r, "lights"), "per_light"), (size_t)truth);
}

static void test_bulb_slate_holdout(void **s)
{
    (void)s;
    NEED_DEV();
    jm_test_tmpdir(tmp, sizeof tmp);
    char ws[512], args[2048];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    const char *cap = DEV "/dev_bulb_slate";
    snprintf(args, sizeof args, "run %s/capture.mp4 -o %s --set quadrics.fit_frames=1-21 --set export.formats=colmap,nerfstudio,undistorted", cap, ws);
    assert_int_equal(run(args), 0);
    json_t *r = jm_test_eval(tmp, ws, cap);
    check_poses_detection(cap, r);
    /* held-out frames 22-30: IoU with the true mask, coverage of radiance >= 1 */
    const json_t *l = light(r, 0);
    double err = num(l, "centre_error_m"), mi = num(l, "unfitted.iou_median"), mc = num(l, "unfitted.coverage_radiance1_median");
    double ok = num(l, "state_correct"), n = num(l, "state_frames");
    print_message("dev_bulb_slate, fit 1-21: light error %.1f cm, held-out IoU median %.3f over %.0f frames, coverage of radiance >= 1 "
                  "median %.3f, state %.0f/%.0f; cleaned PSNR %.1f dB (plain inpainting %.1f dB)\n",
                  100 * err, mi, num(l, "unfitted.frames"), mc, ok, n, num(r, "cleaned.psnr_cleaned_db"), num(r, "cleaned.psnr_inpaint_db"));
    assert_int_equal((int)num(r, "lights.reconstructed"), 1);
    assert_true(err <= 0.05);
    assert_int_equal((int)num(l, "unfitted.frames"), 9);
    assert_true(mi >= 0.75);
    assert_true(mc >= 0.95);
    assert_true(ok >= 0.95 * n);
    assert_true(num(r, "cleaned.psnr_cleaned_db") > num(r, "cleaned.psnr_inpaint_db"));
    json_decref(r);
    /* the EXR of video frame 25 (index 24 at 10 fps) carries its source frame and time */
    char p[1024];
    double v;
    snprintf(p, sizeof p, "%s/exr/frame_000025.exr", ws);
    assert_int_equal(jm_exr_read_attr_num(p, "jolimas/sourceFrame", JM_EXR_INT, &v), 0);
    assert_true(v == 24);
    assert_int_equal(jm_exr_read_attr_num(p, "jolimas/time", JM_EXR_DOUBLE, &v), 0);
    assert_true(fabs(v - 2.4) < 1e-9);
    /* the undistorted layout: a mask per frame, the size of COLMAP's undistorted image, 0 = specular */
    long specular = 0;
    for (int f = 1; f <= 30; f++) {
        jm_image m, im;
        snprintf(p, sizeof p, "%s/dense/masks/frame_%06d.png.png", ws, f);
        assert_int_equal(jm_image_read(p, 1, 0, &m), 0);
        snprintf(p, sizeof p, "%s/dense/images/frame_%06d.png", ws, f);
        assert_int_equal(jm_image_read(p, 3, 0, &im), 0);
        assert_int_equal(m.width, im.width);
        assert_int_equal(m.height, im.height);
        for (size_t q = 0; q < (size_t)m.width * m.height; q++) {
            assert_true(m.data[q] == 0 || m.data[q] == 255);
            specular += m.data[q] == 0;
        }
        jm_image_free(&m), jm_image_free(&im);
    }
    print_message("dev_bulb_slate: 30 undistorted masks, %ld specular pixels\n", specular);
    assert_true(specular > 30 * 500);
    jm_remove_tree(tmp);
}

/* The switching capture, also fitted on frames 1-21: the bulb (off in 13-19) and the 1 m tube. */
static void test_pair_switch(void **s)
{
    (void)s;
    NEED_DEV();
    jm_test_tmpdir(tmp, sizeof tmp);
    char ws[512], args[2048];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    const char *cap = DEV "/dev_pair_switch";
    snprintf(args, sizeof args, "run %s/images -o %s --set quadrics.fit_frames=1-21", cap, ws);
    assert_int_equal(run(args), 0);
    json_t *r = jm_test_eval(tmp, ws, cap);
    check_poses_detection(cap, r);
    assert_int_equal((int)num(r, "lights.reconstructed"), 2);
    static const char *const names[] = {"bulb", "tube"};
    for (int k = 0; k < 2; k++) {
        const json_t *l = light(r, k);
        double err = num(l, "centre_error_m"), mi = num(l, "unfitted.iou_median"), mc = num(l, "unfitted.coverage_radiance1_median");
        double ok = num(l, "state_correct"), n = num(l, "state_frames");
        print_message("dev_pair_switch, fit 1-21: %s error %.1f cm, IoU median %.3f fitted / %.3f on %.0f other frames, coverage of "
                      "radiance >= 1 median %.3f, state %.0f/%.0f\n",
                      names[k], 100 * err, num(l, "fit.iou_median"), mi, num(l, "unfitted.frames"), mc, ok, n);
        assert_true(err <= 0.05);
        assert_true(mi >= 0.75);
        assert_true(mc >= 0.95);
        assert_true(ok >= 0.95 * n);
    }
    print_message("dev_pair_switch: cleaned PSNR %.1f dB (plain inpainting %.1f dB)\n", num(r, "cleaned.psnr_cleaned_db"),
                  num(r, "cleaned.psnr_inpaint_db"));
    assert_true(num(r, "cleaned.psnr_cleaned_db") > num(r, "cleaned.psnr_inpaint_db"));
    json_decref(r);
    jm_remove_tree(tmp);
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_bulb_slate_holdout), cmocka_unit_test(test_pair_switch)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
