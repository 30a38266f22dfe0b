/* Poses on a tiled floor (issue 14): a brick-pattern table with two boxes, real COLMAP.
 * - COLMAP's own SIFT matching: most verified matches have slipped by a period of the pattern
 *   (measured against the homography the true poses induce), the model is wrong, and the
 *   reconstruction check (the view check of the sfm stage, or the matches' check of the plane
 *   stage) stops the run with exit 4;
 * - the default (SIFT matching guided by the tracked plane homographies): >= 90 % of the verified
 *   matches agree with the true homography, rotations within 0.2 deg, focal within 2 %;
 * - a wrong focal length imposed through sfm.camera_params: the check rejects the model;
 * - the focal recheck: the focal length the plane's homographies imply is within 2 % of the truth,
 *   and COLMAP runs again with it held fixed (sfm.focal_recheck = 0: always, so that the rerun
 *   does not depend on how far COLMAP's own estimate drifts in this run). */
#include "testutil.h"

#include "core/status.h"
#include "io/cv.h"
#include "io/fs.h"
#include "io/json.h"
#include "pipeline/eval/eval.h"
#include "sfm/check.h"
#include "synth_scene.h"

static char tmp[256], cap[512];

static int setup(void **s)
{
    (void)s;
    if (system("command -v colmap > /dev/null") != 0) return 0;
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(cap, sizeof cap, "%s/bricks", tmp);
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = 40, o.bricks = 1, o.boxes = 2;
    return jm_synth_render(&o, cap) ? -1 : 0;
}

static int teardown(void **s)
{
    (void)s;
    if (tmp[0]) jm_remove_tree(tmp);
    return 0;
}

/* Median over image pairs of the share of ws's verified matches that the true poses' plane
 * homography transfers within 3 px (a model the sfm stage refused keeps its database in logs/);
 * *own: the median share the pairs' own best homographies fit. */
static double true_agreement(const char *ws, double *own)
{
    char db[700], gt[700];
    snprintf(db, sizeof db, "%s/sfm/database.db", ws);
    if (!jm_is_file(db)) snprintf(db, sizeof db, "%s/logs/database.db", ws); /* the sfm stage refused the model */
    snprintf(gt, sizeof gt, "%s/gt", cap);
    jm_colmap_db d;
    jm_colmap_model m;
    if (jm_colmap_db_read(db, 0, &d) || jm_colmap_read(gt, &m)) fail_msg("%s", jm_last_error());
    jm_plane z0 = {{0, 0, 1}, 0, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0, 0, 0};
    jm_plane_agreement a;
    assert_int_equal(jm_plane_agreement_measure(&d, &m, &z0, 3, &a), 0);
    jm_colmap_db_free(&d);
    jm_colmap_free(&m);
    print_message("%s: %zu pairs, %.1f%% of %zu verified matches agree with the true homography (pair median %.1f%%; their own best "
                  "homographies %.1f%%)\n",
                  ws, a.pairs, 100 * a.fraction, a.matches, 100 * a.pair_median, 100 * a.own_median);
    assert_true(a.pairs > 100);
    *own = a.own_median;
    return a.pair_median;
}

/* jolimas run on the capture into ws with `set`; its exit code, its messages in err. */
static int run_ws(const char *ws, const char *set, char *err, size_t n)
{
    char args[2048];
    snprintf(args, sizeof args, "run %s/images -o %s --until plane %s -q", cap, ws, set);
    return jm_test_jolimas(tmp, NULL, args, err, n);
}

static void run_expect(const char *ws, const char *set, int want, char *err, size_t n)
{
    int ec = run_ws(ws, set, err, n);
    if (ec != want) fail_msg("jolimas run into %s %s: exit %d, want %d: %s", ws, set, ec, want, err);
}

