/* detections.json, every frame's detected highlights: its one writer and its one reader. The
 * file is written and read a frame at a time (a long video's whole tree would be ~5x the file). */
#ifndef JM_DETECTIONS_FILE_H
#define JM_DETECTIONS_FILE_H

#include "../../specular/detect.h"
#include "scene.h"

#include <jansson.h>
#include <stddef.h>

/* The file's name in a workspace (or in a `jolimas detect` folder). */
extern const char jm_detections_file_name[];

/* One frame's detections as JSON (new reference): its name, the detector's threshold and diffuse
 * level, and per blob its centroid, area, box, ellipse and dual conic (when fitted), flags and
 * contour samples. */
json_t *jm_detection_to_json(const char *name, const jm_detection *d);

/* Writes dir/detections.json atomically from each frame's entry as jm_json_dump's text. */
int jm_detections_file_save(const char *dir, char *const *frames, size_t n);

/* Reads ws/detections.json into s's frames (undistorted through s->cam; s->n frames, which the
 * file must match). */
int jm_detections_file_load(const char *ws, jm_scene *s);

/* counts[i]: the highlights detected in frame i (n frames); 0 where the file says nothing. */
int jm_detections_file_counts(const char *ws, size_t n, size_t *counts);

#endif
