/* sfm/summary.json, what the sfm stage did (keyframes, localised frames, the focal recheck, the
 * view check): its one writer and its one reader. */
#ifndef JM_SFM_SUMMARY_H
#define JM_SFM_SUMMARY_H

#include <jansson.h>

/* Writes ws/sfm/summary.json atomically (the folder exists). Does not take ownership. */
int jm_sfm_summary_save(const char *ws, const json_t *summary);

/* Reads it (the caller decrefs *summary), or *summary = NULL when there is none (an older
 * workspace); a file that cannot be read is JM_ERR_INPUT. */
int jm_sfm_summary_load(const char *ws, json_t **summary);

#endif
