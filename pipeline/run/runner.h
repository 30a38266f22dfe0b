/* Stage runner: runs a table of stages in order over a workspace, recording each in
 * manifest.json with a hash of its inputs and parameters, skipping stages that are up to date
 * and resuming at the first unfinished one after a kill. */
#ifndef JM_RUNNER_H
#define JM_RUNNER_H

#include "config.h"

#include <stddef.h>

typedef struct {
    const char *name;
    const char *section;        /* config sections or single keys hashed into the stage's key
                                   ("a,b,run.seed"), or NULL */
    const char *const *outputs; /* workspace-relative files/folders it writes, NULL-terminated;
                                   the first is always written, the rest may be optional */
    int (*run)(void *user);     /* returns 0 or a negative jm_status with the message set */
    /* NULL, or called after the stage's record (its seconds and warnings) is saved as done;
     * returns 0 or a jm_status (then the run fails, the stage stays done) */
    int (*recorded)(const char *workspace);
} jm_stage;

typedef struct {
    const char *workspace;
    const jm_config *config;
    const char *input_key; /* identity of the inputs (paths, sizes, times), hashed into stage 1 */
    const char *from;      /* re-run from this stage on (NULL: first out-of-date stage) */
    const char *until;     /* stop after this stage (NULL: last) */
    int force;             /* re-run every stage from `from` (or the first) on */
    int write_config;      /* write the effective configuration (config->ws/config.ini) once the checks passed and the manifest is saved, before any stage */
} jm_runner_opts;

/* Index of a stage by name, or -1. */
int jm_stage_index(const jm_stage *stages, size_t n, const char *name);

/* Runs the stages. Before any runs, the first stage to run and every later one up to --until
 * must own whatever lies at their outputs (the paths their manifest record lists; JM_ERR_USAGE
 * otherwise). A stage removes only what it owns before it runs, and its record then lists every
 * path it made, and the warnings it logged ("warnings": their texts, at most 100, and
 * "warnings_total"). A failing stage has its outputs removed, is recorded as failed with its
 * message, and its status is returned. The workspace folder must exist; a manifest.json that
 * cannot be read is JM_ERR_INPUT. With o->write_config, config.ini is written after the checks and
 * the manifest's first save, before any stage (a failure stops the run). */
int jm_runner_run(const jm_stage *stages, size_t n, const jm_runner_opts *o, void *user);

/* Runs only the last of the n stages (jolimas export): every earlier one must be done with its
 * outputs present (JM_ERR_INPUT naming the first that is not), and the last one must own what lies
 * at its outputs, as in jm_runner_run; its key chains on the key the stage before it was recorded
 * with, so a later jm_runner_run with the same configuration finds it up to date. */
int jm_runner_run_last(const jm_stage *stages, size_t n, const jm_runner_opts *o, void *user);

/* Records value under key in the running stage's manifest record (e.g. the seconds of one part
 * of it); nothing outside a stage. Called from the thread that runs the stage. */
void jm_runner_note(const char *key, double value);

/* Computes the key of every stage into keys[i] (17 bytes each: 16 hex digits + NUL). */
void jm_runner_keys(const jm_stage *stages, size_t n, const jm_runner_opts *o, char (*keys)[17]);

#endif
