/* Part of the export stage: report.json and a self-contained report.html (light positions seen from above, on/off timeline, detections and detect/predict agreement per frame, stage timings). agree[i] is the IoU of frame i's detected and predicted masks, -1 when both are empty; nothing is kept. */
#ifndef JM_REPORT_H
#define JM_REPORT_H

#include "context.h"
#include "scene.h"
#include "lightsfile.h"
#include "workspace.h"

/* Writes into ctx->ws; 0 or a jm_status with the message set. */
int jm_export_report(jm_ctx *ctx, const jm_scene *s, const jm_lights *L, const double *agree);

#endif
