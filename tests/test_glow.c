/* Neighbouring highlights' glows on a constructed frame: a bright highlight and a dim one beside it,
 * each a Gaussian lobe over a flat diffuse level, so every light's own radiance and its 0.5
 * outline are known. */
#include "testutil.h"

#include "io/srgb.h"
#include "specular/glow.h"

enum { W = 320, H = 240 };
#define DIFFUSE 0.2

/* Light k's lobe: peak, width (px), centre. Its own 0.5 outline is the circle of radius
 * sigma sqrt(ln(2 peak)). */
static const double peak[2] = {3.0, 0.9}, sigma[2] = {25, 12}, cx[2] = {140, 188}, cy[2] = {120, 112};

static double lobe(int k, double x, double y)
{
    double d2 = (x - cx[k]) * (x - cx[k]) + (y - cy[k]) * (y - cy[k]);
    return peak[k] * exp(-d2 / (sigma[k] * sigma[k]));
}

static jm_ellipse outline(int k)
{
    double r = sigma[k] * sqrt(log(2 * peak[k]));
    jm_ellipse e = {cx[k], cy[k], r, r, 0};
    return e;
}

static void frame(unsigned char *white, float *diffuse)
{
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double v = DIFFUSE + lobe(0, x + 0.5, y + 0.5) + lobe(1, x + 0.5, y + 0.5);
            white[(size_t)y * W + x] = (unsigned char)(jm_linear_to_srgb(fmin(1, v)) + 0.5);
            diffuse[(size_t)y * W + x] = (float)DIFFUSE;
        }
}

/* IoU of the pixels reaching diffuse + 0.5 with truth: over the frame (r[0]) and where the dim
 * light's lobe dominates (r[1]). */
static void iou(const unsigned char *white, const float *diffuse, const unsigned char *truth, double r[2])
{
    double lut[256];
    jm_srgb_to_linear_table(lut);
    long in[2] = {0}, un[2] = {0};
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t q = (size_t)y * W + x;
            int m = lut[white[q]] - diffuse[q] >= 0.5, dim = lobe(1, x + 0.5, y + 0.5) > lobe(0, x + 0.5, y + 0.5);
            for (int k = 0; k < 2; k++)
                if (!k || dim) in[k] += m && truth[q], un[k] += m || truth[q];
        }
    for (int k = 0; k < 2; k++) r[k] = un[k] ? (double)in[k] / (double)un[k] : 0;
}

/* Fitted together from the true outlines, each tail matches its own lobe where it matters (within
 * 0.03 of the truth from 1.25 to 3 radii), though the two overlap. */
static void test_fit(void **s)
{
    (void)s;
    static unsigned char white[W * H];
    static float diffuse[W * H];
    frame(white, diffuse);
    jm_ellipse e[2] = {outline(0), outline(1)};
    double g[2 * JM_GLOW_NRINGS];
    assert_int_equal(jm_glow_fit(white, diffuse, W, H, e, 2, g), 0);
    const double rhos[] = {1.25, 1.5, 2, 2.5, 3};
    for (int k = 0; k < 2; k++)
        for (size_t i = 0; i < sizeof rhos / sizeof *rhos; i++) {
            double truth = lobe(k, cx[k] + rhos[i] * e[k].a, cy[k]), got = jm_glow_at(g + k * JM_GLOW_NRINGS, rhos[i]);
            print_message("light %d, rho %.2f: tail %.3f, truth %.3f\n", k, rhos[i], got, truth);
            assert_near(got, truth, 0.03);
        }
    /* beyond the last ring there is no tail; the profile never rises outwards */
    assert_true(jm_glow_at(g, 6.0) == 0);
    for (int r = 1; r < JM_GLOW_NRINGS; r++) assert_true(g[r] <= g[r - 1]);
}

/* Raised by the others' tails, the threshold (diffuse + 0.5) outlines each light's own highlight:
 * where the dim light's lobe dominates, the pixels reaching it match its true highlight (IoU >=
 * 0.95), where the plain sum reaches less than 0.8 (it grows by the bright one's tail); over the
 * whole frame the union matches to 0.98. */
static void test_correct(void **s)
{
    (void)s;
    static unsigned char white[W * H], truth[W * H];
    static float diffuse[W * H];
    frame(white, diffuse);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) truth[(size_t)y * W + x] = lobe(0, x + 0.5, y + 0.5) >= 0.5 || lobe(1, x + 0.5, y + 0.5) >= 0.5;
    double before[2], after[2];
    iou(white, diffuse, truth, before);
    jm_ellipse e[2] = {outline(0), outline(1)};
    assert_true(jm_glow_correct(white, W, H, e, 2, diffuse) > 100);
    iou(white, diffuse, truth, after);
    print_message("IoU where the dim light dominates: the plain sum %.3f, raised by the others' tails %.3f; whole frame %.3f, %.3f\n",
                  before[1], after[1], before[0], after[0]);
    assert_true(before[1] < 0.8);
    assert_true(after[1] >= 0.95);
    assert_true(after[0] >= 0.98);
    /* one highlight alone is left as it is */
    frame(white, diffuse);
    assert_int_equal(jm_glow_correct(white, W, H, e, 1, diffuse), 0);
    for (size_t q = 0; q < (size_t)W * H; q++) assert_true(diffuse[q] == (float)DIFFUSE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fit),
        cmocka_unit_test(test_correct),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
