/* Reading what earlier stages wrote into a workspace. */
#ifndef JM_WORKSPACE_H
#define JM_WORKSPACE_H

#include <stddef.h>

/* A frame of frames.json: its file name inside WS/images, its index in the video or the sorted
 * image folder, its time in seconds (NAN for images), and whether it is a keyframe (COLMAP sees
 * only those; the sfm stage localises the others against their model). */
typedef struct {
    char *name;
    long source_index;
    double time;
    int key;
} jm_frame_rec;

/* frames.json's one reader: the frames chosen by the frames stage, in order. The caller frees
 * with jm_frame_records_free. */
int jm_ws_frame_records(const char *ws, jm_frame_rec **recs, size_t *count);
void jm_frame_records_free(jm_frame_rec *r, size_t n);

/* Just the names (inside WS/images), in order. The caller frees with jm_free_list. */
int jm_ws_frames(const char *ws, char ***names, size_t *count);

/* out = ws/rel; JM_ERR_IO if too long. */
int jm_ws_path(char *out, size_t n, const char *ws, const char *rel);

/* out = dir/<stem of image_name><ext>, e.g. ("masks", "frame_1.jpg", ".png") -> masks/frame_1.png. */
int jm_ws_stem_path(char *out, size_t n, const char *dir, const char *image_name, const char *ext);

/* 1-based frame positions allowed for fitting, from quadrics.fit_frames ("all" or "1-21,25").
 * allowed[i] is set for frame i (0-based). JM_ERR_USAGE on a bad spec. */
int jm_parse_frame_ranges(const char *spec, size_t nframes, unsigned char *allowed);

#endif
