/* Localisation alone (sfm/localise.c) on a workspace made with keyframes: its frames, the keyframes'
 * COLMAP model (sfm/models/<the largest>) and plane.json, timed per frame (on one core unless THREADS); each frame's
 * pairs, inliers, RMS and plane check printed. Usage: bench_localise WS [OUT_DIR] [THREADS] (OUT_DIR
 * gets the localised model as text, to compare with ground truth; "-" for none; THREADS: gaps
 * between keyframes tracked at once, and OpenCV's threads, default 1). Not part of the tests. */
#include "core/status.h"
#include "io/cv.h"
#include "io/fs.h"
#include "pipeline/workspace/plane_file.h"
#include "pipeline/workspace/workspace.h"
#include "pipeline/workspace/frames_file.h"
#include "sfm/colmap_model.h"
#include "sfm/localise.h"

#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: bench_localise WS [OUT_DIR] [THREADS]\n");
        return 2;
    }
    mallopt(M_MMAP_THRESHOLD, 256 << 20); /* as jolimas's main: per-frame buffers stay in the heap (without, 91 ms a frame against 81) */
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    jm_cv_quiet();
    const int threads = argc > 3 ? atoi(argv[3]) : 1;
    jm_cv_set_threads(threads);
    const char *ws = argv[1];
    jm_frame_rec *fr;
    size_t n;
    jm_colmap_model m = {0};
    jm_plane pl;
    char p[4200];
    if (jm_frames_file_load(ws, &fr, &n)) goto fail;
    for (int k = 0; k < 100; k++) { /* COLMAP's sub-model with the most images, as the sfm stage takes it */
        jm_colmap_model t;
        snprintf(p, sizeof p, "%s/sfm/models/%d", ws, k);
        if (!jm_is_dir(p)) continue;
        if (jm_colmap_read(p, &t)) goto fail;
        if (t.nimages > m.nimages) jm_colmap_free(&m), m = t;
        else jm_colmap_free(&t);
    }
    if (jm_plane_file_load(ws, &pl)) goto fail;
    char **names = calloc(n, sizeof *names), **paths = calloc(n, sizeof *paths);
    jm_localise_result *res = calloc(n, sizeof *res);
    size_t others = 0;
    for (size_t i = 0; i < n; i++) {
        names[i] = fr[i].name;
        snprintf(p, sizeof p, "%s/images/%s", ws, fr[i].name);
        paths[i] = strdup(p);
        others += !jm_colmap_image_by_name(&m, fr[i].name);
    }
    jm_localise_opts o;
    jm_localise_opts_init(&o);
    o.plane_px = pl.threshold, o.threads = threads;
    double t0 = now();
    if (jm_localise(&m, &pl, names, paths, n, &o, res)) goto fail;
    double dt = now() - t0;
    for (size_t i = 0; i < n; i++)
        if (!res[i].key)
            printf("%s: %d pairs, %d inliers, RMS %.2f px, plane check %.2f px%s%s\n", names[i], res[i].pairs, res[i].inliers, res[i].rms_px,
                   res[i].plane_px, res[i].posed ? "" : ": ", res[i].why);
    printf("%zu frames localised in %.2f s: %.1f ms per frame (%d thread%s)\n", others, dt, others ? 1000 * dt / (double)others : 0.0, threads, threads == 1 ? "" : "s");
    if (argc > 2 && strcmp(argv[2], "-") && (jm_mkdir_p(argv[2]) || jm_colmap_write_text(argv[2], &m))) goto fail;
    return 0;
fail:
    fprintf(stderr, "bench_localise: %s\n", jm_last_error());
    return 1;
}
