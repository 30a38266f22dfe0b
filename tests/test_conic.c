#include "testutil.h"

#include "core/rng.h"
#include "core/status.h"
#include "core/numeric.h"
#include "specular/conic.h"

#define PI 3.14159265358979323846

static void test_dual_point_roundtrip(void **s)
{
    (void)s;
    jm_ellipse e = {312.25, 201.5, 40, 17, 0.6}, f;
    double Cs[9], C[9], P[9];
    jm_ellipse_to_dual(&e, Cs);
    jm_ellipse_to_point(&e, C);
    assert_near(Cs[8], -1, 0);
    /* the point conic is the exact inverse of the dual */
    jm_mat3_mul(Cs, C, P);
    for (int i = 0; i < 9; i++) assert_near(P[i], (i % 4 == 0) ? 1 : 0, 1e-9);
    assert_int_equal(jm_dual_to_ellipse(Cs, &f), 0);
    assert_near(f.cx, e.cx, 1e-9);
    assert_near(f.cy, e.cy, 1e-9);
    assert_near(f.a, e.a, 1e-9);
    assert_near(f.b, e.b, 1e-9);
    assert_near(f.theta, e.theta, 1e-12);
    /* any scale and sign of the point conic */
    for (int i = 0; i < 9; i++) C[i] *= -3.7;
    assert_int_equal(jm_point_to_ellipse(C, &f), 0);
    assert_near(f.a, e.a, 1e-9);
    assert_near(f.b, e.b, 1e-9);
    assert_near(f.theta, e.theta, 1e-12);
    /* angles wrap into (-pi/2, pi/2] */
    jm_ellipse g = {0, 0, 5, 2, 0.6 + PI};
    jm_ellipse_to_dual(&g, Cs);
    assert_int_equal(jm_dual_to_ellipse(Cs, &f), 0);
    assert_near(f.theta, 0.6, 1e-12);
}

static void test_not_an_ellipse(void **s)
{
    (void)s;
    jm_ellipse f;
    double hyperbola[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};
    assert_int_equal(jm_point_to_ellipse(hyperbola, &f), JM_ERR_GEOMETRY);
    double empty[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}; /* x^2 + y^2 + 1 = 0: no real points */
    assert_int_equal(jm_point_to_ellipse(empty, &f), JM_ERR_GEOMETRY);
    double dual_hyp[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1};
    assert_int_equal(jm_dual_to_ellipse(dual_hyp, &f), JM_ERR_GEOMETRY);
    double dual_line[9] = {1, 0, 0, 0, 1, 0, 0, 0, 0};
    assert_int_equal(jm_dual_to_ellipse(dual_line, &f), JM_ERR_GEOMETRY);
}

static void test_tangent_lines_and_sampson(void **s)
{
    (void)s;
    jm_ellipse e = {10, -4, 6, 3, 0.3};
    double Cs[9], C[9];
    jm_ellipse_to_dual(&e, Cs);
    jm_ellipse_to_point(&e, C);
    /* the tangent at a boundary point x is l = C x, and l^T C* l = 0 */
    double pts[16];
    jm_ellipse_sample(&e, 8, pts);
    for (int k = 0; k < 8; k++) {
        double x[3] = {pts[2 * k], pts[2 * k + 1], 1}, l[3];
        for (int i = 0; i < 3; i++) l[i] = C[3 * i] * x[0] + C[3 * i + 1] * x[1] + C[3 * i + 2] * x[2];
        double v = 0;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) v += l[i] * Cs[3 * i + j] * l[j];
        assert_near(v, 0, 1e-12);
        assert_near(jm_conic_sampson(C, x[0], x[1]), 0, 1e-12);
    }
    /* for a circle the Sampson distance is close to the true distance near the curve */
    jm_ellipse c = {0, 0, 10, 10, 0};
    jm_ellipse_to_point(&c, C);
    assert_near(jm_conic_sampson(C, 10.1, 0), 0.1, 1e-3);
    assert_near(jm_conic_sampson(C, 0, -9.9), -0.1, 1e-3);
    assert_true(jm_ellipse_has_point(&c, 0, 9.99));
    assert_false(jm_ellipse_has_point(&c, 0, 10.01));
}

