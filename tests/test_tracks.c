#include "testutil.h"

#include "core/rng.h"
#include "specular/tracks.h"
#include "synth.h"

static const double K[9] = {500, 0, 320, 0, 500, 240, 0, 0, 1};
static const double target[3] = {0.1, -0.3, 0};

static int above(const double X[3], void *u)
{
    (void)u;
    return X[2] > 0;
}

/* Two lights seen in 20 frames through mirrored cameras (highlight centre = projection of the
 * light, plus 1 px noise), one light missing in some frames, and 10 random outlier blobs. */
static void test_two_lights(void **s)
{
    (void)s;
    double L[2][3] = {{0.3, -0.2, 1.5}, {-0.4, 0.1, 1.2}}, S[16];
    jm_synth_S_z0(S);
    jm_ray rays[60];
    int truth[60], n = 0;
    jm_rng r;
    jm_rng_seed(&r, 4);
    for (int i = 0; i < 20; i++) {
        double R[9], t[3], P[12], Pm[12];
        jm_synth_camera(i, 20, 110, 1.0, 1.0, target, R, t);
        jm_camera_P(K, R, t, P);
        jm_mirror_camera(P, S, Pm);
        for (int l = 0; l < 2; l++) {
            if (l == 1 && i >= 14 && i < 18) continue; /* switched off */
            double X[4] = {L[l][0], L[l][1], L[l][2], 1}, x[3];
            for (int k = 0; k < 3; k++) x[k] = Pm[4 * k] * X[0] + Pm[4 * k + 1] * X[1] + Pm[4 * k + 2] * X[2] + Pm[4 * k + 3];
            assert_int_equal(jm_ray_from_pixel(Pm, x[0] / x[2] + jm_rng_normal(&r), x[1] / x[2] + jm_rng_normal(&r), &rays[n]), 0);
            rays[n].frame = i, rays[n].det = l, truth[n] = l;
            n++;
        }
        if (i % 2 == 0) {
            assert_int_equal(jm_ray_from_pixel(Pm, 640 * jm_rng_uniform(&r), 480 * jm_rng_uniform(&r), &rays[n]), 0);
            rays[n].frame = i, rays[n].det = 2, truth[n] = -1;
            n++;
        }
    }
    jm_tracks_opts o = {0.03, 3, 10, 2000, 1, 8};
    int assign[60], nl;
    jm_light_hyp *lights;
    assert_int_equal(jm_tracks_find(rays, n, &o, above, NULL, assign, &lights, &nl), 0);
    assert_int_equal(nl, 2);
    /* each found light is one true light, with its rays */
    for (int k = 0; k < 2; k++) {
        int best = 0;
        double d0 = hypot(hypot(lights[k].X[0] - L[0][0], lights[k].X[1] - L[0][1]), lights[k].X[2] - L[0][2]);
        double d1 = hypot(hypot(lights[k].X[0] - L[1][0], lights[k].X[1] - L[1][1]), lights[k].X[2] - L[1][2]);
        if (d1 < d0) best = 1;
        assert_true(fmin(d0, d1) < 0.03);
        int good = 0, bad = 0;
        for (int i = 0; i < n; i++)
            if (assign[i] == k) {
                if (truth[i] == best) good++;
                else bad++;
            }
        assert_int_equal(good, best == 0 ? 20 : 16);
        assert_true(bad <= 1);
        assert_true(lights[k].spread_deg > 20);
    }
    free(lights);
    /* with a 60 degree spread requirement nothing qualifies */
    o.min_spread_deg = 60;
    assert_int_equal(jm_tracks_find(rays, n, &o, above, NULL, assign, &lights, &nl), 0);
    assert_int_equal(nl, 0);
    free(lights);
}

static void test_ray_geometry(void **s)
{
    (void)s;
    jm_ray a = {{0, 0, 0}, {1, 0, 0}, 0, 0}, b = {{0, 1, 1}, {0, 0, -1}, 1, 0};
    double X[3];
    assert_int_equal(jm_ray_meet(&a, &b, X), 0);
    assert_near(X[0], 0, 1e-12);
    assert_near(X[1], 0.5, 1e-12);
    assert_near(X[2], 0, 1e-12);
    double Y[3] = {5, 3, 4};
    assert_near(jm_ray_distance(&a, Y), 5, 1e-12);
    jm_ray c = {{0, 1, 0}, {1, 0, 0}, 2, 0};
    assert_int_not_equal(jm_ray_meet(&a, &c, X), 0); /* parallel */
}

