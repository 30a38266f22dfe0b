#include "parallel.h"

#include "../../core/log.h"
#include "../../core/status.h"

#include <omp.h>
#include <stdio.h>
#include <stdlib.h>

int jm_parallel_frames(const char *label, size_t n, int threads, int (*fn)(void *user, size_t i), void *user)
{
    jm_outcome *o = calloc(n ? n : 1, sizeof *o);
    if (!o) return jm_nomem(label);
    jm_progress pr;
    jm_progress_begin(&pr, label, (long)n);
    if (threads > 0) omp_set_num_threads(threads);
#pragma omp parallel for schedule(dynamic, 1)
    for (long i = 0; i < (long)n; i++) {
        jm_outcome_set(&o[i], fn(user, (size_t)i));
#pragma omp critical
        jm_progress_step(&pr);
    }
    jm_progress_end(&pr);
    size_t at = 0;
    int rc = jm_outcome_raise(o, n, &at);
    if (rc) rc = jm_fail(rc, "frame %zu: %s", at + 1, jm_last_error());
    free(o);
    return rc;
}

int jm_threads(int threads) { return threads > 0 ? threads : omp_get_num_procs(); }
