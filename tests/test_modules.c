/* Unit tests of modules that had none: core/numeric, sfm/align, specular/predict,
 * pipeline/frames (selection), pipeline/workspace (frame ranges), pipeline/lightsfile,
 * pipeline/workspace's plane and lights files, pipeline/run/parallel (io/json is tested in test_fs). OpenCV-free (runs under valgrind). */
#include "testutil.h"

#include "core/log.h"
#include "core/numeric.h"
#include "core/rng.h"
#include "core/status.h"
#include "io/fs.h"
#include "io/json.h"
#include "io/rle.h"
#include "pipeline/report/html.h"
#include "pipeline/workspace/diffuse_file.h"
#include "pipeline/stages/frames.h"
#include "pipeline/workspace/scene.h"
#include "pipeline/workspace/lights_file.h"
#include "pipeline/run/parallel.h"
#include "pipeline/workspace/plane_file.h"
#include "pipeline/workspace/workspace.h"
#include "sfm/align.h"
#include "specular/predict.h"
#include "specular/quadric.h"

static char tmp[256];

static void test_numeric(void **s)
{
    (void)s;
    double odd[5] = {5, 1, 4, 2, 3}, even[4] = {4, 1, 3, 2};
    assert_near(jm_median(odd, 5), 3, 0);
    assert_near(jm_median(even, 4), 2.5, 0); /* the mean of the middle two */
    assert_near(jm_median(odd, 0), 0, 0);
    /* the sign test against the binomial tail by hand: 5 of 5 is 1/32, 8 of 13 is 2380/8192 */
    assert_near(jm_sign_test_p(5, 0), 1.0 / 32, 1e-15);
    assert_near(jm_sign_test_p(0, 5), 1, 1e-15);
    assert_near(jm_sign_test_p(8, 5), 2380.0 / 8192, 1e-15);
    assert_near(jm_sign_test_p(4, 0), 1.0 / 16, 1e-15); /* 4 views can never reach 5 % */
    assert_near(jm_sign_test_p(0, 0), 1, 0);
    /* a video's 1747 views: 2^-1747 underflows, the tail must not */
    assert_near(jm_sign_test_p(0, 1747), 1, 1e-9);
    assert_near(jm_sign_test_p(1747, 0), 0, 1e-300);
    assert_near(jm_sign_test_p(900, 847), 0.1067245610, 1e-9); /* exact, by Python's integers */
    /* the kinds' held-out evidence, on the residuals (px) of a fresh COLMAP model of dev_pair_switch's
     * video (10 keyframes, 2026-12-25): the tube's quadric and segment over its 14 held-out views,
     * the segment better in 10 and worse in 4 (the sign test alone kept the quadric, and the test
     * asserting a segment failed), but by 2.3 times in the median: it pays for its 4 parameters */
    const double tq[14] = {1.815, 1.684, 1.924, 1.86, 1.638, 6.268, 3.535, 3.731, 5.762, 2.919, 2.627, 2.6, 2.81, 2.719};
    const double ts[14] = {1.01, 1.151, 0.909, 0.8856, 0.996, 6.875, 4.061, 3.795, 6.74, 0.9625, 0.7842, 1.16, 1.415, 1.255};
    jm_heldout_evidence e;
    assert_true(jm_heldout_prefers(tq, ts, 14, 4, &e));
    assert_int_equal(e.better, 10);
    assert_int_equal(e.worse, 4);
    assert_near(e.p, 0.089782714844, 1e-11);
    assert_near(e.gain, 7.135780168594, 1e-11); /* sums of logarithms, by Python */
    assert_near(e.price, 2 * log(14), 1e-15);
    assert_false(jm_heldout_prefers(ts, tq, 14, 4, &e)); /* the other way round: worse by both */
    /* the same model's bulb: its segment better in 6 of 6 views, by 0.3-24 %, 0.42 of a 3.58 price:
     * the count decides */
    const double bq[6] = {0.9556, 1.008, 1.858, 0.6418, 1.609, 1.445}, bs[6] = {0.8593, 1.005, 1.854, 0.4858, 1.604, 1.411};
    assert_true(jm_heldout_prefers(bq, bs, 6, 4, &e));
    assert_near(e.p, 1.0 / 64, 1e-15);
    assert_near(e.gain, 0.416759831886, 1e-11);
    /* a richer model that predicts nothing in a view the simpler one predicts gains nothing by size */
    const double aq[5] = {6.8, 4.0, 5.3, 6.4, 4.9}, as[5] = {0.3, 0.2, 0.4, 0.3, INFINITY};
    assert_false(jm_heldout_prefers(aq, as, 5, 4, &e));
    assert_true(isinf(e.gain) && e.gain < 0);
    assert_near(e.p, 6.0 / 32, 1e-15); /* 4 better, 1 worse */
    double A[9] = {2, 1, 0, 0, 1, 3, 1, 0, 1}, Ai[9], I[9];
    assert_int_equal(jm_mat3_inverse(A, Ai), JM_OK);
    jm_mat3_mul(A, Ai, I);
    for (int i = 0; i < 9; i++) assert_near(I[i], i % 4 == 0 ? 1 : 0, 1e-15);
    double S[9] = {1, 2, 3, 2, 4, 6, 0, 1, 1}; /* rows 1 and 2 dependent */
    assert_int_equal(jm_mat3_inverse(S, Ai), JM_ERR_GEOMETRY);
    double T[9];
    jm_mat3_transpose(A, T);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) assert_near(T[3 * i + j], A[3 * j + i], 0);
    double x[3] = {1, 0, 0}, y[3] = {0, 1, 0}, z[3];
    jm_vec3_cross(x, y, z);
    assert_near(z[2], 1, 0);
    assert_near(jm_vec3_dot(x, z), 0, 0);
}

