#include "testutil.h"

#include "sfm/camera.h"

static jm_camera cam(int model)
{
    jm_camera c = {1, model, 640, 480, jm_camera_param_count(model), {0}};
    static const double p[5][8] = {{510, 321.5, 239.25},
                                   {505, 515, 320.5, 241},
                                   {512, 319, 240.5, -0.08},
                                   {512, 319, 240.5, -0.12, 0.03},
                                   {505, 509, 322, 238, -0.11, 0.02, 0.001, -0.0015}};
    memcpy(c.params, p[model], sizeof p[model]);
    return c;
}

/* pixel -> normalised -> pixel, and normalised -> pixel -> normalised, to 1e-9 over the frame */
static void test_roundtrips(void **s)
{
    (void)s;
    for (int m = 0; m <= 4; m++) {
        jm_camera c = cam(m);
        double worst = 0;
        for (double y = 0.5; y < 480; y += 23.7)
            for (double x = 0.5; x < 640; x += 31.3) {
                double u, v, x2, y2, xu, yu, x3, y3;
                jm_camera_to_normalized(&c, x, y, &u, &v);
                jm_camera_from_normalized(&c, u, v, &x2, &y2);
                worst = fmax(worst, hypot(x2 - x, y2 - y));
                jm_camera_undistort_pixel(&c, x, y, &xu, &yu);
                jm_camera_distort_pixel(&c, xu, yu, &x3, &y3);
                worst = fmax(worst, hypot(x3 - x, y3 - y));
            }
        if (!(worst < 1e-9)) fail_msg("model %s: round trip error %g px", jm_camera_model_name(m), worst);
    }
}

static void test_distortion_values(void **s)
{
    (void)s;
    /* SIMPLE_RADIAL at u = 0.2, v = -0.1: r2 = 0.05, du = u k r2 */
    jm_camera c = cam(2);
    double x, y;
    jm_camera_from_normalized(&c, 0.2, -0.1, &x, &y);
    assert_near(x, 512 * (0.2 + 0.2 * -0.08 * 0.05) + 319, 1e-12);
    assert_near(y, 512 * (-0.1 + -0.1 * -0.08 * 0.05) + 240.5, 1e-12);
    /* OPENCV tangential terms */
    jm_camera o = cam(4);
    double u = 0.3, v = 0.2, r2 = u * u + v * v, rad = -0.11 * r2 + 0.02 * r2 * r2;
    jm_camera_from_normalized(&o, u, v, &x, &y);
    assert_near(x, 505 * (u + u * rad + 2 * 0.001 * u * v + -0.0015 * (r2 + 2 * u * u)) + 322, 1e-12);
    assert_near(y, 509 * (v + v * rad + 2 * -0.0015 * u * v + 0.001 * (r2 + 2 * v * v)) + 238, 1e-12);
    assert_true(jm_camera_is_pinhole(&(jm_camera){1, 1, 640, 480, 4, {500, 500, 320, 240}}));
    assert_false(jm_camera_is_pinhole(&c));
}

static void test_models_by_name(void **s)
{
    (void)s;
    assert_int_equal(jm_camera_model_id("OPENCV"), 4);
    assert_int_equal(jm_camera_model_id("THIN_PRISM_FISHEYE"), 10);
    assert_int_equal(jm_camera_model_id("NOPE"), -1);
    assert_int_equal(jm_camera_param_count(6), 12);
    assert_int_equal(jm_camera_param_count(11), -1);
    assert_true(jm_camera_is_supported(3));
    assert_false(jm_camera_is_supported(5));
    double K[9];
    jm_camera c = cam(1);
    jm_camera_K(&c, K);
    assert_near(K[0], 505, 0);
    assert_near(K[4], 515, 0);
    assert_near(K[2], 320.5, 0);
    assert_near(K[5], 241, 0);
}

