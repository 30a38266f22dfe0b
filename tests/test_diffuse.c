/* The plane's diffuse map on constructed views: a textured plane seen by cameras on an arc, each
 * frame with its own exposure and a bright highlight that moves across the surface. */
#include "testutil.h"

#include "core/numeric.h"
#include "core/status.h"
#include "io/srgb.h"
#include "sfm/camera.h"
#include "sfm/plane.h"
#include "specular/diffuse.h"
#include "synth.h"

#define IW 160
#define IH 120
#define N 12

static const double K[9] = {140, 0, 80, 0, 140, 60, 0, 0, 1};

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The plane's albedo at (s, t): smooth stripes between 0.15 and 0.55 (linear). */
static double texture(double s, double t) { return 0.35 + 0.2 * sin(9 * s + 3 * t) * cos(7 * t); }

static double exposure(int i) { return 0.7 + 0.6 * i / (N - 1.0); }

/* Where view i's highlight lies on the plane. */
static void highlight_at(int i, double hp[2]) { hp[0] = -0.3 + 0.6 * i / (N - 1.0), hp[1] = 0.05; }

typedef struct {
    unsigned char white[N][IW * IH];
    unsigned char object[IW * IH]; /* pixels of view 0 on the "object" patch */
    jm_diffuse_view v[N];
} scene_t;

/* Plane z = 0 with axes (1, 0, 0), (0, 1, 0): plane coordinates are world x, y. An "object"
 * patch (|s - 0.25| < 0.05, |t + 0.15| < 0.05) shows a different value in every view, like the
 * side of a box that the homographies do not follow. */
static void make(scene_t *sc)
{
    jm_plane pl = {{0, 0, 1}, 0, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0, 0, 0};
    const double target[3] = {0, 0, 0};
    for (int i = 0; i < N; i++) {
        double R[9], t[3], Hm[9], Hi[9];
        jm_synth_camera(i, N, 80, 1.0, 0.9, target, R, t);
        jm_plane_homography(&pl, K, R, t, Hm);
        memcpy(sc->v[i].H, Hm, sizeof Hm);
        sc->v[i].white = sc->white[i];
        assert_int_equal(jm_mat3_inverse(Hm, Hi), 0);
        double hp[2];
        highlight_at(i, hp);
        for (int y = 0; y < IH; y++)
            for (int x = 0; x < IW; x++) {
                double u = x + 0.5, v = y + 0.5, w = Hi[6] * u + Hi[7] * v + Hi[8];
                double s = (Hi[0] * u + Hi[1] * v + Hi[2]) / w, tt = (Hi[3] * u + Hi[4] * v + Hi[5]) / w;
                double lin = exposure(i) * texture(s, tt), d2 = (s - hp[0]) * (s - hp[0]) + (tt - hp[1]) * (tt - hp[1]);
                lin += 1.5 * exp(-d2 / (2 * 0.03 * 0.03)); /* the highlight (clips) */
                int obj = fabs(s - 0.25) < 0.05 && fabs(tt + 0.15) < 0.05;
                if (obj) lin = 0.1 + 0.08 * ((i * 7) % 5);
                if (i == 0) sc->object[(size_t)y * IW + x] = (unsigned char)obj;
                sc->white[i][(size_t)y * IW + x] = (unsigned char)(jm_linear_to_srgb(fmin(1, lin)) + 0.5);
            }
    }
}

