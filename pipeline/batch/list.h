/* jolimas batch's capture list (LIST parsed, ROOT/batch.json) and each capture's state. */
#ifndef JM_BATCH_LIST_H
#define JM_BATCH_LIST_H

#include <jansson.h>

#define JM_BATCH_MAX_SETS 32

/* One capture of the list. */
typedef struct {
    char name[128];
    char input[4096];  /* a video or an image folder (absolute) */
    char colmap[4096]; /* a COLMAP model to use, or "" */
    char sets[JM_BATCH_MAX_SETS][512];
    int nsets, line;
    char sig[17]; /* hash of what the run is given (its arguments, the config file's bytes) */
} jm_bcap;

typedef struct {
    char root[4096], list[4096], config[4096]; /* absolute; config "" when none */
    jm_bcap *caps;
    int n;
} jm_batch;

typedef enum { JM_BATCH_PENDING = 0, JM_BATCH_RUNNING, JM_BATCH_DONE, JM_BATCH_FAILED } jm_batch_state;
extern const char *const jm_batch_state_names[4];

/* Parses LIST (one capture per line: INPUT [--name N] [--colmap DIR] [--set S.K=V]..., quotes
 * as in a shell, # comments; relative paths are relative to LIST's folder) into b for root. A
 * folder holding images/ and sparse/0 (or sparse/) is a COLMAP project: its images with that
 * model. Errors name LIST:line. */
int jm_batch_parse(const char *list, const char *root, const char *config, jm_batch *b);
void jm_batch_free(jm_batch *b);
int jm_batch_save(const jm_batch *b);               /* ROOT/batch.json */
int jm_batch_load(const char *root, jm_batch *b);   /* JM_ERR_INPUT when ROOT is no batch */

/* Capture i's state from its result record (ROOT/logs/<name>.json) and its manifest: done (its
 * last run succeeded with the same arguments and every stage is done), failed (its last run
 * failed), else pending. *rec gets the record (or NULL; the caller frees it). */
jm_batch_state jm_batch_capture_state(const jm_batch *b, int i, json_t **rec);

/* Everything about b's captures that can be checked without running them: every input exists and
 * is readable (a video, or a folder of at least 3 images), every --colmap folder exists, the -c
 * file and every --set parse, and the batch's folder can be written. Each problem is logged as an
 * error line (LIST:line: capture: reason); JM_ERR_USAGE with their count if there is any. */
int jm_batch_validate(const jm_batch *b);

#endif