/* The assignment beats the greedy choice where the best single pair blocks a better whole. */
static void test_assignment(void **s)
{
    (void)s;
    /* greedy takes (0,0) = 0.9 and leaves row 1 with 0.1; the optimum is 0.8 + 0.85 */
    const double a[2 * 2] = {0.9, 0.8, 0.85, 0.1};
    int m[3];
    assert_int_equal(jm_assign_max(a, 2, 2, 0.5, m), 0);
    assert_int_equal(m[0], 1);
    assert_int_equal(m[1], 0);
    /* more rows than columns, a row whose every pair is below the minimum, an empty column */
    const double b[3 * 4] = {0.2, 0.7, 0.0, 0.6, 0.1, 0.3, 0.0, 0.4, 0.9, 0.75, 0.0, 0.1};
    assert_int_equal(jm_assign_max(b, 3, 4, 0.5, m), 0);
    assert_int_equal(m[0], 1); /* 0.7 + 0.9 beats 0.6 + 0.9 and 0.75 + 0.6 */
    assert_int_equal(m[1], -1);
    assert_int_equal(m[2], 0);
    const double c[2 * 3] = {0.6, 0.0, 0.0, 0.7, 0.0, 0.0};
    assert_int_equal(jm_assign_max(c, 2, 3, 0.5, m), 0); /* two rows want column 0: the larger wins */
    assert_int_equal(m[0], -1);
    assert_int_equal(m[1], 0);
    assert_int_equal(jm_assign_max(c, 0, 3, 0.5, m), 0);
}

/* A lit surface (a box's top, 12 cm above the plane), a fixed light's reflection and a light that
 * moves 1.2 m over the walk, each seen in all 20 frames (0.5 px noise, listed in a different order
 * in every frame): the links follow each one alone, and the cameras' direct rays tell the three
 * apart, a surface (meeting above the plane within 2 px), a mirror image (meeting below it), a
 * moving light (meeting nowhere); three frames of the surface 5.8 degrees apart pin nothing down. */
static void test_chains(void **s)
{
    (void)s;
    enum { F = 20, N = 3 * F };
    const double box[3] = {0.25, 0.15, 0.12}, light[3] = {0.3, -0.2, 1.5};
    static double P[F][12];
    double S[16];
    jm_synth_S_z0(S);
    jm_plane pl = {.n = {0, 0, 1}, .d = 0};
    jm_chain_obs o[N];
    int truth[N], n = 0;
    jm_rng r;
    jm_rng_seed(&r, 9);
    for (int i = 0; i < F; i++) {
        double R[9], t[3], Pm[12];
        jm_synth_camera(i, F, 110, 1.0, 1.0, target, R, t);
        jm_camera_P(K, R, t, P[i]);
        jm_mirror_camera(P[i], S, Pm);
        const double u = (double)i / (F - 1) - 0.5, moving[3] = {-0.5, 1.2 * u, 1.3};
        for (int k = 0; k < 3; k++) {
            const int w = (k + i) % 3; /* 0: the box, 1: the fixed light, 2: the moving one */
            const double *X = w == 0 ? box : w == 1 ? light : moving, *C = w == 0 ? P[i] : Pm;
            double x[3];
            for (int q = 0; q < 3; q++) x[q] = C[4 * q] * X[0] + C[4 * q + 1] * X[1] + C[4 * q + 2] * X[2] + C[4 * q + 3];
            o[n] = (jm_chain_obs){i, P[i], x[0] / x[2] + 0.5 * jm_rng_normal(&r), x[1] / x[2] + 0.5 * jm_rng_normal(&r), 12};
            truth[n++] = w;
        }
    }
    int next[N], prev[N], idx[F], seen[3] = {0};
    jm_chains_link(o, n, &pl, 2, 0.5, 10, next, prev);
    for (int a = 0; a < n; a++) {
        if (prev[a] >= 0) continue;
        int m = 0;
        for (int b = a; b >= 0; b = next[b]) {
            assert_int_equal(truth[b], truth[a]); /* one thing's highlights only */
            idx[m++] = b;
        }
        assert_int_equal(m, F);
        seen[truth[a]]++;
        double X[3], px;
        const jm_chain_kind kind = jm_chain_classify(o, idx, m, &pl, 2, 10, 0.1, X, &px);
        print_message("chain of %s: kind %d, rays within %.2f px at (%.3f, %.3f, %.3f)\n", truth[a] == 0 ? "the box" : truth[a] == 1 ? "the light" : "the moving light",
                      kind, px, X[0], X[1], X[2]);
        assert_int_equal(kind, truth[a] == 0 ? JM_CHAIN_SURFACE : truth[a] == 1 ? JM_CHAIN_MIRROR : JM_CHAIN_MOVING);
        if (truth[a] == 0) {
            assert_true(hypot(hypot(X[0] - box[0], X[1] - box[1]), X[2] - box[2]) < 0.01);
            assert_true(px < 1);
            assert_int_equal(jm_chain_classify(o, idx, 3, &pl, 2, 10, 0.1, X, &px), JM_CHAIN_MOVING); /* 3 frames: a spread of 8 degrees */
        }
        if (truth[a] == 1) assert_true(hypot(hypot(X[0] - light[0], X[1] - light[1]), X[2] + light[2]) < 0.02); /* its mirror image */
        if (truth[a] == 2) assert_true(px > 5);
    }
    for (int w = 0; w < 3; w++) assert_int_equal(seen[w], 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_assignment), cmocka_unit_test(test_two_lights), cmocka_unit_test(test_ray_geometry),
                                        cmocka_unit_test(test_chains)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
