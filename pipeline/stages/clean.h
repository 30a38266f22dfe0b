/* Part of the export stage: cleaned/<stem>.png for every frame: highlights filled from other views through the plane homographies, inpainted where no view has them. */
#ifndef JM_CLEAN_H
#define JM_CLEAN_H

#include "../run/context.h"
#include "../workspace/scene.h"
#include "../workspace/lights_file.h"
#include "../workspace/workspace.h"

/* Writes into ctx->ws; 0 or a jm_status with the message set. */
int jm_export_cleaned(jm_ctx *ctx, const jm_scene *s);

#endif
