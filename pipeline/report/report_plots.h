/* The report's SVG plots: cameras, plane and lights to scale from above and from the side, the
 * on/off timeline with each frame's evidence, and the detection/prediction agreement per frame. */
#ifndef JM_REPORT_PLOTS_H
#define JM_REPORT_PLOTS_H

#include "html.h"
#include "../workspace/lights_file.h"
#include "../workspace/scene.h"

/* Light l's colour in every plot, overlay and thumbnail caption (CSS; l % 6). */
extern const char *const jm_report_colours[6];

/* Top view (the plane's u, v axes) and side view (u and the height above the plane), one scale. */
void jm_report_views(jm_sbuf *h, const jm_scene *s, const jm_lights *L);

/* ndet[i]: detected highlights in frame i; cw: the width of one frame's column in pixels. */
void jm_report_timeline(jm_sbuf *h, const jm_scene *s, const jm_lights *L, const size_t *ndet, double cw);

/* agree[i]: IoU of frame i's detected and predicted masks, -1 when both are empty. */
void jm_report_agreement(jm_sbuf *h, const jm_scene *s, const double *agree, double cw);

#endif
