#include "testutil.h"

#include "core/rng.h"
#include "specular/conic.h"
#include "specular/predict.h"
#include "specular/refine.h"
#include "synth.h"

static const double K[9] = {500, 0, 320, 0, 500, 240, 0, 0, 1};
static const double target[3] = {0.2, -0.45, 0};

static void truth(jm_ellipsoid *e)
{
    double w[3] = {0.1, -0.2, 0.4};
    e->center[0] = 0.3, e->center[1] = -0.2, e->center[2] = 1.5;
    e->axes[0] = 0.4, e->axes[1] = 0.25, e->axes[2] = 0.2;
    jm_rodrigues(w, e->R);
}

static double centre_error(const double Q[16], const jm_ellipsoid *e)
{
    jm_ellipsoid f;
    if (jm_dual_to_ellipsoid(Q, &f)) return 1e9;
    return sqrt(pow(f.center[0] - e->center[0], 2) + pow(f.center[1] - e->center[1], 2) + pow(f.center[2] - e->center[2], 2));
}

/* 10 views; contour samples of the true conics with 0.5 px noise; start from a perturbed quadric. */
static void test_refine_recovers(void **s)
{
    (void)s;
    jm_ellipsoid e;
    truth(&e);
    double Q[16], S[16];
    jm_ellipsoid_to_dual(&e, Q);
    jm_synth_S_z0(S);
    enum { V = 10, NS = 40 };
    static double Pm[V][12], pts[V][2 * NS], clean[V][2 * NS];
    const double *Pv[V], *Sv[V], *Cv[V];
    int ns[V];
    jm_rng r;
    jm_rng_seed(&r, 2);
    for (int i = 0; i < V; i++) {
        double R[9], t[3], P[12];
        jm_synth_camera(i, V, 120, 1.0, 1.0 + 0.2 * sin(i), target, R, t);
        jm_camera_P(K, R, t, P);
        jm_mirror_camera(P, S, Pm[i]);
        jm_ellipse el;
        assert_int_equal(jm_predict_has_conic(Pm[i], Q, &el, NULL), 1);
        jm_ellipse_sample(&el, NS, clean[i]);
        for (int k = 0; k < 2 * NS; k++) pts[i][k] = clean[i][k] + 0.5 * jm_rng_normal(&r);
        Pv[i] = Pm[i], Sv[i] = pts[i], Cv[i] = clean[i], ns[i] = NS;
    }
    /* start: centre off by 5 cm, axes 20 % too large */
    jm_ellipsoid e0 = e;
    e0.center[0] += 0.03, e0.center[2] -= 0.04;
    for (int k = 0; k < 3; k++) e0.axes[k] *= 1.2;
    double Q0[16], Qr[16];
    jm_ellipsoid_to_dual(&e0, Q0);
    jm_refine_opts o;
    jm_refine_opts_init(&o);
    jm_lsq_summary sum;
    /* noise-free samples: the truth comes back */
    assert_int_equal(jm_refine_quadric(Pv, Cv, ns, V, Q0, &o, Qr, &sum), 0);
    assert_true(sum.usable);
    assert_true(sum.final_cost < sum.initial_cost);
    assert_true(centre_error(Qr, &e) < 1e-4);
    /* noisy samples: millimetres, and far better than the start */
    assert_int_equal(jm_refine_quadric(Pv, Sv, ns, V, Q0, &o, Qr, &sum), 0);
    double err = centre_error(Qr, &e);
    print_message("refined centre error %.2f mm from %.1f mm, %d iterations\n", 1000 * err, 1000 * centre_error(Q0, &e), sum.iterations);
    assert_true(err < 0.01);
    /* the result is always an ellipsoid, and too few views are refused */
    jm_ellipsoid f;
    assert_int_equal(jm_dual_to_ellipsoid(Qr, &f), 0);
    assert_int_not_equal(jm_refine_quadric(Pv, Sv, ns, 2, Q0, &o, Qr, NULL), 0);
}

static void test_params_roundtrip(void **s)
{
    (void)s;
    jm_ellipsoid e;
    truth(&e);
    double Q[16], th[9], Q2[16];
    jm_ellipsoid_to_dual(&e, Q);
    assert_int_equal(jm_refine_dual_to_params(Q, th), 0);
    jm_refine_params_to_dual(th, Q2);
    for (int i = 0; i < 16; i++) assert_near(Q2[i], Q[i], 1e-12);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_refine_recovers), cmocka_unit_test(test_params_roundtrip)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
