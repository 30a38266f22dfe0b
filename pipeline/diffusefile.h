/* plane_diffuse.exr, the workspace's diffuse map of the plane: its one writer and its one reader. */
#ifndef JM_DIFFUSEFILE_H
#define JM_DIFFUSEFILE_H

#include "../specular/diffuse.h"
#include "scene.h"

/* Writes the map (linear whiteness `Y`, `count` of views, relative `spread`), where it lies on the
 * plane (cell (0, 0)'s corner in the plane's own axes of plane.json, and the cell size) and each
 * frame's gain keyed by frame name. */
int jm_diffuse_file_save(const char *path, const jm_diffuse_map *m, const jm_scene *s);

/* Reads it back for the frames of s (a frame the file has no gain for gets NAN). The caller frees
 * m with jm_diffuse_free. */
int jm_diffuse_file_load(const char *path, const jm_scene *s, jm_diffuse_map *m);

#endif
