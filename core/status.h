/* Status codes and the thread-local error message shared by every jolimas module. */
#ifndef JM_STATUS_H
#define JM_STATUS_H

#include <stddef.h>

/* Every fallible jolimas call returns 0 on success or one of these negative codes. */
typedef enum {
    JM_OK = 0,
    JM_ERR_USAGE = -1,       /* bad command line or config value */
    JM_ERR_INPUT = -2,       /* unreadable or invalid input file */
    JM_ERR_COLMAP = -3,      /* colmap missing, failed, or produced no usable model */
    JM_ERR_GEOMETRY = -4,    /* degenerate geometry: no plane, no light, no ellipse */
    JM_ERR_IO = -5,          /* cannot write the workspace */
    JM_ERR_NOMEM = -7,
    JM_ERR_INTERNAL = -8,
    JM_ERR_BATCH = -9        /* a batch in which some capture failed (each recorded) */
} jm_status;

/* Sets the thread-local message (printf format) and returns status, so callers write
 * `return jm_fail(JM_ERR_INPUT, "%s: frame %d: ...", path, i);`. */
int jm_fail(int status, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* JM_ERR_NOMEM with the one spelling of its message: "<where>: out of memory", or "out of memory"
 * when where is NULL. */
int jm_nomem(const char *where);

/* The last message set on this thread (never NULL; empty when none). Owned by the library. */
const char *jm_last_error(void);

/* Clears the thread-local message. */
void jm_clear_error(void);

/* One worker's outcome in a parallel loop: its status and, on failure, its message (which is
 * thread-local, so it is copied before the loop ends). */
typedef struct {
    int rc;
    char msg[512];
} jm_outcome;

/* o->rc = rc and, on failure, this thread's message copied into o->msg; returns rc. */
int jm_outcome_set(jm_outcome *o, int rc);

/* The first failure of o[0..n-1] raised on this thread (its status and message), its index into
 * *at (when at is not NULL); JM_OK when none failed. */
int jm_outcome_raise(const jm_outcome *o, size_t n, size_t *at);

/* Process exit code documented in README.md for a status (0 for JM_OK). */
int jm_exit_code(int status);

#endif
