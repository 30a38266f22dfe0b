#include "testutil.h"

#include "core/rng.h"
#include "core/status.h"
#include "sfm/plane.h"
#include "specular/conic.h"
#include "specular/quadric.h"
#include "synth.h"

static const double K[9] = {500, 0, 320, 0, 500, 240, 0, 0, 1};
static const double target[3] = {0.2, -0.45, 0};

/* A Phong-like light lobe: long axis roughly along the plane normal, slightly tilted. */
static void light(jm_ellipsoid *e)
{
    double w[3] = {0.05, -0.08, 0.3}, R0[9], Rz[9] = {0, 1, 0, 0, 0, 1, 1, 0, 0}; /* axes a->z, b->x, c->y */
    e->center[0] = 0.3, e->center[1] = -0.2, e->center[2] = 1.5;
    e->axes[0] = 0.42, e->axes[1] = 0.26, e->axes[2] = 0.11;
    jm_rodrigues(w, R0);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            e->R[3 * i + j] = R0[3 * i] * Rz[j] + R0[3 * i + 1] * Rz[3 + j] + R0[3 * i + 2] * Rz[6 + j];
}

/* Mirrored cameras P S of n views and the conics they see of Q*. */
static void views(int n, const double Q[16], double *Ps, double *Cs)
{
    double S[16];
    jm_synth_S_z0(S);
    for (int i = 0; i < n; i++) {
        double R[9], t[3], P[12];
        jm_synth_camera(i, n, 120, 1.0, 1.0 + 0.25 * sin(i), target, R, t);
        jm_camera_P(K, R, t, P);
        jm_mirror_camera(P, S, Ps + 12 * i);
        jm_quadric_project(Ps + 12 * i, Q, Cs + 9 * i);
    }
}

static void test_ellipsoid_roundtrip(void **s)
{
    (void)s;
    jm_ellipsoid e, f;
    double Q[16];
    light(&e);
    jm_ellipsoid_to_dual(&e, Q);
    assert_near(Q[15], -1, 0);
    assert_int_equal(jm_dual_to_ellipsoid(Q, &f), 0);
    for (int i = 0; i < 3; i++) {
        assert_near(f.center[i], e.center[i], 1e-12);
        assert_near(f.axes[i], e.axes[i], 1e-12);
        /* same axis up to sign */
        double d = 0;
        for (int k = 0; k < 3; k++) d += f.R[3 * k + i] * e.R[3 * k + i];
        assert_near(fabs(d), 1, 1e-12);
    }
    /* scale-free */
    for (int i = 0; i < 16; i++) Q[i] *= -7.5;
    assert_int_equal(jm_dual_to_ellipsoid(Q, &f), 0);
    assert_near(f.center[2], 1.5, 1e-12);
    /* a hyperboloid is refused */
    jm_ellipsoid h = e;
    jm_ellipsoid_to_dual(&h, Q);
    Q[0] -= 1.0;
    assert_int_equal(jm_dual_to_ellipsoid(Q, &f), JM_ERR_GEOMETRY);
}

static void test_rodrigues_log(void **s)
{
    (void)s;
    double ws[4][3] = {{0.1, -0.2, 0.3}, {0, 0, 0}, {1e-9, 0, 0}, {0, 3.0, 0.1}};
    for (int k = 0; k < 4; k++) {
        double R[9], w[3];
        jm_rodrigues(ws[k], R);
        jm_rotation_log(R, w);
        for (int i = 0; i < 3; i++) assert_near(w[i], ws[k][i], 1e-9);
    }
}

