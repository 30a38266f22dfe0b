/* The per-frame EXR's cost by compression (issue 38): a WxH frame (default 1920x1080) with the
 * channels jolimas writes (detect.Y and each light_<k>.Y near-binary masks, spec.Y the soft
 * prediction, HALF), with and without the frame itself as R, G, B (the plate: the generator's
 * granite under a highlight, linearised), and the mattes alone in their data window (the box of
 * their non-zero pixels, as the export writes them). Each layout is written REPS times (default 20) per
 * compression on one thread; prints the median write time and the file size.
 * Usage: bench_exr [WxH] [REPS] [DIR]. Not part of the tests. */
#include "core/numeric.h"
#include "core/rng.h"
#include "io/exr.h"
#include "io/fs.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    int W = 1920, H = 1080, reps = argc > 2 ? atoi(argv[2]) : 20;
    if (argc > 1 && sscanf(argv[1], "%dx%d", &W, &H) != 2) return fprintf(stderr, "usage: bench_exr [WxH] [REPS] [DIR]\n"), 2;
    const char *dir = argc > 3 ? argv[3] : "/tmp";
    const size_t N = (size_t)W * H;
    enum { NL = 2, NP = 2 + NL + 3 };
    uint16_t *buf = calloc(NP * N, sizeof *buf);
    if (!buf) return 1;
    uint16_t *det = buf, *spec = buf + N, *light = buf + 2 * N, *rgb = buf + (2 + NL) * N;
    /* two highlights: a bulb's ellipse and a tube's long one, the detected mask a little ragged */
    const double cx[NL] = {0.35 * W, 0.62 * W}, cy[NL] = {0.55 * H, 0.45 * H}, a[NL] = {0.05 * W, 0.18 * W}, b[NL] = {0.035 * W, 0.02 * W};
    jm_rng r;
    jm_rng_seed(&r, 3);
    const uint16_t one = jm_exr_half(1.0f);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            size_t p = (size_t)y * W + x;
            double s = 0;
            for (int l = 0; l < NL; l++) {
                double u = (x - cx[l]) / a[l], v = (y - cy[l]) / b[l], rho = sqrt(u * u + v * v);
                if (rho < 1) light[(size_t)l * N + p] = one;
                if (rho < 1 + 0.02 * jm_rng_normal(&r)) det[p] = one;
                s = fmax(s, rho < 1 ? 1 : rho < 1.5 ? 1 - (rho - 1) / 0.5 : 0);
            }
            spec[p] = s > 0 ? jm_exr_half((float)s) : 0;
            double g = 0.15 + 0.05 * sin(0.05 * x) * cos(0.07 * y) + 0.02 * jm_rng_normal(&r) + 0.8 * s;
            for (int c = 0; c < 3; c++) rgb[(size_t)c * N + p] = jm_exr_half((float)fmin(1, g * (c == 0 ? 0.92 : c == 1 ? 1 : 1.05)));
        }
    const char *names[NP] = {"detect.Y", "spec.Y", "light_0.Y", "light_1.Y", "B", "G", "R"};
    jm_exr_plane pl[NP];
    for (int k = 0; k < NP; k++) pl[k] = (jm_exr_plane){.name = names[k], .half = buf + (size_t)k * N};
    static const char *const cname[] = {"PIZ", "ZIP", "ZIPS", "RLE", "none"};
    char path[4096];
    snprintf(path, sizeof path, "%s/bench_exr.exr", dir);
    printf("%dx%d, %d writes each, one thread; median ms / size\n", W, H, reps);
    /* the mattes' data window, as the export stores them: the box of their non-zero pixels */
    int win[4] = {W, H, -1, -1};
    for (size_t k = 0; k < (NP - 3) * N; k++)
        if (buf[k]) {
            const int x = (int)(k % N % W), y = (int)(k % N / W);
            win[0] = x < win[0] ? x : win[0], win[1] = y < win[1] ? y : win[1], win[2] = x > win[2] ? x : win[2], win[3] = y > win[3] ? y : win[3];
        }
    printf("%-6s %22s %22s %22s\n", "", "mattes (4 channels)", "mattes + R,G,B plate", "mattes, data window");
    double *t = malloc(sizeof *t * (size_t)reps);
    for (int c = 0; c <= JM_EXR_NONE; c++) {
        printf("%-6s", cname[c]);
        for (int plate = 0; plate < 3; plate++) {
            for (int k = 0; k < reps; k++) {
                double t0 = now();
                if (jm_exr_write_window(path, W, H, plate == 2 ? win : NULL, pl, plate == 1 ? NP : NP - 3, NULL, 0, c))
                    return fprintf(stderr, "write failed\n"), 1;
                t[k] = now() - t0;
            }
            struct stat st;
            stat(path, &st);
            printf(" %10.1f ms %7.0f KiB", 1000 * jm_median(t, (size_t)reps), st.st_size / 1024.0);
        }
        printf("\n");
    }
    printf("data window (%d, %d)-(%d, %d): %.1f %% of the frame\n", win[0], win[1], win[2], win[3],
           100.0 * (win[2] - win[0] + 1) * (win[3] - win[1] + 1) / (double)N);
    remove(path);
    free(t), free(buf);
    return 0;
}