static void test_homography_transform(void **s)
{
    (void)s;
    jm_ellipse e = {50, 30, 12, 5, -0.4}, f;
    double Cs[9], C[9], H[9] = {2, 0.1, 5, -0.2, 1.5, -3, 0.0005, 0.0002, 1}, Ct[9], Cst[9];
    jm_ellipse_to_dual(&e, Cs);
    jm_ellipse_to_point(&e, C);
    jm_dual_transform(H, Cs, Cst);
    assert_int_equal(jm_point_transform(H, C, Ct), 0);
    /* a boundary point maps onto the transformed conic */
    double pts[20];
    jm_ellipse_sample(&e, 10, pts);
    for (int k = 0; k < 10; k++) {
        double x = pts[2 * k], y = pts[2 * k + 1];
        double w = H[6] * x + H[7] * y + H[8], u = (H[0] * x + H[1] * y + H[2]) / w, v = (H[3] * x + H[4] * y + H[5]) / w;
        double val = 0, X[3] = {u, v, 1};
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) val += X[i] * Ct[3 * i + j] * X[j];
        assert_near(val, 0, 1e-9);
    }
    /* dual and point transforms describe the same ellipse */
    jm_ellipse g;
    assert_int_equal(jm_dual_to_ellipse(Cst, &f), 0);
    assert_int_equal(jm_point_to_ellipse(Ct, &g), 0);
    assert_near(f.cx, g.cx, 1e-9);
    assert_near(f.a, g.a, 1e-9);
    assert_near(f.b, g.b, 1e-9);
    double sing[9] = {1, 2, 3, 2, 4, 6, 0, 0, 1};
    assert_int_equal(jm_point_transform(sing, C, Ct), JM_ERR_GEOMETRY);
}

static void test_bbox_exact(void **s)
{
    (void)s;
    jm_ellipse e = {100, 80, 30, 10, 0.7};
    double x0, y0, x1, y1, pts[2 * 20000];
    jm_ellipse_bbox(&e, &x0, &y0, &x1, &y1);
    jm_ellipse_sample(&e, 20000, pts);
    double mx0 = 1e9, mx1 = -1e9, my0 = 1e9, my1 = -1e9;
    for (int k = 0; k < 20000; k++) {
        mx0 = fmin(mx0, pts[2 * k]), mx1 = fmax(mx1, pts[2 * k]);
        my0 = fmin(my0, pts[2 * k + 1]), my1 = fmax(my1, pts[2 * k + 1]);
    }
    assert_near(x0, mx0, 1e-6);
    assert_near(x1, mx1, 1e-6);
    assert_near(y0, my0, 1e-6);
    assert_near(y1, my1, 1e-6);
}

/* Rasterisation sets exactly the pixels whose centre (i+0.5, j+0.5) is inside. */
static void test_raster_pixel_centres(void **s)
{
    (void)s;
    enum { W = 64, H = 48 };
    static unsigned char m[W * H];
    jm_ellipse es[] = {{20.3, 17.8, 11.2, 4.7, 0.9}, {0, 0, 10, 8, 0}, {63.9, 47.9, 30, 5, -1.2}, {32, 24, 0.4, 0.3, 0}};
    for (size_t t = 0; t < sizeof es / sizeof *es; t++) {
        memset(m, 0, sizeof m);
        size_t n = jm_ellipse_raster(&es[t], m, W, H, W, 255);
        size_t want = 0;
        for (int j = 0; j < H; j++)
            for (int i = 0; i < W; i++) {
                int in = jm_ellipse_has_point(&es[t], i + 0.5, j + 0.5);
                want += (size_t)in;
                if ((m[j * W + i] != 0) != in) fail_msg("ellipse %zu pixel (%d,%d): raster %d, inside %d", t, i, j, m[j * W + i], in);
            }
        assert_int_equal(n, want);
    }
    /* a circle of radius 0.4 centred on a pixel centre covers exactly that pixel */
    memset(m, 0, sizeof m);
    jm_ellipse dot = {10.5, 7.5, 0.4, 0.4, 0};
    assert_int_equal(jm_ellipse_raster(&dot, m, W, H, W, 1), 1);
    assert_int_equal(m[7 * W + 10], 1);
}

