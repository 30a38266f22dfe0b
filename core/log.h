/* Logging to stderr with levels, and a progress reporter for loops over frames. */
#ifndef JM_LOG_H
#define JM_LOG_H

#include <stdio.h>

typedef enum { JM_LOG_ERROR = 0, JM_LOG_WARN = 1, JM_LOG_INFO = 2, JM_LOG_DEBUG = 3 } jm_log_level;

/* Sets the global level (default JM_LOG_INFO); messages above it are dropped. */
void jm_log_set_level(jm_log_level level);

void jm_log(jm_log_level level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
#define jm_error(...) jm_log(JM_LOG_ERROR, __VA_ARGS__)
#define jm_warn(...) jm_log(JM_LOG_WARN, __VA_ARGS__)
#define jm_info(...) jm_log(JM_LOG_INFO, __VA_ARGS__)
#define jm_debug(...) jm_log(JM_LOG_DEBUG, __VA_ARGS__)

/* Every warning's text (without the "jolimas: warning: " prefix) is also handed to fn(user, text)
 * while a hook is set, whatever the level (the stage runner keeps a stage's warnings in its
 * manifest record). NULL removes the hook. Calls are serialised; set it while no
 * other thread logs. */
void jm_log_set_warn_hook(void (*fn)(void *user, const char *text), void *user);

/* Progress of one loop: a redrawn bar with ETA when the log stream is a terminal, otherwise a
 * plain line at every 10 %. Silent below JM_LOG_INFO. */
typedef struct {
    const char *label;
    long total, done;
    double t0, last_print;
    int tty, last_decile;
} jm_progress;

void jm_progress_begin(jm_progress *p, const char *label, long total);
void jm_progress_step(jm_progress *p);
void jm_progress_end(jm_progress *p);

/* Monotonic seconds. */
double jm_now(void);

#endif
