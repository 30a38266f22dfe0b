#include "proc.h"

#include "../core/status.h"
#include "fs.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* The running children, for the signal handler (0: a free slot). */
#define MAX_CHILDREN 64
static volatile sig_atomic_t children[MAX_CHILDREN];

static void track(pid_t pid, pid_t old)
{
    for (int i = 0; i < MAX_CHILDREN; i++)
        if (children[i] == old) {
            children[i] = pid;
            return;
        }
}

int jm_proc_spawn(char *const argv[], const char *log_path, const char *cwd, long *pid_out)
{
    *pid_out = -1;
    int fd = open(log_path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) return jm_fail(JM_ERR_IO, "%s: cannot open: %s", log_path, strerror(errno));
    dprintf(fd, "\n$");
    for (int i = 0; argv[i]; i++) dprintf(fd, " %s", argv[i]);
    dprintf(fd, "\n");
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid < 0) {
        int err = errno;
        close(fd);
        return jm_fail(JM_ERR_IO, "%s: cannot start: %s", argv[0], strerror(err));
    }
    if (pid == 0) {
        /* die with jolimas, even if it is SIGKILLed */
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (getppid() != parent) _exit(128 + SIGTERM);
        /* exec resets the caught signals to their default actions */
        dup2(fd, 1);
        dup2(fd, 2);
        close(fd);
        int devnull = open("/dev/null", O_RDONLY);
        if (devnull >= 0) dup2(devnull, 0);
        if (cwd && chdir(cwd) != 0) _exit(127);
        execvp(argv[0], argv);
        _exit(127);
    }
    track(pid, 0);
    close(fd);
    *pid_out = pid;
    return JM_OK;
}

static double seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int jm_proc_wait(long pid, long *which, int *exit_code, double every, void (*tick)(void *user, double elapsed), void *user)
{
    int st;
    pid_t w;
    double t0 = seconds(), next = every;
    for (;;) {
        w = waitpid((pid_t)pid, &st, tick ? WNOHANG : 0);
        if (w < 0 && errno == EINTR) continue;
        if (w != 0) break;
        nanosleep(&(struct timespec){0, 100000000}, NULL); /* polled every 0.1 s */
        double el = seconds() - t0;
        if (el >= next) {
            tick(user, el);
            next += every;
        }
    }
    if (w < 0) return jm_fail(JM_ERR_IO, "cannot wait for a child process: %s", strerror(errno));
    track(0, w);
    if (which) *which = w;
    *exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    return JM_OK;
}

int jm_proc_run(char *const argv[], const char *log_path, int *exit_code) { return jm_proc_run_ticking(argv, log_path, exit_code, 0, NULL, NULL); }

int jm_proc_run_ticking(char *const argv[], const char *log_path, int *exit_code, double every, void (*tick)(void *user, double elapsed),
                        void *user)
{
    long pid;
    *exit_code = -1;
    int rc = jm_proc_spawn(argv, log_path, NULL, &pid);
    return rc ? rc : jm_proc_wait(pid, NULL, exit_code, every, tick, user);
}

int jm_proc_capture(char *const argv[], int *exit_code, char **out)
{
    char tmpl[] = "/tmp/jm_proc.XXXXXX", *text = NULL;
    *out = NULL;
    int fd = mkstemp(tmpl);
    if (fd < 0) return jm_fail(JM_ERR_IO, "cannot create a temp file: %s", strerror(errno));
    close(fd);
    int rc = jm_proc_run(argv, tmpl, exit_code);
    if (!rc) rc = jm_read_file(tmpl, &text, NULL);
    unlink(tmpl);
    if (rc) return rc;
    const char *nl = strchr(text + 1, '\n'); /* after jm_proc_run's "\n$ argv...\n" */
    *out = strdup(nl ? nl + 1 : "");
    free(text);
    return *out ? JM_OK : jm_nomem(NULL);
}

static void say(const char *s) { (void)!write(2, s, strlen(s)); }

static void on_signal(int sig)
{
    say(sig == SIGINT ? "jolimas: interrupted (SIGINT)" : sig == SIGTERM ? "jolimas: terminated (SIGTERM)" : "jolimas: hung up (SIGHUP)");
    int any = 0;
    for (int k = 0; k < MAX_CHILDREN; k++)
        if (children[k] > 0) {
            if (!any) say("; stopping the child process");
            any = 1;
            kill(children[k], SIGTERM);
        }
    /* reap them (the main thread may reap one first: then ECHILD); SIGKILL after 5 s */
    for (int k = 0; k < MAX_CHILDREN; k++) {
        pid_t c = children[k];
        for (int i = 0; c > 0 && i < 500; i++) {
            pid_t w = waitpid(c, NULL, WNOHANG);
            if (w == c || (w < 0 && errno != EINTR)) break;
            if (i == 499) {
                kill(c, SIGKILL);
                waitpid(c, NULL, 0);
            }
            struct timespec ts = {0, 10000000};
            nanosleep(&ts, NULL);
        }
    }
    say("; the workspace resumes on the next run\n");
    signal(sig, SIG_DFL);
    raise(sig);
}

void jm_proc_stop_on_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaddset(&sa.sa_mask, SIGINT);
    sigaddset(&sa.sa_mask, SIGTERM);
    sigaddset(&sa.sa_mask, SIGHUP);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
}
