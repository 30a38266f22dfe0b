/* Detection time per frame on one core, at 640x480, 1280x720 and 1920x1080, on rendered frames
 * with one highlight and clutter. Usage: bench_detect [repeats]. */
#include "io/cv.h"
#include "io/fs.h"
#include "core/log.h"
#include "core/status.h"
#include "specular/detect.h"
#include "tests/synth_scene.h"

#include <stdio.h>
#include <malloc.h>
#include <stdlib.h>

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : 40;
    jm_cv_quiet();
    jm_cv_set_threads(1);
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    static const int sizes[3][2] = {{640, 480}, {1280, 720}, {1920, 1080}};
    printf("size        median ms   min ms   blobs\n");
    for (int k = 0; k < 3; k++) {
        char dir[] = "/tmp/jm_bench_detect.XXXXXX", path[512];
        if (!mkdtemp(dir)) return 1;
        jm_synth_opts o;
        jm_synth_opts_init(&o);
        o.frames = 1, o.width = sizes[k][0], o.height = sizes[k][1], o.focal = 500.0 * o.width / 640;
        if (jm_synth_render(&o, dir)) { fprintf(stderr, "%s\n", jm_last_error()); return 1; }
        snprintf(path, sizeof path, "%s/images/frame_0001.png", dir);
        jm_image img;
        if (jm_image_read(path, 3, 0, &img)) return 1;
        jm_detect_opts d;
        jm_detect_opts_init(&d);
        double *t = malloc(sizeof(double) * (size_t)reps);
        int nb = 0;
        for (int r = 0; r < reps; r++) {
            jm_detection det;
            double t0 = jm_now();
            if (jm_detect_frame(&img, NULL, &d, &det)) return 1;
            t[r] = 1000 * (jm_now() - t0);
            nb = det.nblobs;
            jm_detection_free(&det);
        }
        qsort(t, (size_t)reps, sizeof *t, cmp);
        printf("%4dx%-5d  %8.2f  %8.2f   %d\n", o.width, o.height, t[reps / 2], t[0], nb);
        free(t);
        jm_image_free(&img);
        jm_remove_tree(dir);
    }
    return 0;
}
