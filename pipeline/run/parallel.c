#include "parallel.h"

#include "../../core/log.h"
#include "../../core/status.h"

#include <omp.h>
#include <stdio.h>
#include <stdlib.h>

int jm_parallel_frames(const char *label, size_t n, int threads, int (*fn)(void *user, size_t i), void *user)
{
    int *rcs = calloc(n ? n : 1, sizeof *rcs);
    char (*msgs)[512] = calloc(n ? n : 1, sizeof *msgs);
    if (!rcs || !msgs) {
        free(rcs);
        free(msgs);
        return jm_nomem(label);
    }
    jm_progress pr;
    jm_progress_begin(&pr, label, (long)n);
    if (threads > 0) omp_set_num_threads(threads);
#pragma omp parallel for schedule(dynamic, 1)
    for (long i = 0; i < (long)n; i++) {
        rcs[i] = fn(user, (size_t)i);
        if (rcs[i]) snprintf(msgs[i], sizeof msgs[i], "%s", jm_last_error());
#pragma omp critical
        jm_progress_step(&pr);
    }
    jm_progress_end(&pr);
    int rc = JM_OK;
    for (size_t i = 0; i < n && !rc; i++)
        if (rcs[i]) rc = jm_fail(rcs[i], "frame %zu: %s", i + 1, msgs[i]);
    free(rcs);
    free(msgs);
    return rc;
}

int jm_threads(int threads) { return threads > 0 ? threads : omp_get_num_procs(); }
