/* The light-state module on constructed frames: a highlight with a known falloff around a known
 * ellipse, cut by occluders and by the frame border, a flat white object, the bare plane; and the
 * sequence decision on constructed evidence. */
#include "testutil.h"

#include "io/srgb.h"
#include "specular/state.h"

#define W 240
#define H 180
#define BASE 0.05 /* the plane's diffuse level (linear) */

static const jm_ellipse E = {120, 90, 24, 14, 0.3};

/* Normalised radius of undistorted point (u, v) for ellipse e. */
static double rho_of(const jm_ellipse *e, double u, double v)
{
    double c = cos(e->theta), s = sin(e->theta), du = u - e->cx, dv = v - e->cy;
    double x = (c * du + s * dv) / e->a, y = (-s * du + c * dv) / e->b;
    return sqrt(x * x + y * y);
}

/* A frame: the plane at BASE, a highlight amp * exp(-rho^2 / 0.8) (clipped at 1), seen through
 * cam (NULL: pinhole). */
static void render(unsigned char *img, const jm_camera *cam, const jm_ellipse *e, double amp)
{
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W; i++) {
            double u = i + 0.5, v = j + 0.5;
            if (cam) jm_camera_undistort_pixel(cam, u, v, &u, &v);
            double r = rho_of(e, u, v), lin = BASE + amp * exp(-r * r / 0.8);
            img[j * W + i] = (unsigned char)(jm_linear_to_srgb(fmin(1, lin)) + 0.5);
        }
}

static double evidence_of(const unsigned char *img, const jm_camera *cam, const double t[JM_STATE_RINGS])
{
    jm_profile p;
    jm_profile_measure(cam, NULL, &E, img, NULL, W, H, BASE, &p);
    return jm_profile_evidence(&p, t);
}

static void template_of(const unsigned char *img, const jm_camera *cam, double t[JM_STATE_RINGS])
{
    jm_profile p;
    jm_profile_measure(cam, NULL, &E, img, NULL, W, H, BASE, &p);
    assert_int_equal(jm_profile_template(&p, 1, t), 1);
}

/* Every pixel within 2.5 normalised radii is counted once; the falloff is measured. */
static void test_measure(void **s)
{
    (void)s;
    static unsigned char img[W * H];
    render(img, NULL, &E, 0.9);
    jm_profile p;
    jm_profile_measure(NULL, NULL, &E, img, NULL, W, H, BASE, &p);
    long counted = 0, expected = 0;
    for (int k = 0; k < JM_STATE_SECTORS; k++)
        for (int r = 0; r < JM_STATE_RINGS; r++) counted += p.n[k][r];
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W; i++) expected += rho_of(&E, i + 0.5, j + 0.5) < 2.5;
    assert_int_equal(counted, expected);
    double t[JM_STATE_RINGS];
    assert_int_equal(jm_profile_template(&p, 1, t), 1);
    /* ring 0 (rho < 0.5) is near the peak, ring 6 (2 <= rho < 2.5) near the plane; it falls */
    assert_true(t[0] > 0.75 && t[0] < 0.9);
    assert_true(t[6] < 0.01);
    for (int r = 1; r < JM_STATE_RINGS; r++) assert_true(t[r] < t[r - 1]);
    /* skipped pixels are left out */
    static unsigned char skip[W * H];
    memset(skip, 0, sizeof skip);
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W / 2; i++) skip[j * W + i] = 1;
    jm_profile q;
    jm_profile_measure(NULL, NULL, &E, img, skip, W, H, BASE, &q);
    long kept = 0;
    for (int k = 0; k < JM_STATE_SECTORS; k++)
        for (int r = 0; r < JM_STATE_RINGS; r++) kept += q.n[k][r];
    assert_true(kept > 0.4 * counted && kept < 0.6 * counted);
}

/* The template's median over frames. */
static void test_template_median(void **s)
{
    (void)s;
    jm_profile p[3];
    memset(p, 0, sizeof p);
    for (int f = 0; f < 3; f++)
        for (int k = 0; k < JM_STATE_SECTORS; k++)
            for (int r = 0; r < JM_STATE_RINGS; r++) p[f].v[k][r] = (float)(0.1 * (f == 1 ? 1 : f == 0 ? 5 : 3) + 0.01 * r), p[f].n[k][r] = 1 + k;
    double t[JM_STATE_RINGS];
    assert_int_equal(jm_profile_template(p, 3, t), 1);
    for (int r = 0; r < JM_STATE_RINGS; r++) assert_near(t[r], 0.3 + 0.01 * r, 1e-6);
    assert_int_equal(jm_profile_template(p, 0, t), 0);
}

/* The highlight itself scores near 1, at half its strength near 0.5, the bare plane near 0; a
 * flat white object inside the conic and a highlight cut by a box or by the border are told
 * apart. */
