/* Paths inside a workspace, its stages' names, and quadrics.fit_frames' ranges. */
#ifndef JM_WORKSPACE_H
#define JM_WORKSPACE_H

#include <stddef.h>

/* The stages of `jolimas run`, in order: the one list (the stage table and the manifest's readers
 * expand it). */
#define JM_STAGES(X) X(frames) X(sfm) X(plane) X(detect) X(tracks) X(quadrics) X(predict) X(export)
#define JM_STAGE_NAME_(s) #s,
/* Their names, NULL-terminated. */
extern const char *const jm_stage_names[];

/* out = ws/rel; JM_ERR_IO if too long. */
int jm_ws_path(char *out, size_t n, const char *ws, const char *rel);

/* Whether ws/rel is a regular file (or a link to one). */
int jm_ws_has_file(const char *ws, const char *rel);

/* out = dir/<stem of image_name><ext>, e.g. ("masks", "frame_1.jpg", ".png") -> masks/frame_1.png. */
int jm_ws_stem_path(char *out, size_t n, const char *dir, const char *image_name, const char *ext);

/* 1-based frame positions allowed for fitting, from quadrics.fit_frames ("all" or "1-21,25").
 * allowed[i] is set for frame i (0-based). JM_ERR_USAGE on a bad spec. */
int jm_parse_frame_ranges(const char *spec, size_t nframes, unsigned char *allowed);

#endif
