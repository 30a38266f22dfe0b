/* jolimas batch --slurm and --status: a Slurm job array over the unfinished captures. */
#ifndef JM_BATCH_SLURM_H
#define JM_BATCH_SLURM_H

#include "list.h"

typedef struct {
    const char *partition, *time, *mem;
    int cpus, max_parallel;
} jm_slurm_opts;
int jm_batch_submit(const jm_batch *b, const jm_slurm_opts *o);
int jm_batch_status(const char *root);
/* Scheduler states of the last submission's tasks: active[i] as jm_batch_write_index takes it. */
void jm_batch_slurm_active(const jm_batch *b, int *active);

#endif