/* Mirrored-camera projection equals the virtual quadric S Q S seen by the real camera. */
static void test_mirror_readings_agree(void **s)
{
    (void)s;
    jm_ellipsoid e;
    double Q[16], S[16], SQS[16], tmp[16], R[9], t[3], P[12], Pm[12], C1[9], C2[9];
    light(&e);
    jm_ellipsoid_to_dual(&e, Q);
    jm_synth_S_z0(S);
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double v = 0;
            for (int k = 0; k < 4; k++) v += S[4 * i + k] * Q[4 * k + j];
            tmp[4 * i + j] = v;
        }
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double v = 0;
            for (int k = 0; k < 4; k++) v += tmp[4 * i + k] * S[4 * k + j];
            SQS[4 * i + j] = v;
        }
    jm_synth_camera(2, 5, 100, 1, 1, target, R, t);
    jm_camera_P(K, R, t, P);
    jm_mirror_camera(P, S, Pm);
    jm_quadric_project(Pm, Q, C1);
    jm_quadric_project(P, SQS, C2);
    for (int i = 0; i < 9; i++) assert_near(C1[i], C2[i], 1e-9 * fabs(C2[8]));
    /* the light is in front of the mirrored camera */
    assert_true(jm_camera_depth(Pm, e.center) > 0);
    /* and the highlight is an ellipse in the image */
    jm_ellipse el;
    assert_int_equal(jm_dual_to_ellipse(C1, &el), 0);
    assert_true(el.cx > 0 && el.cx < 640 && el.cy > 0 && el.cy < 480);
}

/* Exact conics give the quadric back to 1e-8 relative, with and without preconditioning. */
static void test_linear_exact(void **s)
{
    (void)s;
    jm_ellipsoid e;
    double Q[16], Ps[12 * 8], Cs[9 * 8], Qr[16], alpha[8];
    light(&e);
    jm_ellipsoid_to_dual(&e, Q);
    for (int n = 3; n <= 8; n += 5) {
        views(n, Q, Ps, Cs);
        for (int pre = 0; pre <= 1; pre++) {
            assert_int_equal(jm_quadric_linear(Ps, Cs, n, pre, Qr, alpha), 0);
            double num = 0, den = 0;
            for (int i = 0; i < 16; i++) num += (Qr[i] - Q[i]) * (Qr[i] - Q[i]), den += Q[i] * Q[i];
            if (!(sqrt(num / den) < 1e-8)) fail_msg("n=%d pre=%d: relative error %g", n, pre, sqrt(num / den));
            for (int i = 0; i < n; i++) assert_true(alpha[i] > 0);
        }
    }
    assert_int_equal(jm_quadric_linear(Ps, Cs, 2, 1, Qr, NULL), JM_ERR_GEOMETRY);
    assert_string_equal(jm_last_error(), "quadric: 2 views, need at least 3");
}

/* With conic noise (1 px centre, 2 % axes, 1 deg angle), preconditioning keeps the centre at mm
 * scale; without it the error is far larger. Medians over 100 trials of 6 views. */
static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void test_linear_noise_preconditioning(void **s)
{
    (void)s;
    jm_ellipsoid e, f;
    double Q[16], Ps[12 * 6], Cs[9 * 6], Cn[9 * 6], Qr[16];
    light(&e);
    jm_ellipsoid_to_dual(&e, Q);
    views(6, Q, Ps, Cs);
    jm_rng r;
    jm_rng_seed(&r, 3);
    enum { T = 100 };
    double err[2][T];
    int notell[2] = {0, 0};
    for (int trial = 0; trial < T; trial++) {
        for (int v = 0; v < 6; v++) {
            jm_ellipse el;
            assert_int_equal(jm_dual_to_ellipse(Cs + 9 * v, &el), 0);
            el.cx += jm_rng_normal(&r), el.cy += jm_rng_normal(&r);
            el.a *= 1 + 0.02 * jm_rng_normal(&r), el.b *= 1 + 0.02 * jm_rng_normal(&r);
            if (el.b > el.a) { double tmp = el.a; el.a = el.b; el.b = tmp; }
            el.theta += 0.01745 * jm_rng_normal(&r);
            jm_ellipse_to_dual(&el, Cn + 9 * v);
        }
        for (int pre = 0; pre <= 1; pre++) {
            int rc = jm_quadric_linear(Ps, Cn, 6, pre, Qr, NULL);
            if (rc || jm_dual_to_ellipsoid(Qr, &f)) {
                notell[pre]++;
                err[pre][trial] = 1e9;
                continue;
            }
            err[pre][trial] = sqrt(pow(f.center[0] - e.center[0], 2) + pow(f.center[1] - e.center[1], 2) +
                                   pow(f.center[2] - e.center[2], 2));
        }
    }
    qsort(err[0], T, sizeof(double), cmp);
    qsort(err[1], T, sizeof(double), cmp);
    print_message("median centre error: %.4f m without, %.4f m with preconditioning; non-ellipsoids %d / %d\n",
                  err[0][T / 2], err[1][T / 2], notell[0], notell[1]);
    assert_true(err[1][T / 2] < 0.015); /* millimetres on a light 1.5 m up */
    assert_true(notell[1] <= 2);
    assert_true(notell[0] > 50);        /* without it most solutions are not even ellipsoids */
    assert_true(err[0][T / 2] > 10 * err[1][T / 2]);
}

