/* A generator video run whole (issue 18): FRAMES frames (default 120) at WxH (default 1920x1080)
 * rendered, encoded by ffmpeg at 30 fps (H.264, CRF 18), and given to `jolimas run` with its
 * defaults and run.threads = THREADS (default 2). Prints each stage's time (sfm split into COLMAP
 * and the localisation of the frames that are not keyframes), peak RSS, and then the export of a
 * frame that is not a keyframe (masks, EXR and the consumer layouts; no overlay or cleaned frame)
 * timed by re-running the export with those two off. With THREADS = 1 the last line adds up what
 * one such frame costs one core: localise + detect (less the diffuse map's build, once per capture)
 * + predict + its export, and that with its share of the frames stage.
 * Usage: bench_video [FRAMES] [WxH] [THREADS] [DIR] [KEY=VALUE...] (settings for both runs, e.g.
 * frames.video_images=jpg). Needs ffmpeg and colmap. Not part of the tests. */
#include "core/status.h"
#include "io/fs.h"
#include "io/json.h"
#include "tests/synth_scene.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static const char *const stages[] = {"frames", "sfm", "plane", "detect", "tracks", "quadrics", "predict", "export"};
#define NST 8

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Runs jolimas with argv; its wall time and peak RSS (its own or its largest child's, KiB). */
static int run(char *const argv[], double *wall, long *rss_kb)
{
    double t0 = now();
    pid_t pid = fork();
    if (pid == 0) {
        execv(JM_BINARY_DIR "/jolimas", argv);
        _exit(127);
    }
    int st;
    struct rusage ru;
    if (pid < 0 || wait4(pid, &st, 0, &ru) != pid || !WIFEXITED(st) || WEXITSTATUS(st)) return fprintf(stderr, "bench_video: jolimas %s failed\n", argv[1]), -1;
    *wall = now() - t0;
    *rss_kb = ru.ru_maxrss;
    return 0;
}

static double stage_value(const char *ws, const char *stage, const char *what)
{
    char p[700], key[128];
    json_t *m;
    snprintf(p, sizeof p, "%s/manifest.json", ws);
    if (jm_json_load(p, &m)) return -1;
    snprintf(key, sizeof key, "stages.%s.%s", stage, what);
    double v = jm_json_num(m, key);
    json_decref(m);
    return v;
}

static double stage_seconds(const char *ws, const char *stage) { return stage_value(ws, stage, "seconds"); }

int main(int argc, char **argv)
{
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = argc > 1 ? atoi(argv[1]) : 120;
    o.width = 1920, o.height = 1080;
    if (argc > 2) sscanf(argv[2], "%dx%d", &o.width, &o.height);
    o.focal = 500.0 * o.width / 640;
    int threads = argc > 3 ? atoi(argv[3]) : 2;
    char root[600], cap[700], ws[700], v[700], cmd[2400], th[64], p[800];
    if (argc > 4) snprintf(root, sizeof root, "%s", argv[4]);
    else snprintf(root, sizeof root, "/tmp/jm_bench_video_%d_%dx%d", o.frames, o.width, o.height);
    snprintf(cap, sizeof cap, "%s/cap", root);
    snprintf(ws, sizeof ws, "%s/ws", root);
    snprintf(v, sizeof v, "%s/walk.mp4", root);
    snprintf(th, sizeof th, "run.threads=%d", threads);
    if (!jm_is_file(v)) { /* rendered and encoded once per folder */
        if (jm_mkdir_p(root) || jm_synth_render(&o, cap)) return fprintf(stderr, "bench_video: %s\n", jm_last_error()), 1;
        snprintf(cmd, sizeof cmd, "ffmpeg -loglevel error -y -framerate 30 -i %s/images/frame_%%04d.png -c:v libx264 -crf 18 -pix_fmt yuv420p %s", cap, v);
        if (system(cmd) != 0) return fprintf(stderr, "bench_video: ffmpeg failed\n"), 1;
        snprintf(p, sizeof p, "%s/images", cap);
        jm_remove_tree(p); /* the video is the input: keep the disk for the workspace */
    }
    jm_remove_tree(ws);
    double wall, sec[NST];
    long rss;
    /* any further arguments: settings (KEY=VALUE) for both runs */
    char *a1[64] = {"jolimas", "run", v, "-o", ws, "--set", th, "-q"}, *a2[64] = {"jolimas", "export", ws, "--set", "export.cleaned=false",
                                                                                    "--set", "export.overlays=false", "-q"};
    int n1 = 8, n2 = 8;
    for (int k = 5; k < argc && n1 < 60; k++) a1[n1++] = "--set", a1[n1++] = argv[k], a2[n2++] = "--set", a2[n2++] = argv[k];
    if (run(a1, &wall, &rss)) return 1;
    printf("%d frames %dx%d, run.threads=%d: whole run %.1f s, peak RSS %.1f MiB (jolimas or its largest child)\n", o.frames, o.width, o.height, threads, wall, rss / 1024.0);
    json_t *sum;
    snprintf(p, sizeof p, "%s/sfm/summary.json", ws);
    if (jm_json_load(p, &sum)) return fprintf(stderr, "bench_video: %s\n", jm_last_error()), 1;
    const double loc = jm_json_num(sum, "localise_seconds"), nloc = jm_json_num(sum, "localised");
    printf("keyframes %.0f, localised %.0f, unlocalised %zu\n", jm_json_num(sum, "keyframes"), nloc, json_array_size(json_object_get(sum, "unlocalised")));
    json_decref(sum);
    printf("jolimas's own peak RSS %.1f MiB (the manifest's peak_rss_mib after export)\n", stage_value(ws, "export", "peak_rss_mib"));
    printf("stage        seconds   ms/frame\n");
    for (int k = 0; k < NST; k++) {
        sec[k] = stage_seconds(ws, stages[k]);
        printf("%-10s %9.1f %10.1f\n", stages[k], sec[k], 1000 * sec[k] / o.frames);
        if (k == 1)
            printf("  COLMAP   %9.1f            (%.0f%% of the run)\n  localise %9.1f %10.1f  (per localised frame)\n", sec[1] - loc,
                   100 * (sec[1] - loc) / wall, loc, nloc > 0 ? 1000 * loc / nloc : 0.0);
    }
    double w2;
    long r2;
    if (run(a2, &w2, &r2)) return 1;
    const double exp1 = stage_seconds(ws, "export") / o.frames;
    printf("export of a frame without overlay or cleaned frame: %.1f ms (%d threads)\n", 1000 * exp1, threads);
    /* the diffuse map is built once per capture (from at most detect.map_max_views frames): not a frame's cost */
    const double map = stage_value(ws, "detect", "map_seconds"), det = sec[3] - (map > 0 ? map : 0);
    printf("detect: the diffuse map's build %.1f s (once per capture), %.1f ms a frame besides\n", map, 1000 * det / o.frames);
    if (threads == 1) {
        const double lf = nloc > 0 ? 1000 * loc / nloc : 0.0, parts = lf + 1000 * (det + sec[6]) / o.frames + 1000 * exp1;
        printf("a frame that is not a keyframe, one core: localise %.1f + detect %.1f + predict %.1f + export %.1f = %.1f ms; with its frames stage (decoded, "
               "measured, written to images/) %.1f: %.1f ms\n",
               lf, 1000 * det / o.frames, 1000 * sec[6] / o.frames, 1000 * exp1, parts, 1000 * sec[0] / o.frames, parts + 1000 * sec[0] / o.frames);
    }
    return 0;
}
