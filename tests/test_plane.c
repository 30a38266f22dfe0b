#include "testutil.h"

#include "core/rng.h"
#include "core/status.h"
#include "sfm/plane.h"

/* 600 points on a tilted plane (1 mm noise) + 250 on a second, smaller plane + 150 outliers. */
static void cloud(double *pts, double *cams, jm_rng *r, const double n[3], double d)
{
    double u[3] = {1, 0, 0}, v[3];
    double un = u[0] * n[0] + u[1] * n[1] + u[2] * n[2];
    for (int j = 0; j < 3; j++) u[j] -= un * n[j];
    double ul = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (int j = 0; j < 3; j++) u[j] /= ul;
    v[0] = n[1] * u[2] - n[2] * u[1], v[1] = n[2] * u[0] - n[0] * u[2], v[2] = n[0] * u[1] - n[1] * u[0];
    for (int i = 0; i < 1000; i++) {
        double a = 4 * jm_rng_uniform(r) - 2, b = 4 * jm_rng_uniform(r) - 2, *p = pts + 3 * i;
        if (i < 600) {
            double e = 0.001 * jm_rng_normal(r);
            for (int j = 0; j < 3; j++) p[j] = a * u[j] + b * v[j] + (-d + e) * n[j];
        } else if (i < 850) {
            p[0] = 0.3 * a + 5, p[1] = 0.3 * b, p[2] = 0.5 + 0.3 * a; /* a box side */
        } else {
            for (int j = 0; j < 3; j++) p[j] = 6 * jm_rng_uniform(r) - 3;
        }
    }
    for (int i = 0; i < 8; i++)
        for (int j = 0; j < 3; j++) cams[3 * i + j] = (2 + 0.1 * i) * n[j] - d * n[j] + 0.3 * (i - 4) * u[j];
}

static void test_ransac_with_outliers(void **s)
{
    (void)s;
    double n[3] = {0.2, -0.3, 0.932737905308882}, d = -0.7; /* |n| = 1 */
    static double pts[3000], cams[24];
    jm_rng r;
    jm_rng_seed(&r, 5);
    cloud(pts, cams, &r, n, d);
    jm_plane_opts o;
    jm_plane_opts_init(&o);
    o.threshold = 0.01;
    jm_plane p;
    static unsigned char in[1000];
    assert_int_equal(jm_plane_fit(pts, 1000, cams, 8, &o, &p, in), 0);
    double c = p.n[0] * n[0] + p.n[1] * n[1] + p.n[2] * n[2];
    assert_true(acos(fmin(1, c)) * 180 / M_PI < 0.1); /* oriented towards the cameras too */
    assert_near(p.d, d, 0.002);
    assert_true(p.inliers >= 590 && p.inliers <= 610);
    assert_true(p.rms < 0.0015);
    int wrong = 0;
    for (int i = 600; i < 850; i++) wrong += in[i];
    assert_true(wrong < 5);
    /* the frame is orthonormal, right-handed, and its origin lies on the plane */
    assert_near(jm_plane_distance(&p, p.origin), 0, 1e-12);
    double cr[3] = {p.u[1] * p.v[2] - p.u[2] * p.v[1], p.u[2] * p.v[0] - p.u[0] * p.v[2], p.u[0] * p.v[1] - p.u[1] * p.v[0]};
    for (int j = 0; j < 3; j++) assert_near(cr[j], p.n[j], 1e-12);
    /* deterministic: same seed, same plane */
    jm_plane q;
    assert_int_equal(jm_plane_fit(pts, 1000, cams, 8, &o, &q, NULL), 0);
    assert_true(q.d == p.d && q.n[0] == p.n[0]);
}

static void test_no_support(void **s)
{
    (void)s;
    static double pts[300], cams[3] = {0, 0, 5};
    jm_rng r;
    jm_rng_seed(&r, 9);
    for (int i = 0; i < 300; i++) pts[i] = 10 * jm_rng_uniform(&r);
    jm_plane_opts o;
    jm_plane_opts_init(&o);
    o.threshold = 0.001;
    o.min_inliers = 30;
    jm_plane p;
    assert_int_equal(jm_plane_fit(pts, 100, cams, 1, &o, &p, NULL), JM_ERR_GEOMETRY);
    assert_non_null(strstr(jm_last_error(), "plane: no plane has enough support (best "));
    assert_int_equal(jm_plane_fit(pts, 10, cams, 1, &o, &p, NULL), JM_ERR_GEOMETRY);
    assert_string_equal(jm_last_error(), "plane: only 10 3D points, need at least 30");
}

/* A plane through the cameras' middle is refused in favour of one they all see from one side. */
static void test_cameras_one_side(void **s)
{
    (void)s;
    static double pts[3 * 400];
    double cams[6] = {0, 0, 1, 0, 0, -1}; /* one above z = 0, one below */
    for (int i = 0; i < 400; i++) pts[3 * i] = (i % 20) * 0.1, pts[3 * i + 1] = (i / 20) * 0.1, pts[3 * i + 2] = 0;
    jm_plane_opts o;
    jm_plane_opts_init(&o);
    o.threshold = 0.01;
    jm_plane p;
    assert_int_equal(jm_plane_fit(pts, 400, cams, 2, &o, &p, NULL), JM_ERR_GEOMETRY);
    assert_non_null(strstr(jm_last_error(), "cut through the cameras"));
}

static void test_homography_maps_plane_points(void **s)
{
    (void)s;
    jm_plane p = {{0, 0, 1}, 0, {0.1, 0.2, 0}, {1, 0, 0}, {0, 1, 0}, 0, 0, 0};
    double K[9] = {500, 0, 320, 0, 500, 240, 0, 0, 1}, R[9] = {1, 0, 0, 0, -1, 0, 0, 0, -1}, t[3] = {0.05, -0.1, 2}, H[9];
    jm_plane_homography(&p, K, R, t, H);
    double st[2] = {0.3, -0.4}, X[3] = {0.1 + 0.3, 0.2 - 0.4, 0};
    double Xc[3] = {R[0] * X[0] + R[1] * X[1] + R[2] * X[2] + t[0], R[3] * X[0] + R[4] * X[1] + R[5] * X[2] + t[1],
                    R[6] * X[0] + R[7] * X[1] + R[8] * X[2] + t[2]};
    double x = 500 * Xc[0] / Xc[2] + 320, y = 500 * Xc[1] / Xc[2] + 240;
    double w = H[6] * st[0] + H[7] * st[1] + H[8];
    assert_near((H[0] * st[0] + H[1] * st[1] + H[2]) / w, x, 1e-9);
    assert_near((H[3] * st[0] + H[4] * st[1] + H[5]) / w, y, 1e-9);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ransac_with_outliers),
        cmocka_unit_test(test_no_support),
        cmocka_unit_test(test_cameras_one_side),
        cmocka_unit_test(test_homography_maps_plane_points),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