static void test_align(void **s)
{
    (void)s;
    /* b = 2.5 R a + t exactly, R a rotation of 30 degrees about (1, 1, 1)/sqrt(3) */
    double w[3] = {0.5235987755982988 / sqrt(3), 0.5235987755982988 / sqrt(3), 0.5235987755982988 / sqrt(3)}, R[9], t[3] = {1, -2, 0.5};
    jm_rodrigues(w, R);
    double a[18] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 2, 3, -1, 0.5, 2}, b[18];
    for (int i = 0; i < 6; i++) jm_similarity_apply(2.5, R, t, a + 3 * i, b + 3 * i);
    double sc, Rr[9], tr[3];
    assert_int_equal(jm_similarity_align(a, b, 6, &sc, Rr, tr), 0);
    assert_near(sc, 2.5, 1e-12);
    for (int i = 0; i < 9; i++) assert_near(Rr[i], R[i], 1e-12);
    for (int i = 0; i < 3; i++) assert_near(tr[i], t[i], 1e-12);
    /* a mirror image is not a rotation: the result is still a proper rotation (det +1) */
    double m[18];
    for (int i = 0; i < 18; i++) m[i] = i % 3 == 0 ? -b[i] : b[i];
    assert_int_equal(jm_similarity_align(a, m, 6, &sc, Rr, tr), 0);
    double det = Rr[0] * (Rr[4] * Rr[8] - Rr[5] * Rr[7]) - Rr[1] * (Rr[3] * Rr[8] - Rr[5] * Rr[6]) + Rr[2] * (Rr[3] * Rr[7] - Rr[4] * Rr[6]);
    assert_near(det, 1, 1e-12);
}

/* A sphere of radius 0.1 at (0, 0, 1) seen by a camera at the origin looking down +z: its
 * outline is the circle of radius f r / sqrt(d^2 - r^2) about the principal point. */
