#include "proc.h"

#include "../core/status.h"

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static volatile sig_atomic_t child_pid = 0;

int jm_proc_run(char *const argv[], const char *log_path, int *exit_code) { return jm_proc_run_ticking(argv, log_path, exit_code, 0, NULL, NULL); }

static double seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int jm_proc_run_ticking(char *const argv[], const char *log_path, int *exit_code, double every, void (*tick)(void *user, double elapsed),
                        void *user)
{
    *exit_code = -1;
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
        execvp(argv[0], argv);
        _exit(127);
    }
    child_pid = pid;
    close(fd);
    int st;
    pid_t w;
    double t0 = seconds(), next = every;
    for (;;) {
        w = waitpid(pid, &st, tick ? WNOHANG : 0);
        if (w < 0 && errno == EINTR) continue;
        if (w != 0) break;
        nanosleep(&(struct timespec){0, 100000000}, NULL); /* polled every 0.1 s */
        double el = seconds() - t0;
        if (el >= next) {
            tick(user, el);
            next += every;
        }
    }
    child_pid = 0;
    if (w < 0) return jm_fail(JM_ERR_IO, "%s: cannot wait for it: %s", argv[0], strerror(errno));
    *exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
    return JM_OK;
}

static void say(const char *s) { (void)!write(2, s, strlen(s)); }

static void on_signal(int sig)
{
    pid_t c = child_pid;
    say(sig == SIGINT ? "jolimas: interrupted (SIGINT)" : sig == SIGTERM ? "jolimas: terminated (SIGTERM)" : "jolimas: hung up (SIGHUP)");
    if (c > 0) {
        say("; stopping the child process");
        kill(c, SIGTERM);
        /* reap it (the main thread may reap it first: then ECHILD); SIGKILL after 5 s */
        for (int i = 0; i < 500; i++) {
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