/* Plane reflection matrix [I - 2nn^T, -2dn; 0 0 0 1]: its 3x3 block symmetric, an involution,
 * fixes the plane, and mirrors a point off the plane to the other side at the same distance. */
static void test_reflection(void **s)
{
    (void)s;
    jm_plane p = {{0.6, 0, 0.8}, -2, {0}, {0}, {0}, 0, 0, 0};
    double S[16], SS[16];
    jm_plane_reflection(&p, S);
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            if (i < 3 && j < 3) assert_near(S[4 * i + j], S[4 * j + i], 1e-15);
            double v = 0;
            for (int k = 0; k < 4; k++) v += S[4 * i + k] * S[4 * k + j];
            SS[4 * i + j] = v;
        }
    for (int i = 0; i < 16; i++) assert_near(SS[i], i % 5 == 0 ? 1 : 0, 1e-15);
    for (int j = 0; j < 3; j++) {
        assert_near(S[12 + j], 0, 0);             /* last row 0 0 0 1 */
        assert_near(S[4 * j + 3], -2 * p.d * p.n[j], 1e-15); /* last column -2 d n */
    }
    assert_near(S[15], 1, 0);
    /* a point 0.5 above the plane, off its origin: 0.5 below, same foot, also through S */
    double A[3] = {1.2 + 0.3 * 0.8 + 0.5 * 0.6, 0.7, 1.6 - 0.3 * 0.6 + 0.5 * 0.8}, B[3], Bh[4]; /* + 0.3 along (0.8, 0, -0.6) */
    jm_plane_reflect_point(&p, A, B);
    assert_near(jm_plane_distance(&p, A), 0.5, 1e-15);
    assert_near(jm_plane_distance(&p, B), -0.5, 1e-15);
    for (int i = 0; i < 3; i++) assert_near(0.5 * (A[i] + B[i]), A[i] - 0.5 * p.n[i], 1e-15);
    for (int i = 0; i < 4; i++) Bh[i] = S[4 * i] * A[0] + S[4 * i + 1] * A[1] + S[4 * i + 2] * A[2] + S[4 * i + 3];
    for (int i = 0; i < 3; i++) assert_near(Bh[i] / Bh[3], B[i], 1e-15);
    double X[3] = {2 * 0.6, 0, 2 * 0.8}, Y[3]; /* on the plane */
    jm_plane_reflect_point(&p, X, Y);
    for (int i = 0; i < 3; i++) assert_near(Y[i], X[i], 1e-15);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ellipsoid_roundtrip),  cmocka_unit_test(test_rodrigues_log),
        cmocka_unit_test(test_mirror_readings_agree), cmocka_unit_test(test_linear_exact),
        cmocka_unit_test(test_linear_noise_preconditioning), cmocka_unit_test(test_reflection),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
