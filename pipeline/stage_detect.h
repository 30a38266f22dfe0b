#ifndef JM_STAGE_DETECT_H
#define JM_STAGE_DETECT_H

#include "../specular/detect.h"
#include "config.h"

#include <jansson.h>

/* Detector options from the [detect] section. */

/* One frame's detections as JSON (new reference). */
json_t *jm_detection_to_json(const char *name, const jm_detection *d);

/* `jolimas detect IMAGE... -o DIR`: masks, overlays and detections.json for single images. */
int jm_cmd_detect(int nimages, char **images, const char *outdir, const jm_config *cfg);

#endif