static void test_evidence(void **s)
{
    (void)s;
    static unsigned char img[W * H];
    double t[JM_STATE_RINGS];
    render(img, NULL, &E, 0.9);
    template_of(img, NULL, t);
    double full = evidence_of(img, NULL, t);
    print_message("evidence: the highlight %.3f\n", full);
    assert_true(full > 0.97);
    render(img, NULL, &E, 0.45);
    double half = evidence_of(img, NULL, t);
    render(img, NULL, &E, 0);
    double none = evidence_of(img, NULL, t);
    print_message("evidence: at half strength %.3f, the bare plane %.3f\n", half, none);
    assert_true(half > 0.35 && half < 0.6);
    assert_true(fabs(none) < 0.05);
    /* a flat white square lying on the plane inside the conic (sRGB 200: linear 0.58) */
    render(img, NULL, &E, 0);
    for (int j = 80; j < 100; j++)
        for (int i = 105; i < 135; i++) img[j * W + i] = 200;
    double flat = evidence_of(img, NULL, t);
    /* the same over the whole region: a white sheet larger than the prediction */
    for (int j = 40; j < 140; j++)
        for (int i = 50; i < 190; i++) img[j * W + i] = 200;
    double sheet = evidence_of(img, NULL, t);
    print_message("evidence: a flat white square inside the conic %.3f, a white sheet over it %.3f\n", flat, sheet);
    assert_true(flat < 0.5 * full);
    assert_true(sheet < 0.5 * full);
    /* a dark box over the left half of the highlight, up to its peak: its visible part still shows it */
    render(img, NULL, &E, 0.9);
    for (int j = 0; j < H; j++)
        for (int i = 0; i < 121; i++) img[j * W + i] = 40;
    double boxed = evidence_of(img, NULL, t);
    /* the frame border through the highlight: pixels outside the frame are not seen at all */
    jm_ellipse cut = E;
    cut.cx = W - 6;
    render(img, NULL, &cut, 0.9);
    jm_profile p;
    jm_profile_measure(NULL, NULL, &cut, img, NULL, W, H, BASE, &p);
    double border = jm_profile_evidence(&p, t);
    cut.cx = W + 80; /* entirely outside: nothing seen */
    jm_profile_measure(NULL, NULL, &cut, img, NULL, W, H, BASE, &p);
    double outside = jm_profile_evidence(&p, t);
    print_message("evidence: half under a box %.3f, cut by the border %.3f, outside the frame %.3f\n", boxed, border, outside);
    assert_true(boxed > 0.9);
    assert_true(border > 0.9);
    assert_true(isnan(outside));
}

/* Through a distorting camera: pixels are measured at their undistorted positions. */
static void test_distorted(void **s)
{
    (void)s;
    jm_camera cam = {1, JM_CAM_OPENCV, W, H, 8, {200, 200, W / 2.0, H / 2.0, -0.25, 0.08, 0.001, -0.002}};
    static unsigned char img[W * H];
    double t[JM_STATE_RINGS], tp[JM_STATE_RINGS];
    render(img, NULL, &E, 0.9);
    template_of(img, NULL, tp);
    render(img, &cam, &E, 0.9);
    template_of(img, &cam, t);
    for (int r = 0; r < JM_STATE_RINGS; r++) assert_near(t[r], tp[r], 0.02);
    assert_true(evidence_of(img, &cam, tp) > 0.97);
    /* measured as if pinhole, the same frame is another profile */
    assert_true(evidence_of(img, NULL, tp) < evidence_of(img, &cam, tp));
    /* with the camera's undistortion table: the very same profile */
    double *undist;
    assert_int_equal(jm_camera_undistort_table_f64(&cam, W, H, &undist), 0);
    jm_profile a, b;
    jm_profile_measure(&cam, NULL, &E, img, NULL, W, H, BASE, &a);
    jm_profile_measure(&cam, undist, &E, img, NULL, W, H, BASE, &b);
    assert_memory_equal(&a, &b, sizeof a);
    free(undist);
}

static void decide(const double *llr, size_t n, double cost, const char *expect)
{
    unsigned char on[64];
    assert_int_equal(jm_state_decide(llr, n, cost, on), 0);
    char got[65];
    for (size_t i = 0; i < n; i++) got[i] = on[i] ? '1' : '0';
    got[n] = 0;
    assert_string_equal(got, expect);
}

/* One bad frame neither switches a light off nor on; a run does, exactly where it is; frames
 * without evidence carry the state; ties go to on. */
static void test_decide(void **s)
{
    (void)s;
    const double A = -0.6, X = NAN; /* the most a frame without the highlight counts */
    double one_miss[] = {1, 1, 1, 1, A, 1, 1, 1};
    decide(one_miss, 8, 1, "11111111");
    double one_hit[] = {A, A, A, A, 1, A, A, A, A};
    decide(one_hit, 9, 1, "000000000");
    double three_hidden[] = {1, 1, 1, A, A, A, 1, 1, 1};
    decide(three_hidden, 9, 1, "111111111");
    double switched[] = {1, 1, 1, 1, A, A, A, A, 1, 1, 1};
    decide(switched, 11, 1, "11110000111");
    double gap[] = {1, 1, X, X, X, 1, 1};
    decide(gap, 7, 1, "1111111");
    double end_miss[] = {1, 1, 1, 1, 1, A};
    decide(end_miss, 6, 1, "111111");
    double end_off[] = {1, 1, 1, 1, A, A};
    decide(end_off, 6, 1, "111100");
    double none[] = {X, X, X};
    decide(none, 3, 1, "111");
    double free_switch[] = {1, A, 1, A};
    decide(free_switch, 4, 0, "1010");
    decide(NULL, 0, 1, "");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_measure), cmocka_unit_test(test_template_median), cmocka_unit_test(test_evidence),
        cmocka_unit_test(test_distorted), cmocka_unit_test(test_decide),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
