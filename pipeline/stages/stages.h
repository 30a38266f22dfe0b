/* The stages of `jolimas run` (one file each) and their table. */
#ifndef JM_STAGES_H
#define JM_STAGES_H

#include "../../sfm/colmap_model.h"
#include "../../sfm/plane.h"
#include "../run/context.h"
#include "../run/runner.h"

/* The stage table, in the order of JM_STAGES (workspace.h). */
extern const jm_stage jm_pipeline_stages[];
extern const size_t jm_pipeline_stage_count;

/* Stage entry points (each in its file); 0 or a negative jm_status with the message set. */
int jm_stage_frames(jm_ctx *ctx);
int jm_stage_sfm(jm_ctx *ctx);
int jm_stage_plane(jm_ctx *ctx);
int jm_stage_detect(jm_ctx *ctx);
int jm_stage_tracks(jm_ctx *ctx);
int jm_stage_quadrics(jm_ctx *ctx);
int jm_stage_predict(jm_ctx *ctx);
int jm_stage_export(jm_ctx *ctx);

/* The detector alone (no poses, no diffuse map) on the named images of dir, one thread: each
 * mask into maskdir, texts[i] the image's detections as jm_json_dump's text (the caller frees
 * them), counts[i] its highlights. For `jolimas detect`. */
int jm_detect_images(char **names, size_t n, const char *dir, const char *maskdir, const jm_config *cfg, char **texts, int *counts);

/* The plane of model m's points (plane.given, or the model workspace's for jolimas predict, or
 * RANSAC with the [plane] keys) and *scale, the points' median distance to the mean camera
 * centre; errors name `what`. The plane stage's, and the sfm stage's for localising frames. */
int jm_model_plane(const jm_ctx *ctx, const jm_colmap_model *m, const char *what, jm_plane *pl, double *scale);

#endif
