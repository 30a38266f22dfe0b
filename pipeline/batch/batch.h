/* jolimas batch: many captures, each into ROOT/<name>/ with the stage runner (jolimas run in a
 * child process), side by side on one machine (--jobs) or as a Slurm job array (--slurm);
 * ROOT/index.json and ROOT/index.html list every capture's state. */
#ifndef JM_BATCH_H
#define JM_BATCH_H

#include "list.h"

/* Runs capture i with `threads` threads, waits, and records the result; *code gets its exit code. */
int jm_batch_run_capture(const jm_batch *b, int i, int threads, int *code);

int jm_cmd_batch(int argc, char **argv);

#endif
