/* Part of the export stage: dense/: COLMAP image_undistorter's workspace, with dense/masks/<image name>.png drawn in the undistorted cameras (0 = specular). */
#ifndef JM_EXPORT_DENSE_H
#define JM_EXPORT_DENSE_H

#include "../run/context.h"
#include "../workspace/scene.h"
#include "../workspace/lights_file.h"
#include "../workspace/workspace.h"

/* Writes into ctx->ws; 0 or a jm_status with the message set. */
int jm_export_dense(jm_ctx *ctx, const jm_scene *s, const jm_lights *L);

#endif
