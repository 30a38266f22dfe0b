/* The jolimas executable on rendered captures: time per frame of each of our stages at 640x480,
 * 1280x720 and 1920x1080 (ground-truth cameras imported, so no COLMAP), our stages against
 * COLMAP's on the same capture, peak RSS against capture length, and 1 against 2 threads.
 * Peak RSS is the child's ru_maxrss from wait4 (jolimas itself, not the colmap subprocesses).
 * Usage: bench_pipeline [--quick]. Not part of the tests. */
#include "io/fs.h"
#include "io/json.h"
#include "core/status.h"
#include "tests/synth_scene.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static const char *const stages[] = {"frames", "sfm", "plane", "detect", "tracks", "quadrics", "predict", "export"};
#define NST 8

typedef struct {
    double sec[NST], wall;
    long rss_kb;
} result_t;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Renders o into dir/cap (once per dir) and runs jolimas on it into dir/ws. */
static int bench_run(const char *dir, const jm_synth_opts *o, int gt_cameras, int threads, result_t *r)
{
    char cap[600], ws[600], images[700], gt[700], th[64];
    snprintf(cap, sizeof cap, "%s/cap", dir);
    snprintf(ws, sizeof ws, "%s/ws", dir);
    snprintf(images, sizeof images, "%s/images", cap);
    snprintf(gt, sizeof gt, "%s/gt", cap);
    snprintf(th, sizeof th, "run.threads=%d", threads);
    if (!jm_is_dir(cap) && jm_synth_render(o, cap)) return fprintf(stderr, "render: %s\n", jm_last_error()), -1;
    jm_remove_tree(ws);
    double t0 = now();
    pid_t pid = fork();
    if (pid == 0) {
        freopen("/dev/null", "w", stderr);
        if (gt_cameras) execl(JM_BINARY_DIR "/jolimas", "jolimas", "run", images, "--colmap", gt, "-o", ws, "--set", th, "-q", (char *)NULL);
        else execl(JM_BINARY_DIR "/jolimas", "jolimas", "run", images, "-o", ws, "--set", th, "-q", (char *)NULL);
        _exit(127);
    }
    int st;
    struct rusage ru;
    if (pid < 0 || wait4(pid, &st, 0, &ru) != pid || !WIFEXITED(st) || WEXITSTATUS(st)) return fprintf(stderr, "jolimas run failed\n"), -1;
    r->wall = now() - t0;
    r->rss_kb = ru.ru_maxrss;
    char p[700];
    json_t *m;
    snprintf(p, sizeof p, "%s/manifest.json", ws);
    if (jm_json_load(p, &m)) return fprintf(stderr, "%s\n", jm_last_error()), -1;
    for (int k = 0; k < NST; k++) {
        char key[64];
        snprintf(key, sizeof key, "stages.%s.seconds", stages[k]);
        r->sec[k] = jm_json_num(m, key);
    }
    json_decref(m);
    return 0;
}

int main(int argc, char **argv)
{
    int quick = argc > 1 && !strcmp(argv[1], "--quick");
    char root[] = "/tmp/jm_bench_pipeline.XXXXXX", dir[600];
    if (!mkdtemp(root)) return 1;
    jm_synth_opts o;
    result_t r;
    int rc = 0;

    printf("per-stage time per frame, 30 frames, ground-truth cameras imported, 1 thread (ms)\n");
    printf("size       ");
    for (int k = 0; k < NST; k++) printf(" %8s", stages[k]);
    printf("    total\n");
    static const int sizes[3][2] = {{640, 480}, {1280, 720}, {1920, 1080}};
    for (int s = 0; s < (quick ? 1 : 3) && !rc; s++) {
        jm_synth_opts_init(&o);
        o.width = sizes[s][0], o.height = sizes[s][1], o.focal = 500.0 * o.width / 640;
        snprintf(dir, sizeof dir, "%s/size%d", root, s);
        if ((rc = bench_run(dir, &o, 1, 1, &r))) break;
        double tot = 0;
        printf("%4dx%-6d", o.width, o.height);
        for (int k = 0; k < NST; k++) printf(" %8.1f", 1000 * r.sec[k] / o.frames), tot += r.sec[k];
        printf(" %8.1f\n", 1000 * tot / o.frames);
        jm_remove_tree(dir);
    }

    if (!rc) {
        jm_synth_opts_init(&o);
        snprintf(dir, sizeof dir, "%s/colmap", root);
        if (!(rc = bench_run(dir, &o, 0, 0, &r))) {
            double ours = 0;
            for (int k = 0; k < NST; k++) ours += k == 1 ? 0 : r.sec[k];
            printf("\n30 frames 640x480 with COLMAP, 2 threads: COLMAP (sfm stage) %.1f s, our stages %.1f s (%.1f%% of the run)\n", r.sec[1], ours,
                   100 * ours / (ours + r.sec[1]));
        }
        jm_remove_tree(dir);
    }

    printf("\npeak RSS against capture length, 640x480, ground-truth cameras, 2 threads\nframes   peak RSS (MiB)   wall (s)\n");
    static const int lengths[3] = {30, 60, 120};
    for (int s = 0; s < (quick ? 2 : 3) && !rc; s++) {
        jm_synth_opts_init(&o);
        o.frames = lengths[s];
        snprintf(dir, sizeof dir, "%s/len%d", root, s);
        if ((rc = bench_run(dir, &o, 1, 2, &r))) break;
        printf("%6d   %14.1f   %8.1f\n", o.frames, r.rss_kb / 1024.0, r.wall);
        if (s != 1) {
            jm_remove_tree(dir);
            continue;
        }
        /* the same capture with 1 thread: scaling of our stages */
        result_t r1;
        if ((rc = bench_run(dir, &o, 1, 1, &r1))) break;
        double t1 = 0, t2 = 0;
        for (int k = 0; k < NST; k++) t1 += r1.sec[k], t2 += r.sec[k];
        printf("         threads 1 -> 2 on %d frames: %.2f s -> %.2f s (x%.2f; detect x%.2f, export x%.2f)\n", o.frames, t1, t2, t1 / t2,
               r1.sec[3] / r.sec[3], r1.sec[7] / r.sec[7]);
        jm_remove_tree(dir);
    }
    jm_remove_tree(root);
    return rc ? 1 : 0;
}
