/* Kill and resume: jolimas run is SIGKILLed at 20 random moments; each re-run completes and its
 * outputs are byte-identical to an uninterrupted run, with no temp file left. Also: outputs are
 * identical with 1 and 2 threads. */
#include "testutil.h"

#include "io/fs.h"
#include "core/rng.h"
#include "core/log.h"
#include "core/status.h"
#include "synth_scene.h"

#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <fcntl.h>
#include <unistd.h>

static char tmp[256], cap[512];

static pid_t start(const char *ws, const char *threads)
{
    pid_t pid = fork();
    if (pid == 0) {
        char exe[600], img[600], gt[600], th[64];
        snprintf(exe, sizeof exe, "%s/jolimas", JM_BINARY_DIR);
        snprintf(img, sizeof img, "%s/images", cap);
        snprintf(gt, sizeof gt, "%s/gt", cap);
        snprintf(th, sizeof th, "run.threads=%s", threads);
        char log[600];
        snprintf(log, sizeof log, "%s.log", ws); /* the last run's messages, shown when it fails */
        int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(fd, 1), dup2(fd, 2);
        execl(exe, exe, "run", img, "--colmap", gt, "-o", ws, "--set", th, "-q", (char *)NULL);
        _exit(127);
    }
    return pid;
}

static int finish(pid_t pid)
{
    int st;
    waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Same files with the same bytes, ignoring what records time or the machine (manifest, report,
 * logs, the effective config). */
static int same_outputs(const char *a, const char *b)
{
    char cmd[2048];
    snprintf(cmd, sizeof cmd, "diff -r -q -x manifest.json -x report.json -x report.html -x config.ini -x logs %s %s >&2", a, b); /* names what differs */
    return system(cmd) == 0;
}

static int no_temp_files(const char *ws)
{
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "test -z \"$(find %s -name '*.tmp.*' -o -name 'tmp.*')\"", ws);
    return system(cmd) == 0;
}

static void test_kill_resume_and_threads(void **s)
{
    (void)s;
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = 12, o.width = 320, o.height = 240, o.focal = 250;
    assert_int_equal(jm_synth_render(&o, cap), 0);
    char ref[512], one[512];
    snprintf(ref, sizeof ref, "%s/ref", tmp);
    snprintf(one, sizeof one, "%s/one", tmp);
    double t0 = jm_now();
    assert_int_equal(finish(start(ref, "2")), 0);
    double T = jm_now() - t0;
    assert_int_equal(finish(start(one, "1")), 0);
    assert_true(same_outputs(ref, one)); /* 1 and 2 threads */
    jm_rng r;
    jm_rng_seed(&r, 42);
    /* 20 runs killed mid-way: a run that finishes before its kill (the machine's load moves the
     * timing) does not count and is tried again with an earlier kill */
    int killed = 0, tries = 0;
    double span = T;
    while (killed < 20 && tries < 80) {
        char ws[512];
        snprintf(ws, sizeof ws, "%s/k%02d", tmp, tries++);
        pid_t pid = start(ws, "2");
        struct timespec d = {0, 0};
        double wait = span * jm_rng_uniform(&r);
        d.tv_sec = (time_t)wait, d.tv_nsec = (long)((wait - (double)d.tv_sec) * 1e9);
        nanosleep(&d, NULL);
        kill(pid, SIGKILL);
        int st;
        waitpid(pid, &st, 0);
        if (WIFSIGNALED(st)) killed++;
        else span *= 0.8;
        int rc = finish(start(ws, "2"));
        if (rc) {
            char cmd[1200];
            snprintf(cmd, sizeof cmd, "cat %s.log >&2", ws);
            if (system(cmd)) {}
            fail_msg("run %d killed after %.2f s of %.2f s: the resumed run exited with %d", tries, wait, T, rc);
        }
        if (!same_outputs(ref, ws)) fail_msg("run %d killed after %.2f s of %.2f s: outputs differ", tries, wait, T);
        assert_true(no_temp_files(ws));
        jm_remove_tree(ws);
    }
    print_message("%d runs killed mid-way in %d tries (uninterrupted run %.2f s); every resumed run matched\n", killed, tries, T);
    assert_int_equal(killed, 20);
    jm_remove_tree(tmp);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_kill_resume_and_threads)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
