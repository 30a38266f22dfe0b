/* The plane's diffuse map: building it from N frames of W x H (every frame warped onto the plane,
 * the median per plane point, three rounds of gains) and rendering it into one frame (the
 * per-pixel diffuse level detection measures against), single-threaded. Usage:
 * bench_diffuse [frames] [width] [height]. */
#include "core/log.h"
#include "core/numeric.h"
#include "io/srgb.h"
#include "sfm/plane.h"
#include "specular/diffuse.h"
#include "tests/synth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv)
{
    int n = argc > 1 ? atoi(argv[1]) : 30, w = argc > 2 ? atoi(argv[2]) : 640, h = argc > 3 ? atoi(argv[3]) : 480;
    const double K[9] = {500.0 * w / 640, 0, w / 2.0, 0, 500.0 * w / 640, h / 2.0, 0, 0, 1}, target[3] = {0, 0, 0};
    jm_plane pl = {{0, 0, 1}, 0, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0, 0, 0};
    jm_diffuse_view *v = calloc((size_t)n, sizeof *v);
    unsigned char *white = malloc((size_t)n * w * h);
    float *out = malloc(sizeof *out * (size_t)w * h);
    if (!v || !white || !out) return 1;
    for (int i = 0; i < n; i++) {
        double R[9], t[3], Hi[9];
        jm_synth_camera(i, n, 110, 1.0, 0.95, target, R, t);
        jm_plane_homography(&pl, K, R, t, v[i].H);
        jm_mat3_inverse(v[i].H, Hi);
        v[i].white = white + (size_t)i * w * h;
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                double u = x + 0.5, vv = y + 0.5, q = Hi[6] * u + Hi[7] * vv + Hi[8];
                double s = (Hi[0] * u + Hi[1] * vv + Hi[2]) / q, tt = (Hi[3] * u + Hi[4] * vv + Hi[5]) / q;
                double lin = 0.3 + 0.2 * sin(9 * s + 3 * tt) * cos(7 * tt);
                white[(size_t)i * w * h + (size_t)y * w + x] = (unsigned char)(jm_linear_to_srgb(lin) + 0.5);
            }
    }
    jm_diffuse_map m;
    double t0 = jm_now();
    if (jm_diffuse_build(v, (size_t)n, NULL, w, h, 50, 1u << 20, &m)) return 1;
    double t1 = jm_now();
    if (jm_diffuse_gate(&m, 5, 0.25)) return 1;
    for (int i = 0; i < n; i++) jm_diffuse_render(&m, v[i].H, m.gain[i], NULL, w, h, out);
    double t2 = jm_now();
    printf("diffuse map: %d frames of %dx%d, %d x %d cells; build %.1f ms per frame, render %.1f ms per frame, together %.1f ms per frame "
           "(one core)\n",
           n, w, h, m.w, m.h, 1000 * (t1 - t0) / n, 1000 * (t2 - t1) / n, 1000 * (t2 - t0) / n);
    jm_diffuse_free(&m);
    free(v), free(white), free(out);
    return 0;
}
