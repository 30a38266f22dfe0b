/* frames.json, the frames of a workspace: its one reader and its one writer. */
#ifndef JM_FRAMES_FILE_H
#define JM_FRAMES_FILE_H

#include <jansson.h>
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
 * with jm_frames_file_free. */
int jm_frames_file_load(const char *ws, jm_frame_rec **recs, size_t *count);
void jm_frames_file_free(jm_frame_rec *r, size_t n);

/* Just the names (inside WS/images), in order. The caller frees with jm_free_list. */
int jm_frames_file_names(const char *ws, char ***names, size_t *count);

/* The input the frames were taken from, as the frames stage recorded it: its path into src (n
 * bytes; "" when frames.json does not say) and *video = 1 for a video, 0 for an image folder.
 * JM_ERR_INPUT when there is no frames.json or it cannot be read. */
int jm_frames_file_source(const char *ws, char *src, size_t n, int *video);

/* The 35 mm equivalent focal length (mm) the video's metadata gave its lens ("focal_35mm", which
 * the frames stage records from a phone's clip), 0 when it gave none or frames.json is unreadable. */
double jm_frames_file_focal_35mm(const char *ws);

/* An HDR video's frames' exposure ("hdr": {"exposure"}): WS/images holds its radiance in reference
 * whites times this; 1 for SDR frames (or an unreadable frames.json). */
double jm_frames_file_exposure(const char *ws);

/* Writes frames.json atomically: `root` is the frames stage's record ("source", "kind", "frames":
 * [{"name", "source_index", ...}], and a video's stream fields). Does not take ownership. */
int jm_frames_file_save(const char *ws, const json_t *root);

#endif
