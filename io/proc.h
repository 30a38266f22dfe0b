/* Child processes (COLMAP): run with argv (never a shell), output appended to a log, and stopped
 * with their parent: by the signal handlers below on SIGINT/SIGTERM/SIGHUP, and by the kernel
 * (PR_SET_PDEATHSIG) if jolimas is killed outright. */
#ifndef JM_PROC_H
#define JM_PROC_H

/* Runs argv[0] (looked up on PATH) with argv, stdin from /dev/null, stdout and stderr appended to
 * log_path (after a "$ argv..." line). *exit_code gets the child's exit code, 127 if it could not
 * be started, 128 + N if signal N ended it. JM_ERR_IO with the message set if the log cannot be
 * opened or the child cannot be created or waited for. */
int jm_proc_run(char *const argv[], const char *log_path, int *exit_code);

/* The same, calling tick(user, seconds since the start) every `every` seconds while the child
 * runs (to show a long step's progress). */
int jm_proc_run_ticking(char *const argv[], const char *log_path, int *exit_code, double every, void (*tick)(void *user, double elapsed),
                        void *user);

/* Runs argv as jm_proc_run does with its output going to a temporary file (removed), and hands
 * that output back in *out (malloc'ed, NUL-terminated; the caller frees it). */
int jm_proc_capture(char *const argv[], int *exit_code, char **out);

/* Starts argv as jm_proc_run does (in folder cwd unless NULL; 127 from the child if it cannot go
 * there) and returns at once with its pid; several may run at a time. */
int jm_proc_spawn(char *const argv[], const char *log_path, const char *cwd, long *pid);

/* Waits for child pid (-1: any child), calling tick as jm_proc_run_ticking does (NULL: none);
 * *which (may be NULL) gets the pid that ended and *exit_code its code as jm_proc_run gives it. */
int jm_proc_wait(long pid, long *which, int *exit_code, double every, void (*tick)(void *user, double elapsed), void *user);

/* Installs handlers for SIGINT, SIGTERM and SIGHUP: the running child (if any) is sent SIGTERM
 * and reaped (SIGKILL after 5 s), a one-line note goes to stderr, and the process then dies of
 * the same signal (exit status 128 + N in a shell); every running child is stopped so. Locks held with fcntl are released by the
 * kernel; a stage that was running is resumed by the next run. */
void jm_proc_stop_on_signals(void);

#endif
