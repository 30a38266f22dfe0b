/* plane.json, the workspace's plane: its one reader and its one writer. */
#ifndef JM_PLANE_FILE_H
#define JM_PLANE_FILE_H

#include "../../sfm/colmap_model.h"
#include "../../sfm/plane.h"

#include <jansson.h>

#include <stddef.h>

/* Writes ws/plane.json atomically: the plane, its frame, inliers among `points`, RMS, threshold,
 * scale, each image of m's plane homography H = K [u v t'] (keyed by image name), and the
 * reconstruction check (NULL: none). */
int jm_plane_file_save(const char *ws, const jm_plane *pl, size_t points, double scale, const jm_colmap_model *m, const json_t *check);

/* Reads ws/plane.json's plane and its frame (normal, d, origin, axes, inliers, RMS, threshold). */
int jm_plane_file_load(const char *ws, jm_plane *pl);

/* Whether ws has plane.json (the plane stage ran). */
int jm_plane_file_present(const char *ws);

/* out = ws/plane.json (for messages and input keys). */
int jm_plane_file_path(const char *ws, char *out, size_t n);

/* What else plane.json records: the points the plane was fitted among, the images with a plane
 * homography (the registered frames), and the reconstruction check's numbers (a new reference
 * the caller decrefs, NULL when the file has none). */
typedef struct {
    size_t points, registered;
    json_t *check;
} jm_plane_record;
int jm_plane_file_record(const char *ws, jm_plane_record *r);

#endif