static void test_map_and_gains(void **s)
{
    (void)s;
    static scene_t sc;
    make(&sc);
    jm_diffuse_map m;
    assert_int_equal(jm_diffuse_build(sc.v, N, NULL, IW, IH, 50, 200000, &m), 0);
    print_message("map %d x %d cells of %.4f\n", m.w, m.h, m.cell);
    /* gains: the exposures up to a common factor (the gains' median is 1) */
    double ref = m.gain[N / 2] / exposure(N / 2), worst = 0;
    for (int i = 0; i < N; i++) worst = fmax(worst, fabs(m.gain[i] / exposure(i) / ref - 1));
    print_message("gains against the exposures: worst relative error %.4f\n", worst);
    assert_true(worst < 0.01);
    /* a view the map was not built from (the map of views 1..N-1; view 0, exposure 0.7, measured
     * after): its gain and spread as when it was one of the views */
    jm_diffuse_map m1;
    assert_int_equal(jm_diffuse_build(sc.v + 1, N - 1, NULL, IW, IH, 50, 200000, &m1), 0);
    double g0, sp0;
    assert_int_equal(jm_diffuse_view_gain(&m1, &sc.v[0], NULL, IW, IH, &g0, &sp0), 0);
    const double want = m1.gain[N / 2 - 1] / exposure(N / 2) * exposure(0);
    print_message("view 0 measured against the map of the others: gain %.4f (its exposure says %.4f), spread %.4f\n", g0, want, sp0);
    assert_true(fabs(g0 / want - 1) < 0.01);
    assert_true(sp0 >= 0 && sp0 < 0.02); /* an exposure change: uniform over the plane */
    /* the same view given as a BGR frame (its whiteness the least channel, in any of the three):
     * the same gain and spread to the bit */
    static unsigned char bgr[IW * IH * 3];
    for (size_t q = 0; q < (size_t)IW * IH; q++)
        for (int c = 0; c < 3; c++) {
            const unsigned char w = sc.white[0][q];
            bgr[3 * q + c] = (int)(q % 3) == c ? w : (unsigned char)(w + (255 - w) / (2 + c));
        }
    jm_diffuse_view vb = {NULL, {0}, bgr, 3 * (size_t)IW};
    memcpy(vb.H, sc.v[0].H, sizeof vb.H);
    double gb, spb;
    assert_int_equal(jm_diffuse_view_gain(&m1, &vb, NULL, IW, IH, &gb, &spb), 0);
    assert_memory_equal(&gb, &g0, sizeof gb);
    assert_memory_equal(&spb, &sp0, sizeof spb);
    jm_diffuse_free(&m1);
    /* the map against the texture, where at least 5 views see it and no object stands, highlights
     * passing over it included; and the object's cells flagged by their spread */
    double err[20000];
    int ne = 0, obj_cells = 0, obj_flagged = 0, under_highlight = 0;
    for (int b = 0; b < m.h; b++)
        for (int a = 0; a < m.w; a++) {
            size_t c = (size_t)b * m.w + a;
            double ps = m.s0 + (a + 0.5) * m.cell, pt = m.t0 + (b + 0.5) * m.cell;
            if (fabs(ps - 0.25) < 0.06 && fabs(pt + 0.15) < 0.06) {
                if (fabs(ps - 0.25) < 0.04 && fabs(pt + 0.15) < 0.04 && m.count[c] >= 5) obj_cells++, obj_flagged += m.spread[c] > 0.25;
                continue;
            }
            if (m.count[c] < 5 || ne >= 20000) continue;
            err[ne++] = fabs(m.lin[c] / ref - texture(ps, pt)) / texture(ps, pt);
            under_highlight += fabs(pt - 0.05) < 0.03;
        }
    qsort(err, (size_t)ne, sizeof *err, cmp);
    print_message("map against the texture: %d cells (%d where highlights passed), median error %.4f, 95th %.4f; object cells flagged %d/%d\n",
                  ne, under_highlight, err[ne / 2], err[ne * 95 / 100], obj_flagged, obj_cells);
    assert_true(ne > 1000 && under_highlight > 50);
    assert_true(err[ne / 2] < 0.01);
    assert_true(err[ne * 95 / 100] < 0.04);
    assert_true(obj_cells > 5 && obj_flagged == obj_cells);
    /* rendered into view 0: its diffuse, gain included; NAN on the object and off the map */
    static float out[IW * IH];
    assert_int_equal(jm_diffuse_gate(&m, 5, 0.25), 0);
    jm_diffuse_render(&m, sc.v[0].H, m.gain[0], NULL, IW, IH, out);
    int nan_obj = 0, nobj = 0, nfinite = 0;
    for (size_t q = 0; q < (size_t)IW * IH; q++) {
        if (sc.object[q]) nobj++, nan_obj += isnan(out[q]);
        if (!isfinite(out[q]) || sc.object[q]) continue;
        nfinite++;
    }
    print_message("view 0: %d pixels rendered, %d/%d object pixels left out\n", nfinite, nan_obj, nobj);
    assert_true(nfinite > IW * IH / 2);
    assert_true(nobj > 0 && nan_obj >= nobj * 9 / 10);
    assert_true(isnan(jm_diffuse_at(&m, m.s0 - 1, m.t0)));
    /* every rendered pixel is the map at its plane point, the gain applied (to float precision),
     * and through a distorting camera's undistortion table at the pixel's undistorted position */
    jm_camera cam = {0};
    cam.model = jm_camera_model_id("SIMPLE_RADIAL"), cam.width = IW, cam.height = IH, cam.nparams = 4;
    cam.params[0] = K[0], cam.params[1] = K[2], cam.params[2] = K[5], cam.params[3] = -0.08;
    float *undist = NULL;
    assert_int_equal(jm_camera_undistort_table(&cam, IW, IH, &undist), 0);
    assert_non_null(undist);
    static float out2[IW * IH];
    jm_diffuse_render(&m, sc.v[0].H, m.gain[0], undist, IW, IH, out2);
    double Hi[9], worst1 = 0, worst2 = 0;
    assert_int_equal(jm_mat3_inverse(sc.v[0].H, Hi), 0);
    int both = 0;
    for (int y = 0; y < IH; y++)
        for (int x = 0; x < IW; x++) {
            size_t q = (size_t)y * IW + x;
            double u, v, ps, pt, xu, yu;
            jm_homography_apply(Hi, x + 0.5, y + 0.5, &ps, &pt);
            double want = m.gain[0] * jm_diffuse_at(&m, ps, pt);
            assert_true(isnan(want) == isnan(out[q]));
            if (!isnan(want)) worst1 = fmax(worst1, fabs(out[q] - want));
            jm_camera_undistort_pixel(&cam, x + 0.5, y + 0.5, &xu, &yu);
            jm_homography_apply(Hi, xu, yu, &u, &v);
            want = m.gain[0] * jm_diffuse_at(&m, u, v);
            assert_true(isnan(want) == isnan(out2[q]));
            if (!isnan(want)) worst2 = fmax(worst2, fabs(out2[q] - want)), both++;
        }
    print_message("render against the map at each pixel's plane point: worst difference %.2g (pinhole), %.2g (distorting, %d pixels)\n",
                  worst1, worst2, both);
    assert_true(worst1 < 1e-5 && worst2 < 1e-4 && both > IW * IH / 2);
    /* a pinhole camera has no table */
    cam.params[3] = 0;
    free(undist);
    assert_int_equal(jm_camera_undistort_table(&cam, IW, IH, &undist), 0);
    assert_null(undist);
    jm_diffuse_free(&m);
}

/* No view, or no view that sees the plane, is an error with a reason. */
static void test_degenerate(void **s)
{
    (void)s;
    jm_diffuse_map m;
    assert_int_equal(jm_diffuse_build(NULL, 0, NULL, IW, IH, 50, 1000, &m), JM_ERR_GEOMETRY);
    static unsigned char white[IW * IH];
    jm_diffuse_view v = {white, {1, 0, 0, 0, 1, 0, 0, 0, 0}, NULL, 0};
    assert_int_equal(jm_diffuse_build(&v, 1, NULL, IW, IH, 50, 1000, &m), JM_ERR_GEOMETRY);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_map_and_gains), cmocka_unit_test(test_degenerate)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