static void test_sift_slips_and_is_caught(void **s)
{
    (void)s;
    if (!tmp[0]) jm_test_skip("colmap is not installed");
    char ws[600], err[4096], p[700];
    snprintf(ws, sizeof ws, "%s/ws_sift", tmp);
    int ec = run_ws(ws, "--set sfm.features=sift", err, sizeof err), unreg = 0;
    /* COLMAP does not give the same model twice here (not even on one thread): in one CI run of
     * 2026-12-22 its mapper kept 3 of the 40 frames, which no check has a reason to refuse. A
     * model that small is not the slip this test is about; a large one must be refused. */
    if (ec == 0 && sscanf(strstr(err, "sfm: ") ? strstr(err, "sfm: ") : "", "sfm: %d of 40 frames not registered", &unreg) == 1 && unreg >= 30) {
        print_message("COLMAP's SIFT model holds %d of 40 frames this time (reported, not refused)\n", 40 - unreg);
        return;
    }
    if (ec != 4) fail_msg("jolimas run into %s with sfm.features=sift: exit %d, want 4: %s", ws, ec, err);
    const char *line = strstr(err, "jolimas: error: ");
    /* the view check (sfm) or the matches' check (plane) refuses it */
    if (!line || !strstr(line, "the reconstruction fails its")) fail_msg("%s", err);
    assert_ptr_equal(strchr(line, '\n'), err + strlen(err) - 1); /* one line, the last */
    snprintf(p, sizeof p, "%s/plane.json", ws);
    assert_false(jm_is_file(p));
    /* slipped matches fit no one homography either (the check's message says so): a third of a
     * pair's matches off any plane, on a floor with two small boxes */
    double own;
    assert_true(true_agreement(ws, &own) < 0.7);
    assert_true(own < 0.9);
}

static void test_guided_holds(void **s)
{
    (void)s;
    if (!tmp[0]) jm_test_skip("colmap is not installed");
    char ws[600], err[4096], p[700];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    run_expect(ws, "", 0, err, sizeof err);
    double own;
    assert_true(true_agreement(ws, &own) >= 0.9);
    assert_true(own >= 0.9); /* the plane's matches: the pairs' own homographies fit them as the true poses' does */
    json_t *r, *pj;
    assert_int_equal(jm_eval(ws, cap, &r), 0);
    double rot = jm_json_num(r, "poses.rotation_error_median_deg"), fe = jm_json_num(r, "focal_error_pct");
    print_message("rotation median %.3f deg, focal %+.2f%%, normal %.3f deg\n", rot, fe, jm_json_num(r, "plane_normal_error_deg"));
    assert_true(rot <= 0.2);
    assert_true(fabs(fe) <= 2);
    json_decref(r);
    snprintf(p, sizeof p, "%s/plane.json", ws);
    assert_int_equal(jm_json_load(p, &pj), 0);
    assert_true(json_is_true(json_object_get(json_object_get(pj, "check"), "passed")));
    assert_true(jm_json_num(pj, "check.agreement_pair_median") >= 0.7);
    json_decref(pj);
}

static void test_wrong_focal_is_rejected(void **s)
{
    (void)s;
    if (!tmp[0]) jm_test_skip("colmap is not installed");
    char ws[600], err[4096];
    snprintf(ws, sizeof ws, "%s/ws_focal", tmp);
    run_expect(ws, "--set sfm.camera_params=350,320,240,0", 4, err, sizeof err);
    assert_non_null(strstr(err, "the reconstruction fails its check"));
    assert_non_null(strstr(err, "focal 350.0 px"));
}

static void test_focal_recheck_reruns(void **s)
{
    (void)s;
    if (!tmp[0]) jm_test_skip("colmap is not installed");
    char ws[600], err[4096], args[2048], p[700];
    snprintf(ws, sizeof ws, "%s/ws_recheck", tmp);
    snprintf(args, sizeof args, "run %s/images -o %s --until plane --set sfm.focal_recheck=0 -q", cap, ws);
    int ec = jm_test_jolimas(tmp, NULL, args, err, sizeof err);
    if (ec != 0) fail_msg("exit %d: %s", ec, err);
    if (!strstr(err, "running COLMAP again with the focal held at")) fail_msg("no rerun: %s", err);
    json_t *sum, *r;
    snprintf(p, sizeof p, "%s/sfm/summary.json", ws);
    assert_int_equal(jm_json_load(p, &sum), 0);
    double fr = jm_json_num(sum, "focal_rerun_px");
    json_decref(sum);
    assert_int_equal(jm_eval(ws, cap, &r), 0);
    double rot = jm_json_num(r, "poses.rotation_error_median_deg"), fe = jm_json_num(r, "focal_error_pct");
    print_message("focal from the homographies %.1f px (truth 500); model focal %+.2f%%, rotation median %.3f deg\n", fr, fe, rot);
    /* the estimate is a check, not a refinement (hence sfm.focal_recheck = 5 %): no claim on the
     * poses of a forced rerun */
    assert_true(fabs(fr / 500 - 1) <= 0.02);
    assert_near(fe, 100 * (fr / 500 - 1), 0.01); /* held fixed */
    json_decref(r);
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sift_slips_and_is_caught),
        cmocka_unit_test(test_guided_holds),
        cmocka_unit_test(test_wrong_focal_is_rejected),
        cmocka_unit_test(test_focal_recheck_reruns),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
