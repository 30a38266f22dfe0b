/* jolimas batch --jobs 2 against the same captures run one after another (issue 20): N generator
 * captures (default 6; FRAMES frames at WxH, default 24 at 480x360, different seeds), each through
 * real COLMAP. First `jolimas run` on each in turn with its default threads (all cores), then one
 * `jolimas batch --jobs JOBS` (default 2) over all of them; prints both wall times, their ratio,
 * and whether every capture's outputs are byte-identical (diff -r, leaving out the files that
 * record times, the machine or COLMAP's own working files: manifest.json, report.*, config.ini,
 * logs/, sfm/, jolimas.lock). Usage: bench_batch [N] [FRAMES] [WxH] [JOBS] [DIR]; $JOLIMAS names the
 * executable (default the build's). Not a test. */
#include "core/status.h"
#include "io/fs.h"
#include "tests/synth_scene.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int sh(const char *cmd)
{
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

int main(int argc, char **argv)
{
    int n = argc > 1 ? atoi(argv[1]) : 6, frames = argc > 2 ? atoi(argv[2]) : 24, w = 480, h = 360, jobs = argc > 4 ? atoi(argv[4]) : 2;
    if (argc > 3 && sscanf(argv[3], "%dx%d", &w, &h) != 2) return fprintf(stderr, "bench_batch: WxH expected, not %s\n", argv[3]), 2;
    char dir[512], p[1024], cmd[4096];
    snprintf(dir, sizeof dir, "%s", argc > 5 ? argv[5] : "/tmp/jm_bench_batch");
    jm_remove_tree(dir);
    jm_mkdir_p(dir);
    snprintf(p, sizeof p, "%s/list.txt", dir);
    FILE *list = fopen(p, "w");
    for (int k = 0; k < n; k++) {
        jm_synth_opts o;
        jm_synth_opts_init(&o);
        o.frames = frames, o.width = w, o.height = h, o.focal = 0.78 * w, o.seed = 100 + (unsigned long long)k;
        o.light[0][0] += 0.05 * k; /* each capture its own scene */
        snprintf(p, sizeof p, "%s/cap%d", dir, k);
        if (jm_synth_render(&o, p)) return fprintf(stderr, "bench_batch: %s\n", jm_last_error()), 1;
        fprintf(list, "cap%d/images\n", k);
    }
    fclose(list);
    const char *bin = getenv("JOLIMAS") ? getenv("JOLIMAS") : JM_BINARY_DIR "/jolimas";
    double t0 = now();
    for (int k = 0; k < n; k++) {
        snprintf(cmd, sizeof cmd, "%s run %s/cap%d/images -o %s/seq/cap%d -q", bin, dir, k, dir, k);
        if (sh(cmd)) return fprintf(stderr, "bench_batch: %s failed\n", cmd), 1;
    }
    double seq = now() - t0;
    t0 = now();
    snprintf(cmd, sizeof cmd, "%s batch %s/list.txt -o %s/batch --jobs %d -q", bin, dir, dir, jobs);
    if (sh(cmd)) return fprintf(stderr, "bench_batch: %s failed\n", cmd), 1;
    double bat = now() - t0;
    int same = 0;
    for (int k = 0; k < n; k++) {
        snprintf(cmd, sizeof cmd, "diff -r -q -x manifest.json -x report.json -x report.html -x config.ini -x logs -x sfm -x jolimas.lock %s/seq/cap%d %s/batch/cap%d",
                 dir, k, dir, k);
        same += sh(cmd) == 0;
    }
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    printf("bench_batch: %d captures of %d frames at %dx%d on %ld cores: one after another %.1f s, batch --jobs %d %.1f s (%.2fx of it); "
           "%d of %d captures byte-identical\n", n, frames, w, h, cores, seq, jobs, bat, bat / seq, same, n);
    return same == n ? 0 : 1;
}
