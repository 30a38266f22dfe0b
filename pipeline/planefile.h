/* plane.json, the workspace's plane: its one reader and its one writer. */
#ifndef JM_PLANEFILE_H
#define JM_PLANEFILE_H

#include "../sfm/colmap_model.h"
#include "../sfm/plane.h"

#include <stddef.h>

/* Writes plane.json atomically: the plane, its frame, inliers among `points`, RMS, threshold,
 * scale, and each image of m's plane homography H = K [u v t'] (keyed by image name). */
int jm_plane_file_save(const char *path, const jm_plane *pl, size_t points, double scale, const jm_colmap_model *m);

/* Reads the plane and its frame (normal, d, origin, axes, inliers, RMS, threshold). */
int jm_plane_file_load(const char *path, jm_plane *pl);

#endif
