/* sfm/klt: the plane's frame-to-frame homography tracked through a light switched off between two
 * frames. On dev_pair_switch and dev_bulbs_marble raw intensities tracked 0 and 8 corners across
 * the switch, so their image folders fell back to COLMAP's unguided matching (issue 18). */
#include "testutil.h"

#include "core/rng.h"
#include "core/status.h"
#include "io/cv.h"
#include "io/fs.h"
#include "io/image.h"
#include "sfm/klt.h"

#include <math.h>

#define IW 640
#define IH 480
#define CELL 12 /* px between the texture's random values */

static double grid[(IH / CELL + 3) * (IW / CELL + 3)];

/* The texture at (x, y): random values CELL px apart, bilinearly interpolated. */
static double texture(double x, double y)
{
    const int gw = IW / CELL + 3;
    double u = x / CELL + 1, v = y / CELL + 1;
    int i = (int)floor(u), j = (int)floor(v);
    double a = u - i, b = v - j;
    if (i < 0 || j < 0 || i + 1 >= gw || j + 1 >= IH / CELL + 3) return 128;
    return (1 - b) * ((1 - a) * grid[j * gw + i] + a * grid[j * gw + i + 1]) + b * ((1 - a) * grid[(j + 1) * gw + i] + a * grid[(j + 1) * gw + i + 1]);
}

/* The texture shifted by (dx, dy), lit by gain(x) = g0 + g1 x / IW, plus offset; written to path. */
static void frame(const char *path, double dx, double dy, double g0, double g1, double offset)
{
    jm_image im;
    assert_int_equal(jm_image_alloc(&im, IW, IH, 1), 0);
    for (int y = 0; y < IH; y++)
        for (int x = 0; x < IW; x++) {
            double v = (g0 + g1 * x / IW) * texture(x - dx, y - dy) + offset;
            im.data[(size_t)y * im.stride + x] = (unsigned char)(v < 0 ? 0 : v > 255 ? 255 : lround(v));
        }
    assert_int_equal(jm_image_write(path, &im), 0);
    jm_image_free(&im);
}

/* Frame 1 is frame 0 moved by (2.6, -1.4) px with the light that lit it switched off: about a
 * third as bright, unevenly (a gradient across the image), plus a little ambient light. The step
 * must track with most corners and move the image centre and its four corners (where a wrong
 * rotation, scale or perspective about the centre shows) within 0.05 and 0.2 px of the truth (a 1 degree turn about the centre moves a corner by 7 px). */
static void test_tracks_through_light_switch(void **s)
{
    (void)s;
    char dir[64], a[128], b[128];
    jm_test_tmpdir(dir, sizeof dir);
    jm_rng r;
    jm_rng_seed(&r, 18);
    for (size_t i = 0; i < sizeof grid / sizeof grid[0]; i++) grid[i] = 40 + 180 * jm_rng_uniform(&r);
    snprintf(a, sizeof a, "%s/a.png", dir);
    snprintf(b, sizeof b, "%s/b.png", dir);
    frame(a, 0, 0, 1.0, 0, 0);
    frame(b, 2.6, -1.4, 0.25, 0.2, 12);
    char *paths[] = {a, b};
    jm_klt k;
    assert_int_equal(jm_klt_track(paths, 2, 2000, &k), JM_OK);
    print_message("across the switch: %d corners support the step\n", k.inliers[0]);
    assert_true(k.inliers[0] >= 500);
    /* COLMAP's pixel convention: the image centre is (IW/2, IH/2), its corners (0, 0) and (IW, IH) */
    static const double at[5][3] = {{IW / 2.0, IH / 2.0, 0.05}, {0, 0, 0.2}, {IW, 0, 0.2}, {0, IH, 0.2}, {IW, IH, 0.2}};
    for (int c = 0; c < 5; c++) {
        double x = at[c][0], y = at[c][1], hx = k.H[0] * x + k.H[1] * y + k.H[2], hy = k.H[3] * x + k.H[4] * y + k.H[5],
               hw = k.H[6] * x + k.H[7] * y + k.H[8];
        print_message("(%g, %g) moved by (%.3f, %.3f) px, truth (2.6, -1.4)\n", x, y, hx / hw - x, hy / hw - y);
        assert_true(fabs(hx / hw - x - 2.6) < at[c][2] && fabs(hy / hw - y + 1.4) < at[c][2]);
    }
    jm_klt_free(&k);
    jm_remove_tree(dir);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tracks_through_light_switch),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
