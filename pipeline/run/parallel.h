/* The per-frame parallel loop of the stages. */
#ifndef JM_PARALLEL_H
#define JM_PARALLEL_H

#include <stddef.h>

/* Runs fn(user, i) for every i in [0, n) on `threads` threads (0: all cores), in any order, with
 * a progress line labelled `label`. fn must be safe to run for different i at once and report a
 * failure as a jm_status with its message set. Returns the failure of the first failing frame
 * in frame order as "frame <i + 1>: <message>", or JM_OK; every frame runs either way. */
int jm_parallel_frames(const char *label, size_t n, int threads, int (*fn)(void *user, size_t i), void *user);

/* The threads run.threads = `threads` means: itself, or every core for 0. */
int jm_threads(int threads);

#endif
