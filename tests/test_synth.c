/* The synthetic capture generator: the same bytes whatever the thread count, tube lights that
 * give elongated highlights, motion blur only where asked. */
#include "testutil.h"

#include "io/cv.h"
#include "io/fs.h"
#include "core/status.h"
#include "synth_scene.h"

#include <omp.h>

static char tmp[256];

static void small(jm_synth_opts *o)
{
    jm_synth_opts_init(o);
    o->width = 320, o->height = 240, o->focal = 250, o->frames = 5;
}

static void render(const jm_synth_opts *o, const char *sub, char *dir, size_t n)
{
    snprintf(dir, n, "%s/%s", tmp, sub);
    if (jm_synth_render(o, dir)) fail_msg("%s", jm_last_error());
}

static int same_file(const char *a, const char *b)
{
    char *x, *y;
    size_t lx, ly;
    if (jm_read_file(a, &x, &lx) || jm_read_file(b, &y, &ly)) fail_msg("%s", jm_last_error());
    int same = lx == ly && !memcmp(x, y, lx);
    free(x), free(y);
    return same;
}

static void test_threads_give_the_same_bytes(void **s)
{
    (void)s;
    jm_test_tmpdir(tmp, sizeof tmp);
    jm_synth_opts o;
    small(&o);
    o.nlights = 2, o.light[1][0] = 0.5, o.light[1][1] = 0.35, o.light[1][2] = 1.5, o.intensity[1] = 1.8;
    o.off_from[1] = 2, o.off_to[1] = 3;
    char a[512], b[512], pa[1024], pb[1024];
    omp_set_num_threads(1);
    render(&o, "one", a, sizeof a);
    omp_set_num_threads(2);
    render(&o, "two", b, sizeof b);
    static const char *const files[] = {"images/frame_0001.png", "images/frame_0005.png", "gt/mask_L0_0003.png", "gt/mask_L1_0004.png",
                                        "gt/scene.json", "gt/images.txt"};
    for (int k = 0; k < 6; k++) {
        snprintf(pa, sizeof pa, "%s/%s", a, files[k]);
        snprintf(pb, sizeof pb, "%s/%s", b, files[k]);
        if (!same_file(pa, pb)) fail_msg("%s differs between 1 and 2 threads", files[k]);
    }
    jm_remove_tree(tmp);
}

/* Axis ratio of a mask's pixels (square root of the ratio of the second-moment eigenvalues). */
static double elongation(const char *path, long *area)
{
    jm_image m;
    if (jm_image_read(path, 1, 0, &m)) fail_msg("%s", jm_last_error());
    double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    long n = 0;
    for (int y = 0; y < m.height; y++)
        for (int x = 0; x < m.width; x++)
            if (m.data[(size_t)y * m.stride + x]) n++, sx += x, sy += y, sxx += (double)x * x, syy += (double)y * y, sxy += (double)x * y;
    jm_image_free(&m);
    *area = n;
    if (n < 10) return 0;
    double cx = sx / n, cy = sy / n, a = sxx / n - cx * cx, c = syy / n - cy * cy, b = sxy / n - cx * cy;
    double tr = a + c, det = a * c - b * b, d = sqrt(fmax(0, tr * tr / 4 - det));
    return sqrt((tr / 2 + d) / fmax(1e-12, tr / 2 - d));
}

static void test_tube_and_blur(void **s)
{
    (void)s;
    jm_test_tmpdir(tmp, sizeof tmp);
    jm_synth_opts o;
    small(&o);
    char pt[512], tb[512], p[1024];
    render(&o, "point", pt, sizeof pt);
    o.length[0] = 0.8, o.yaw[0] = 0.3, o.intensity[0] = 8, o.shininess = 1500; /* a glossier table shows its length */
    o.blur_px = 9, o.blur_from = 2, o.blur_to = 2;
    render(&o, "tube", tb, sizeof tb);
    long ap, at;
    snprintf(p, sizeof p, "%s/gt/mask_L0_0003.png", pt);
    double ep = elongation(p, &ap);
    snprintf(p, sizeof p, "%s/gt/mask_L0_0003.png", tb);
    double et = elongation(p, &at);
    print_message("highlight of a point light: %ld px, axis ratio %.2f; of a 0.8 m tube: %ld px, axis ratio %.2f\n", ap, ep, at, et);
    assert_true(ap > 100 && ep < 2);
    assert_true(at > 200 && et > 3);
    /* blur on frame 2 only: sharpness falls there */
    double sharp[2][2];
    for (int k = 0; k < 2; k++) {
        jm_image im;
        snprintf(p, sizeof p, "%s/images/frame_%04d.png", tb, k + 1);
        assert_int_equal(jm_image_read(p, 3, 0, &im), 0);
        assert_int_equal(jm_cv_sharpness(&im, &sharp[k][1]), 0);
        jm_image_free(&im);
        snprintf(p, sizeof p, "%s/images/frame_%04d.png", pt, k + 1);
        assert_int_equal(jm_image_read(p, 3, 0, &im), 0);
        assert_int_equal(jm_cv_sharpness(&im, &sharp[k][0]), 0);
        jm_image_free(&im);
    }
    print_message("sharpness (variance of the Laplacian) frame 1: %.0f / %.0f, frame 2 blurred 9 px: %.0f / %.0f\n", sharp[0][0], sharp[0][1],
                  sharp[1][0], sharp[1][1]);
    assert_true(sharp[1][1] < 0.25 * sharp[1][0]);
    assert_true(sharp[0][1] > 0.8 * sharp[0][0]);
    snprintf(p, sizeof p, "%s/gt/scene.json", tb);
    char *t;
    assert_int_equal(jm_read_file(p, &t, NULL), 0);
    assert_non_null(strstr(t, "\"kind\": \"tube\""));
    free(t);
    jm_remove_tree(tmp);
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_threads_give_the_same_bytes), cmocka_unit_test(test_tube_and_blur)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
