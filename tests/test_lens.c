/* Issue 36: the lens a phone names in its clip's metadata (the QuickTime key an iPhone writes, its
 * 35 mm equivalent) is a witness of the focal length, not where COLMAP starts (on dev_phone_panel's
 * clip every start near the truth made the guided model register 3-6 of 45 keyframes, against 45
 * from COLMAP's own start). A 20-frame generator walk (640x480, f 500 px) encoded by the real ffmpeg
 * with the key set 15 % long (a stabilised clip's crop, or a wrong lens): plane.json and the
 * check's line carry the metadata's focal in pixels (the frame's diagonal against 35 mm film's
 * 43.27 mm), COLMAP's own estimate is untouched (within 2 % of the truth), and a refusal that asks
 * for the intrinsics names the value to give. Real COLMAP. */
#include "testutil.h"

#include "core/status.h"
#include "io/fs.h"
#include "io/json.h"
#include "io/stream.h"
#include "sfm/colmap_model.h"
#include "synth_scene.h"

#include <math.h>

static char tmp[256], err[8192];

JM_TEST_TMPDIR_FIXTURES(tmp)

static void test_lens_metadata_is_a_witness(void **s)
{
    (void)s;
    if (system("command -v colmap > /dev/null && command -v ffmpeg > /dev/null") != 0) jm_test_skip("colmap or ffmpeg is not installed");
    char cap[512], v[600], ws[600], cmd[2048], p[700], args[2048], want[512];
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    snprintf(v, sizeof v, "%s/walk.mp4", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = 20;
    if (jm_synth_render(&o, cap)) fail_msg("%s", jm_last_error());
    const double meta = 1.15 * o.focal, f35 = meta * hypot(36, 24) / hypot(o.width, o.height);
    snprintf(cmd, sizeof cmd,
             "ffmpeg -loglevel error -y -framerate 30 -i %s/images/frame_%%04d.png -c:v libx264 -crf 18 -pix_fmt yuv420p "
             "-movflags use_metadata_tags -metadata " JM_FOCAL_35MM_KEY "=%.4fmm %s",
             cap, f35, v);
    assert_int_equal(system(cmd), 0);
    snprintf(args, sizeof args, "run %s -o %s --until plane", v, ws);
    int ec = jm_test_jolimas(tmp, NULL, args, err, sizeof err);
    if (ec) fail_msg("exit %d: %s", ec, err);
    const char *at = strstr(err, "(the homographies say ");
    assert_non_null(at);
    assert_non_null(strstr(at, "; the clip's metadata 575.0 px), distortion up to "));
    json_t *pj;
    snprintf(p, sizeof p, "%s/plane.json", ws);
    assert_int_equal(jm_json_load(p, &pj), 0);
    assert_near(jm_json_num(pj, "check.focal_metadata_px"), meta, 0.01);
    json_decref(pj);
    jm_colmap_model m;
    snprintf(p, sizeof p, "%s/sparse", ws);
    if (jm_colmap_read(p, &m)) fail_msg("%s", jm_last_error());
    assert_int_equal(m.ncameras, 1);
    const double f = m.cameras[0].params[0], cx = m.cameras[0].params[1], cy = m.cameras[0].params[2];
    if (fabs(f / o.focal - 1) > 0.02) fail_msg("focal %.1f px, truth %.1f", f, o.focal);
    jm_colmap_free(&m);
    /* a check made to fail (no estimate is known to 0.01 %) asks for the intrinsics with the lens's */
    snprintf(args, sizeof args, "run %s -o %s --from plane --until plane -q --set plane.max_focal_disagreement=0.0001", v, ws);
    ec = jm_test_jolimas(tmp, NULL, args, err, sizeof err);
    if (ec != 4) fail_msg("exit %d, want 4: %s", ec, err);
    snprintf(want, sizeof want, "give the camera's intrinsics in sfm.camera_params (the clip's metadata names a %.1f mm lens, 35 mm equivalent: "
             "e.g. sfm.camera_params = 575.000,%.3f,%.3f,0.000)\n", f35, cx, cy);
    if (!strstr(err, want)) fail_msg("the refusal lacks '%s': %s", want, err);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test_setup_teardown(test_lens_metadata_is_a_witness, setup, teardown)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