static void test_mask_iou(void **s)
{
    (void)s;
    unsigned char a[10] = {1, 1, 1, 1, 0, 0, 0, 0, 0, 0}, b[10] = {0, 0, 255, 255, 255, 255, 0, 0, 0, 0}, z[10] = {0};
    size_t u;
    assert_near(jm_mask_iou(a, b, 10, &u), 2.0 / 6.0, 1e-15);
    assert_int_equal(u, 6);
    assert_near(jm_mask_iou(a, a, 10, NULL), 1, 0);
    assert_near(jm_mask_iou(z, z, 10, &u), 1, 0);
    assert_int_equal(u, 0);
    assert_near(jm_mask_iou(a, z, 10, NULL), 0, 0);
}

static void test_fit_exact_and_noisy(void **s)
{
    (void)s;
    jm_ellipse e = {420.7, 233.1, 35, 12, 1.1}, f;
    double pts[2 * 40], rms;
    jm_ellipse_sample(&e, 40, pts);
    assert_int_equal(jm_ellipse_fit(pts, 40, &f, &rms), 0);
    assert_near(f.cx, e.cx, 1e-7);
    assert_near(f.cy, e.cy, 1e-7);
    assert_near(f.a, e.a, 1e-7);
    assert_near(f.b, e.b, 1e-7);
    assert_near(f.theta, e.theta, 1e-9);
    assert_true(rms < 1e-7);
    /* half an arc is enough without noise */
    assert_int_equal(jm_ellipse_fit(pts, 20, &f, NULL), 0);
    assert_near(f.a, e.a, 1e-6);
    /* 0.3 px noise on 40 points: over 50 trials, centre within 0.5 px and axes within 3 % */
    jm_rng r;
    jm_rng_seed(&r, 7);
    double worst_c = 0, worst_a = 0;
    for (int trial = 0; trial < 50; trial++) {
        double q[2 * 40];
        for (int k = 0; k < 80; k++) q[k] = pts[k] + 0.3 * jm_rng_normal(&r);
        assert_int_equal(jm_ellipse_fit(q, 40, &f, &rms), 0);
        worst_c = fmax(worst_c, hypot(f.cx - e.cx, f.cy - e.cy));
        worst_a = fmax(worst_a, fmax(fabs(f.a / e.a - 1), fabs(f.b / e.b - 1)));
        assert_true(rms < 0.6);
    }
    print_message("worst centre %.3f px, worst axis %.4f\n", worst_c, worst_a);
    assert_true(worst_c < 0.5);
    assert_true(worst_a < 0.03);
}

static void test_fit_degenerate(void **s)
{
    (void)s;
    jm_ellipse f;
    double line[12] = {0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5};
    assert_int_equal(jm_ellipse_fit(line, 6, &f, NULL), JM_ERR_GEOMETRY);
    assert_int_equal(jm_ellipse_fit(line, 5, &f, NULL), JM_ERR_GEOMETRY);
    assert_string_equal(jm_last_error(), "ellipse fit: 5 points, need at least 6");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dual_point_roundtrip),  cmocka_unit_test(test_not_an_ellipse),
        cmocka_unit_test(test_tangent_lines_and_sampson), cmocka_unit_test(test_homography_transform),
        cmocka_unit_test(test_bbox_exact),            cmocka_unit_test(test_raster_pixel_centres),
        cmocka_unit_test(test_mask_iou),              cmocka_unit_test(test_fit_exact_and_noisy),
        cmocka_unit_test(test_fit_degenerate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
