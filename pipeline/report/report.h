/* Part of the export stage: report.json and a self-contained report.html (a contact sheet of
 * thumbnails, the lights to scale from above and from the side with a table of their fits, the
 * on/off timeline with each frame's evidence, detection/prediction agreement per frame, the
 * reconstruction check, stage timings and the run's warnings). The timings and warnings come from
 * the manifest: jm_report_finish rewrites them once the export stage itself is recorded. */
#ifndef JM_REPORT_H
#define JM_REPORT_H

#include "../run/context.h"
#include <jansson.h>
#include "../workspace/lights_file.h"
#include "../workspace/scene.h"

/* A light whose predicted mask and nearby detections agree less than this (IoU) in a frame
 * where it is on counts as predicted but not detected there. */
#define JM_REPORT_MISS_IOU 0.05

/* What the export measured per frame for the report (n frames, nl lights). */
typedef struct {
    double *agree;          /* n: IoU of the detected and predicted masks, -1 when both are empty */
    double *light_iou;      /* n x nl (frame-major): IoU of light l's predicted mask and the detections
                               in its box grown by half its size each way; NAN where not predicted */
    unsigned char *sheet;   /* n: 1 for the frames on the contact sheet */
    unsigned char **thumb;  /* n: a sheet frame's thumbnail (JPEG bytes, the overlay downscaled by
                               jm_report_thumb_factor), NULL for the others */
    size_t *thumb_n;
    unsigned char *overlay; /* n: 1 where overlays/<stem>.jpg was written */
} jm_report_data;

int jm_report_data_alloc(jm_report_data *d, size_t n, int nl);
void jm_report_data_free(jm_report_data *d, size_t n);

/* The integer downscale of a frame of this width to a thumbnail (about 240 px wide). */
int jm_report_thumb_factor(int width);

/* Marks d->sheet: the frames that get overlays (every frame with export.every_frame, else the
 * keyframes), every k-th of them so that at most 120 are shown. */
void jm_report_pick_sheet(const jm_scene *s, int every_frame, jm_report_data *d);

/* Writes report.json and report.html into ctx->ws; 0 or a jm_status with the message set. */
int jm_export_report(jm_ctx *ctx, const jm_scene *s, const jm_lights *L, const jm_report_data *d);

/* Rewrites the stage timings and warnings of ws's report (html and json) from its manifest;
 * nothing to do when there is no report. */
int jm_report_finish(const char *ws);

/* report.json's one reader: *rep gets its tree (the caller decrefs it), or NULL when there is none
 * (the export has not run); a file that cannot be read is JM_ERR_INPUT. */
int jm_report_load(const char *ws, json_t **rep);

#endif
