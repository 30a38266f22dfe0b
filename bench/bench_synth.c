/* The synthetic-capture generator: wall time for 100 frames at 640x480 written as PNG with their
 * masks (the CI target is 1 s on 2 threads), for each kind of scene, on 1 and 2 threads; the best
 * of `repeats` runs (default 3). Usage: bench_synth [repeats]. */
#include "io/fs.h"
#include "core/status.h"
#include "tests/synth_scene.h"

#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : 3;
    static const char *const kinds[] = {"one point light (default)", "two point lights", "0.8 m tube light", "ellipsoid light"};
    printf("100 frames 640x480, PNG frames and masks       1 thread (s)   2 threads (s)\n");
    for (int k = 0; k < 4; k++) {
        jm_synth_opts o;
        jm_synth_opts_init(&o);
        o.frames = 100;
        if (k == 1) o.nlights = 2, o.light[1][0] = 0.5, o.light[1][1] = 0.35, o.light[1][2] = 1.5, o.intensity[1] = 1.8;
        if (k == 2) o.length[0] = 0.8, o.yaw[0] = 0.3, o.intensity[0] = 8, o.shininess = 1500;
        if (k == 3) o.ellipsoid[0][0] = 0.08, o.ellipsoid[0][1] = 0.05, o.ellipsoid[0][2] = 0.04, o.yaw[0] = 0.4;
        double best[2] = {1e30, 1e30};
        for (int t = 0; t < 2; t++)
            for (int r = 0; r < reps; r++) {
                char dir[] = "/tmp/jm_bench_synth.XXXXXX";
                if (!mkdtemp(dir)) return 1;
                omp_set_num_threads(t + 1);
                double t0 = now();
                if (jm_synth_render(&o, dir)) return fprintf(stderr, "%s\n", jm_last_error()), 1;
                double dt = now() - t0;
                best[t] = dt < best[t] ? dt : best[t];
                jm_remove_tree(dir);
            }
        printf("%-46s %12.2f   %13.2f\n", kinds[k], best[0], best[1]);
    }
    return 0;
}