static void test_predict(void **s)
{
    (void)s;
    const double f = 500, r = 0.1, d = 1;
    double P[12] = {f, 0, 320, 0, 0, f, 240, 0, 0, 0, 1, 0}, Q[16];
    jm_ellipsoid e = {{0, 0, d}, {r, r, r}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    jm_ellipsoid_to_dual(&e, Q);
    jm_ellipse el;
    double C[9];
    assert_int_equal(jm_predict_has_conic(P, Q, &el, C), 1);
    double rad = f * r / sqrt(d * d - r * r);
    assert_near(el.cx, 320, 1e-9);
    assert_near(el.cy, 240, 1e-9);
    assert_near(el.a, rad, 1e-9);
    assert_near(el.b, rad, 1e-9);
    /* raster: exactly the pixel centres inside the circle */
    unsigned char *mask = calloc(640 * 480, 1);
    size_t n = jm_predict_raster(NULL, &el, mask, 640, 480, 255), count = 0, wrong = 0;
    for (int y = 0; y < 480; y++)
        for (int x = 0; x < 640; x++) {
            double dx = x + 0.5 - 320, dy = y + 0.5 - 240;
            int in = dx * dx + dy * dy < rad * rad;
            count += in;
            wrong += in != (mask[y * 640 + x] == 255);
        }
    assert_int_equal(n, count);
    assert_int_equal(wrong, 0);
    free(mask);
    assert_true(jm_predict_is_in_view(&el, 640, 480));
    jm_ellipse far = el;
    far.cx = -1000;
    assert_false(jm_predict_is_in_view(&far, 640, 480));
    /* behind the camera: no prediction */
    jm_ellipsoid b = {{0, 0, -d}, {r, r, r}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    jm_ellipsoid_to_dual(&b, Q);
    assert_int_equal(jm_predict_has_conic(P, Q, &el, C), 0);
}

static void test_frames_select(void **s)
{
    (void)s;
    enum { N = 12, TW = 4, TH = 4 };
    double sharp[N];
    unsigned char thumbs[N * TW * TH];
    for (int i = 0; i < N; i++) {
        sharp[i] = 100 + i % 3; /* the last of each window of 3 is the sharpest */
        memset(thumbs + i * TW * TH, 20 * i, TW * TH);
    }
    sharp[8] = 5;                                /* frame 9 is blurred, and so is its window's best */
    sharp[6] = sharp[7] = 4;
    memset(thumbs + 11 * TW * TH, 20 * 5, TW * TH); /* frame 12 repeats frame 6's picture */
    jm_frames_opts o = {3, 0, 2, 0.5, 1.0};
    unsigned char keep[N];
    size_t k;
    assert_int_equal(jm_frames_select(N, sharp, thumbs, TW, TH, &o, keep, &k), JM_OK);
    unsigned char want[N] = {0, 0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0};
    /* windows [0-2] [3-5] [6-8] [9-11] pick 2, 5, 8 (blurred: dropped), 11 (a duplicate of 5: dropped) */
    for (int i = 0; i < N; i++) assert_int_equal(keep[i], want[i]);
    assert_int_equal(k, 2);
    /* target_count instead of a stride, no blur test, no duplicate test */
    jm_frames_opts all = {0, 12, 0, 0.5, 0};
    assert_int_equal(jm_frames_select(N, sharp, thumbs, TW, TH, &all, keep, &k), JM_OK);
    assert_int_equal(k, 12);
}

static void test_frame_ranges(void **s)
{
    (void)s;
    unsigned char a[10];
    assert_int_equal(jm_parse_frame_ranges("1-3,7,9-20", 10, a), 0);
    unsigned char want[10] = {1, 1, 1, 0, 0, 0, 1, 0, 1, 1};
    assert_memory_equal(a, want, 10);
    assert_int_equal(jm_parse_frame_ranges("all", 10, a), 0);
    for (int i = 0; i < 10; i++) assert_int_equal(a[i], 1);
    assert_int_equal(jm_parse_frame_ranges("0-3", 10, a), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "quadrics.fit_frames = '0-3': expected ranges like 1-21,25");
    assert_int_equal(jm_parse_frame_ranges("5-2", 10, a), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "quadrics.fit_frames = '5-2': bad range");
}

/* A light of kind "detected" (issue 37) round trips exactly: its per-frame ellipses (null where it
 * has none), its states; it has no quadric, its shape is its detection where it has one and
 * nothing elsewhere; a detections array of the wrong length or a bad entry is an error. */
static void test_lights_file_detected(void **s)
{
    (void)s;
    char p[512], want[700];
    snprintf(p, sizeof p, "%s/lights.json", tmp);
    jm_lights L, R;
    assert_int_equal(jm_lights_alloc(&L, 2, 3), 0);
    jm_ellipsoid e = {{0.1, 0.2, 1.5}, {0.05, 0.04, 0.03}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    jm_ellipsoid_to_dual(&e, L.Q), memcpy(L.Q_linear, L.Q, sizeof(double) * 16);
    assert_int_equal(jm_lights_make_detected(&L, 1), 0);
    const jm_ellipse d0 = {320.125, 240.5, 30.25, 12.0625, 0.3}, d2 = {100.5, 80.25, 8.5, 7.75, -1.25};
    L.seen[1][0] = d0, L.seen[1][2] = d2;
    L.state[1][0] = L.state[1][2] = JM_LIGHT_ON;
    char *names[3] = {"a.png", "b.png", "c.png"};
    double n[3] = {0, 0, 1}, Pm[12] = {0};
    assert_int_equal(jm_lights_save(tmp, &L, names, n, -0.5), 0);
    assert_int_equal(jm_lights_load(tmp, 3, &R), 0);
    assert_string_equal(jm_lights_kind(&R, 0), "quadric");
    assert_string_equal(jm_lights_kind(&R, 1), "detected");
    assert_null(R.seen[0]);
    assert_memory_equal(&R.seen[1][0], &d0, sizeof d0);
    assert_memory_equal(&R.seen[1][2], &d2, sizeof d2);
    assert_true(R.seen[1][1].a == 0);
    assert_memory_equal(R.state[1], L.state[1], 3);
    jm_shape sh;
    assert_true(jm_lights_shape(&R, 1, 2, Pm, &sh));
    assert_int_equal(sh.n, 1);
    assert_memory_equal(&sh.equiv, &d2, sizeof d2);
    assert_false(jm_lights_shape(&R, 1, 1, Pm, &sh));
    jm_lights_free(&R);
    json_t *j;
    assert_int_equal(jm_json_load(p, &j), 0);
    json_t *l1 = json_array_get(json_object_get(j, "lights"), 1), *dd = json_object_get(l1, "detections");
    assert_string_equal(json_string_value(json_object_get(l1, "kind")), "detected");
    assert_null(json_object_get(l1, "dual_quadric"));
    assert_null(json_object_get(l1, "center"));
    assert_true(json_is_null(json_array_get(dd, 1)));
    json_array_set_new(dd, 2, json_pack("[f, f, f, f, f]", 1.0, 2.0, -3.0, 4.0, 0.0));
    assert_int_equal(jm_json_save(j, p), 0);
    assert_int_equal(jm_lights_load(tmp, 3, &R), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s: light 1: detection 3 is not null or an ellipse [cx, cy, a, b, theta]", p);
    assert_string_equal(jm_last_error(), want);
    json_array_remove(dd, 2);
    assert_int_equal(jm_json_save(j, p), 0);
    assert_int_equal(jm_lights_load(tmp, 3, &R), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s: light 1: a detected light needs detections (3 entries)", p);
    assert_string_equal(jm_last_error(), want);
    json_decref(j);
    jm_lights_free(&L);
}

/* A panel light (issue 37): its two half axes round-trip exactly, with its corners and size
 * written; a panel without both half axes is an error naming the file and the light. */
static void test_lights_file_panel(void **s)
{
    (void)s;
    char p[512], want[700];
    snprintf(p, sizeof p, "%s/lights.json", tmp);
    jm_lights L, R;
    assert_int_equal(jm_lights_alloc(&L, 1, 2), 0);
    jm_ellipsoid e = {{0.1, 0.2, 1.5}, {0.02, 0.02, 0.01}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    jm_ellipsoid_to_dual(&e, L.Q);
    memcpy(L.Q_linear, L.Q, sizeof(double) * 16);
    L.half[0] = 0.25, L.half[1] = 0.01, L.half2[0] = -0.003, L.half2[1] = 0.15, L.half2[2] = 1e-4;
    char *names[2] = {"a.png", "b.png"};
    double n[3] = {0, 0, 1};
    assert_int_equal(jm_lights_save(tmp, &L, names, n, -0.5), 0);
    assert_int_equal(jm_lights_load(tmp, 2, &R), 0);
    assert_string_equal(jm_lights_kind(&R, 0), "panel");
    assert_memory_equal(R.half, L.half, 3 * sizeof(double));
    assert_memory_equal(R.half2, L.half2, 3 * sizeof(double));
    jm_segment sg;
    jm_lights_segment(&R, 0, &sg);
    assert_true(jm_segment_is_panel(&sg));
    jm_lights_free(&R);
    json_t *j;
    assert_int_equal(jm_json_load(p, &j), 0);
    json_t *l0 = json_array_get(json_object_get(j, "lights"), 0);
    assert_string_equal(json_string_value(json_object_get(l0, "kind")), "panel");
    assert_near(json_number_value(json_array_get(json_object_get(l0, "size"), 0)), 2 * sqrt(0.0625 + 1e-4), 1e-12);
    assert_near(json_number_value(json_array_get(json_array_get(json_object_get(l0, "corners"), 2), 1)), 0.2 + 0.01 + 0.15, 1e-12);
    json_array_remove(json_object_get(l0, "half_axes"), 1);
    assert_int_equal(jm_json_save(j, p), 0);
    assert_int_equal(jm_lights_load(tmp, 2, &R), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s: light 0: a panel needs half_axes (two non-zero vectors of 3 numbers)", p);
    assert_string_equal(jm_last_error(), want);
    json_decref(j);
    jm_lights_free(&L);
}

static void test_lights_file(void **s)
{
    (void)s;
    char p[512];
    snprintf(p, sizeof p, "%s/lights.json", tmp);
    jm_lights L, R;
    assert_int_equal(jm_lights_alloc(&L, 2, 3), 0);
    for (int l = 0; l < 2; l++) {
        jm_ellipsoid e = {{0.1 * l, 0.2, 1.5}, {0.05, 0.04, 0.03}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
        jm_ellipsoid_to_dual(&e, L.Q + 16 * l);
        memcpy(L.Q_linear + 16 * l, L.Q + 16 * l, 16 * sizeof(double));
        L.Q_linear[16 * l] += 1e-3;
        L.state[l][0] = JM_LIGHT_ON, L.state[l][1] = JM_LIGHT_OFF, L.state[l][2] = JM_LIGHT_OUT;
        L.fit_iou[l][0] = 0.875;
        L.rms_linear[l] = 1.5, L.rms_refined[l] = 0.75;
        snprintf(L.refinement[l], sizeof L.refinement[l], "converged in %d", l + 3);
        if (l) snprintf(L.kind_choice[l], sizeof L.kind_choice[l], "segment: %d of %d views better where held out", 5 + l, 6 + l);
    }
    L.half[3] = 0.4, L.half[4] = -0.05, L.half[5] = 1e-3, L.bulge[1] = 0.3125; /* light 1 a segment (issue 17) */
    char *names[3] = {"a.png", "b.png", "c.png"};
    double n[3] = {0, 0, 1};
    assert_int_equal(jm_lights_save(tmp, &L, names, n, -0.5), 0);
    assert_int_equal(jm_lights_load(tmp, 3, &R), 0);
    assert_int_equal(R.n, 2);
    for (int l = 0; l < 2; l++) {
        assert_memory_equal(R.Q + 16 * l, L.Q + 16 * l, 16 * sizeof(double));
        assert_memory_equal(R.Q_linear + 16 * l, L.Q_linear + 16 * l, 16 * sizeof(double));
        assert_memory_equal(R.state[l], L.state[l], 3);
        assert_near(R.fit_iou[l][0], 0.875, 0);
        assert_true(isnan(R.fit_iou[l][1]) && isnan(R.fit_iou[l][2]));
        assert_near(R.rms_refined[l], 0.75, 0);
        assert_string_equal(R.refinement[l], L.refinement[l]);
        assert_string_equal(R.kind_choice[l], L.kind_choice[l]); /* "" (not written) for light 0 */
        assert_memory_equal(R.half + 3 * l, L.half + 3 * l, 3 * sizeof(double));
        assert_true(R.bulge[l] == L.bulge[l]);
    }
    jm_lights_free(&R);
    /* the kind is written, and read: a segment without its half vector, or another kind, is an error */
    json_t *j;
    assert_int_equal(jm_json_load(p, &j), 0);
    json_t *l0 = json_array_get(json_object_get(j, "lights"), 0), *l1 = json_array_get(json_object_get(j, "lights"), 1);
    assert_string_equal(json_string_value(json_object_get(l0, "kind")), "quadric");
    assert_string_equal(json_string_value(json_object_get(l1, "kind")), "segment");
    assert_near(json_number_value(json_object_get(l1, "length")), 2 * sqrt(0.16 + 0.0025 + 1e-6), 1e-12);
    char want[700], bad[600], baddir[600];
    snprintf(baddir, sizeof baddir, "%s/bad", tmp);
    snprintf(bad, sizeof bad, "%s/lights.json", baddir);
    assert_int_equal(jm_mkdir_p(baddir), 0);
    /* a segment's bulge: above -1 (the middle bead's squared scale 1 + bulge); absent (files
     * before it) it is 0 */
    json_object_set_new(l1, "bulge", json_real(-1));
    assert_int_equal(jm_json_save(j, bad), 0);
    assert_int_equal(jm_lights_load(baddir, 3, &R), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s: light 1: bulge must be a number above -1", bad);
    assert_string_equal(jm_last_error(), want);
    json_object_del(l1, "bulge");
    assert_int_equal(jm_json_save(j, bad), 0);
    assert_int_equal(jm_lights_load(baddir, 3, &R), 0);
    assert_true(R.bulge[1] == 0);
    jm_lights_free(&R);
    json_object_del(l1, "half_segment");
    assert_int_equal(jm_json_save(j, bad), 0);
    assert_int_equal(jm_lights_load(baddir, 3, &R), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s: light 1: a segment needs half_segment (3 numbers)", bad);
    assert_string_equal(jm_last_error(), want);
    json_object_set_new(l1, "kind", json_string("tube"));
    assert_int_equal(jm_json_save(j, bad), 0);
    assert_int_equal(jm_lights_load(baddir, 3, &R), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s: light 1: unknown kind \"tube\" (quadric, segment, panel or detected)", bad);
    assert_string_equal(jm_last_error(), want);
    json_decref(j);
    /* the frame count is checked; 0 accepts any */
    assert_int_equal(jm_lights_load(tmp, 4, &R), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s: 3 frames, the workspace has 4", p);
    assert_string_equal(jm_last_error(), want);
    assert_int_equal(jm_lights_load(tmp, 0, &R), 0);
    assert_int_equal(R.nframes, 3);
    jm_lights_free(&R);
    /* more than JM_MAX_LIGHTS lights is an error, not a silent cut */
    assert_int_equal(jm_json_load(p, &j), 0);
    json_t *ls = json_object_get(j, "lights");
    while (json_array_size(ls) <= JM_MAX_LIGHTS) json_array_append(ls, json_array_get(ls, 0));
    assert_int_equal(jm_json_save(j, p), 0);
    json_decref(j);
    assert_int_equal(jm_lights_load(tmp, 3, &R), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s: %d lights, more than %d", p, JM_MAX_LIGHTS + 1, JM_MAX_LIGHTS);
    assert_string_equal(jm_last_error(), want);
    jm_lights_free(&L);
}

static void test_plane_file(void **s)
{
    (void)s;
    char p[512];
    snprintf(p, sizeof p, "%s/plane.json", tmp);
    jm_plane pl = {{0, 0.6, 0.8}, -1.25, {0.1, 0.2, 0.3}, {1, 0, 0}, {0, 0.8, -0.6}, 1234, 0.003, 0.01};
    jm_colmap_model m;
    memset(&m, 0, sizeof m);
    assert_int_equal(jm_plane_file_save(tmp, &pl, 2000, 1.5, &m, NULL), 0);
    jm_plane r;
    assert_int_equal(jm_plane_file_load(tmp, &r), 0);
    assert_memory_equal(r.n, pl.n, sizeof pl.n);
    assert_true(r.d == pl.d && r.inliers == pl.inliers && r.rms == pl.rms && r.threshold == pl.threshold);
    assert_memory_equal(r.origin, pl.origin, sizeof pl.origin);
    assert_memory_equal(r.u, pl.u, sizeof pl.u);
    assert_memory_equal(r.v, pl.v, sizeof pl.v);
    jm_test_write(p, "{\"normal\": [0, 0, 1], \"d\": 0}");
    assert_int_equal(jm_plane_file_load(tmp, &r), JM_ERR_INPUT);
    char want[700];
    snprintf(want, sizeof want, "%s: missing or bad normal/d/origin/axis", p);
    assert_string_equal(jm_last_error(), want);
}

/* plane_diffuse.exr of a long video: every frame's gain comes back exactly (an 1800-frame video's
 * gains, 70 KB of JSON in one attribute, used to be cut at 64 KB and refused as "not JSON"). */
static void test_diffuse_file_long_video(void **s)
{
    (void)s;
    enum { NF = 6000 };
    char p[512];
    snprintf(p, sizeof p, "%s/plane_diffuse.exr", tmp);
    float lin[6] = {0.125f, 0.25f, 0.375f, 0.5f, 0.625f, NAN}, spread[6] = {0.0625f, 0.03125f, 0, 0, 0, 0}; /* HALF: exact */
    unsigned short count[6] = {3, 4, 5, 6, 7, 0};
    double *gain = malloc(NF * sizeof *gain);
    jm_scene sc = {0};
    sc.n = NF, sc.frames = calloc(NF, sizeof *sc.frames);
    assert_true(gain && sc.frames);
    for (size_t i = 0; i < NF; i++) {
        char name[32];
        snprintf(name, sizeof name, "frame_%06zu.png", i + 1);
        sc.frames[i].name = strdup(name);
        gain[i] = i == 17 ? NAN : 0.5 + (double)i / 3e3 + 1e-17 * (double)i;
    }
    jm_diffuse_map m = {.w = 3, .h = 2, .s0 = -0.25, .t0 = 0.5, .cell = 0.125, .lin = lin, .count = count, .spread = spread, .nframes = NF, .gain = gain};
    assert_int_equal(jm_diffuse_file_save(tmp, &m, &sc), 0);
    assert_true(jm_is_file(p));
    jm_diffuse_map r;
    assert_int_equal(jm_diffuse_file_load(tmp, &sc, &r), 0);
    assert_true(r.w == 3 && r.h == 2 && r.s0 == m.s0 && r.t0 == m.t0 && r.cell == m.cell && r.nframes == NF);
    for (size_t i = 0; i < NF; i++) assert_true(i == 17 ? isnan(r.gain[i]) : r.gain[i] == gain[i]);
    for (int c = 0; c < 6; c++) assert_true(c == 5 ? isnan(r.lin[c]) : r.lin[c] == lin[c] && r.count[c] == count[c]);
    jm_diffuse_free(&r);
    for (size_t i = 0; i < NF; i++) free(sc.frames[i].name);
    free(sc.frames), free(gain);
}

static int square_or_fail(void *user, size_t i)
{
    int *v = user;
    if (i == 7 || i == 3) return jm_fail(JM_ERR_INPUT, "item %zu is bad", i);
    v[i] = (int)(i * i);
    return JM_OK;
}

static void test_parallel(void **s)
{
    (void)s;
    int v[20] = {0};
    assert_int_equal(jm_parallel_frames("test", 20, 2, square_or_fail, v), JM_ERR_INPUT);
    assert_string_equal(jm_last_error(), "frame 4: item 3 is bad"); /* the first failure in frame order */
    for (int i = 0; i < 20; i++) assert_int_equal(v[i], i == 7 || i == 3 ? 0 : i * i); /* every frame ran */
    jm_outcome o[3] = {{0}};
    size_t at = 9;
    assert_int_equal(jm_outcome_raise(o, 3, &at), JM_OK);
    assert_int_equal(at, 9);
    assert_int_equal(jm_outcome_set(&o[1], jm_fail(JM_ERR_IO, "second")), JM_ERR_IO);
    assert_int_equal(jm_outcome_set(&o[2], jm_fail(JM_ERR_INPUT, "third")), JM_ERR_INPUT);
    jm_clear_error();
    assert_int_equal(jm_outcome_raise(o, 3, &at), JM_ERR_IO); /* the first, with its own message */
    assert_int_equal(at, 1);
    assert_string_equal(jm_last_error(), "second");
}

JM_TEST_TMPDIR_FIXTURES(tmp)

/* io/rle: COCO's compressed RLE strings worked out by hand from pycocotools' rleToString (runs
 * down the columns, from a run of zeros; from the fourth run on, the difference to the run two
 * before, 5 bits a character from '0', 0x20 = more to come); round trips of random masks. */
static void test_rle(void **st)
{
    (void)st;
    unsigned char m[25] = {0}, back[25];
    m[3 * 5 + 0] = m[4 * 5 + 0] = 255; /* runs 3, 2, 20 down a 5 x 5 mask's columns */
    char *s = NULL;
    size_t area = 0;
    assert_int_equal(jm_rle_encode(m, 5, 5, 5, 127, &s, &area), 0);
    assert_string_equal(s, "32d0"); /* 20 = 0x14: 0x34 + '0' then 0 + '0' */
    assert_int_equal(area, 2);
    assert_int_equal(jm_rle_decode(s, 5, 5, back), 0);
    assert_memory_equal(back, m, 25);
    free(s);
    unsigned char n[20] = {0}; /* runs 5, 10, 2, 3 down a 4 x 5 mask: negative differences */
    for (int p = 5; p < 15; p++) n[(p % 5) * 4 + p / 5] = 255;
    for (int p = 17; p < 20; p++) n[(p % 5) * 4 + p / 5] = 255;
    assert_int_equal(jm_rle_encode(n, 4, 5, 4, 127, &s, &area), 0);
    assert_string_equal(s, "5:2I"); /* the fourth run as 3 - 10 = -7: 25 + '0' */
    assert_int_equal(area, 13);
    unsigned char nb[20];
    assert_int_equal(jm_rle_decode(s, 4, 5, nb), 0);
    assert_memory_equal(nb, n, 20);
    free(s);
    assert_int_equal(jm_rle_decode("5:2", 4, 5, nb), JM_ERR_INPUT); /* covers 17 of 20 pixels */
    assert_string_equal(jm_last_error(), "rle: the runs cover 17 of 20 pixels");
    assert_int_equal(jm_rle_decode("5:\x7f", 4, 5, nb), JM_ERR_INPUT);
    jm_rng r;
    jm_rng_seed(&r, 5);
    for (int t = 0; t < 50; t++) {
        int w = 1 + (int)(jm_rng_next(&r) % 40), h = 1 + (int)(jm_rng_next(&r) % 40);
        unsigned char *a = malloc((size_t)w * h), *b = malloc((size_t)w * h);
        for (int k = 0; k < w * h; k++) a[k] = (jm_rng_next(&r) % (t % 5 + 2)) ? 0 : 255;
        assert_int_equal(jm_rle_encode(a, w, h, (size_t)w, 127, &s, NULL), 0);
        assert_int_equal(jm_rle_decode(s, w, h, b), 0);
        assert_memory_equal(a, b, (size_t)w * h);
        free(s), free(a), free(b);
    }
}

/* pipeline/html: escaping and base64 (RFC 4648's test vectors). */
static void test_html(void **st)
{
    (void)st;
    char out[64];
    assert_string_equal(jm_html(out, sizeof out, "a<b & \"c\" 'd'>"), "a&lt;b &amp; &quot;c&quot; &#39;d&#39;&gt;");
    static const char *const in[] = {"", "f", "fo", "foo", "foob", "fooba", "foobar"};
    static const char *const want[] = {"", "Zg==", "Zm8=", "Zm9v", "Zm9vYg==", "Zm9vYmE=", "Zm9vYmFy"};
    for (int k = 0; k < 7; k++) {
        jm_sbuf b = {0};
        jm_put(&b, "[");
        jm_put_base64(&b, (const unsigned char *)in[k], strlen(in[k]));
        jm_put(&b, "]");
        char w[32];
        snprintf(w, sizeof w, "[%s]", want[k]);
        assert_string_equal(b.s, w);
        free(b.s);
    }
}

int main(void)
{
    jm_log_set_level(JM_LOG_WARN);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_numeric),
        cmocka_unit_test(test_align),
        cmocka_unit_test(test_predict),
        cmocka_unit_test(test_frames_select),
        cmocka_unit_test(test_frame_ranges),
        cmocka_unit_test_setup_teardown(test_lights_file_panel, setup, teardown), cmocka_unit_test_setup_teardown(test_lights_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_lights_file_detected, setup, teardown),
        cmocka_unit_test_setup_teardown(test_plane_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_diffuse_file_long_video, setup, teardown),
        cmocka_unit_test(test_parallel),
        cmocka_unit_test(test_rle),
        cmocka_unit_test(test_html),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
