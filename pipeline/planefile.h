/* plane.json, the workspace's plane: its one reader and its one writer. */
#ifndef JM_PLANEFILE_H
#define JM_PLANEFILE_H

#include "../sfm/colmap_model.h"
#include "../sfm/plane.h"

#include <jansson.h>

#include <stddef.h>

/* Writes plane.json atomically: the plane, its frame, inliers among `points`, RMS, threshold,
 * scale, each image of m's plane homography H = K [u v t'] (keyed by image name), and the
 * reconstruction check (NULL: none). */
int jm_plane_file_save(const char *path, const jm_plane *pl, size_t points, double scale, const jm_colmap_model *m, const json_t *check);

/* Reads the plane and its frame (normal, d, origin, axes, inliers, RMS, threshold). */
int jm_plane_file_load(const char *path, jm_plane *pl);

#endif