static void test_quaternion(void **s)
{
    (void)s;
    double qs[3][4] = {{1, 0, 0, 0}, {0.9, 0.1, -0.3, 0.2}, {0.05, 0.7, 0.1, -0.7}};
    for (int k = 0; k < 3; k++) {
        double n = sqrt(qs[k][0] * qs[k][0] + qs[k][1] * qs[k][1] + qs[k][2] * qs[k][2] + qs[k][3] * qs[k][3]), q[4], R[9], q2[4];
        for (int i = 0; i < 4; i++) q[i] = qs[k][i] / n;
        jm_quat_to_R(q, R);
        /* orthonormal with det +1 */
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double d = R[3 * i] * R[3 * j] + R[3 * i + 1] * R[3 * j + 1] + R[3 * i + 2] * R[3 * j + 2];
                assert_near(d, i == j, 1e-15);
            }
        jm_R_to_quat(R, q2);
        for (int i = 0; i < 4; i++) assert_near(q2[i], q[i], 1e-12);
    }
    /* 90 degrees about z maps x to y */
    double R[9], q[4] = {sqrt(0.5), 0, 0, sqrt(0.5)};
    jm_quat_to_R(q, R);
    assert_near(R[3], 1, 1e-15);
    assert_near(R[0], 0, 1e-15);
}

/* The focal recheck's camera_params: focal(s) replaced, principal point kept, distortion zero. */
static void test_params_with_focal(void **s)
{
    (void)s;
    char b[128];
    jm_camera sr = {1, JM_CAM_SIMPLE_RADIAL, 640, 480, 4, {498.3, 320, 240, -0.02}};
    assert_int_equal(jm_camera_params_with_focal(&sr, 512.25, b, sizeof b), 0);
    assert_string_equal(b, "512.250,320.000,240.000,0.000");
    jm_camera cv = {1, JM_CAM_OPENCV, 640, 480, 8, {500, 501, 321.5, 239, 0.1, 0.01, 0.001, 0.002}};
    assert_int_equal(jm_camera_params_with_focal(&cv, 490, b, sizeof b), 0);
    assert_string_equal(b, "490.000,490.000,321.500,239.000,0.000,0.000,0.000,0.000");
    jm_camera sp = {1, JM_CAM_SIMPLE_PINHOLE, 640, 480, 3, {500, 320, 240}};
    assert_int_equal(jm_camera_params_with_focal(&sp, 480, b, sizeof b), 0);
    assert_string_equal(b, "480.000,320.000,240.000");
    assert_int_equal(jm_camera_params_with_focal(&cv, 490, b, 20), -1);
}

/* The undistortion tables: every pixel centre's jm_camera_undistort_pixel, exactly in doubles and
 * rounded in floats; none for a pinhole. */
static void test_undistort_tables(void **s)
{
    (void)s;
    jm_camera c = {1, JM_CAM_OPENCV, 64, 48, 8, {60, 61, 31.5, 24.5, -0.2, 0.05, 0.001, -0.002}};
    float *tf;
    double *td;
    assert_int_equal(jm_camera_undistort_table(&c, 64, 48, &tf), 0);
    assert_int_equal(jm_camera_undistort_table_f64(&c, 64, 48, &td), 0);
    for (int y = 0; y < 48; y++)
        for (int x = 0; x < 64; x++) {
            double u, v;
            size_t q = 2 * ((size_t)y * 64 + x);
            jm_camera_undistort_pixel(&c, x + 0.5, y + 0.5, &u, &v);
            assert_true(td[q] == u && td[q + 1] == v);
            assert_true(tf[q] == (float)u && tf[q + 1] == (float)v);
        }
    free(tf), free(td);
    jm_camera p = {1, JM_CAM_PINHOLE, 64, 48, 4, {60, 61, 31.5, 24.5}};
    assert_int_equal(jm_camera_undistort_table_f64(&p, 64, 48, &td), 0);
    assert_null(td);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_roundtrips),
        cmocka_unit_test(test_distortion_values),
        cmocka_unit_test(test_models_by_name),
        cmocka_unit_test(test_quaternion),
        cmocka_unit_test(test_params_with_focal),
        cmocka_unit_test(test_undistort_tables),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
