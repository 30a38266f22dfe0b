/* plane_diffuse.exr, the workspace's diffuse map of the plane: its one writer and its one reader. */
#ifndef JM_DIFFUSE_FILE_H
#define JM_DIFFUSE_FILE_H

#include "../../specular/diffuse.h"
#include "scene.h"

/* The file's name in a workspace. */
extern const char jm_diffuse_file_name[];

/* Whether ws has the file (the detect stage made a map). */
int jm_diffuse_file_present(const char *ws);

/* Writes ws/plane_diffuse.exr: the map (linear whiteness `Y`, `count` of views, relative `spread`), where it lies on the
 * plane (cell (0, 0)'s corner in the plane's own axes of plane.json, and the cell size) and each
 * frame's gain keyed by frame name. */
int jm_diffuse_file_save(const char *ws, const jm_diffuse_map *m, const jm_scene *s);

/* Reads it back for the frames of s (a frame the file has no gain for gets NAN). The caller frees
 * m with jm_diffuse_free. */
int jm_diffuse_file_load(const char *ws, const jm_scene *s, jm_diffuse_map *m);

/* plane_diffuse.png, the map's preview for the report: sRGB, black where fewer than min_views
 * views see the plane. */
int jm_diffuse_file_save_preview(const char *ws, const jm_diffuse_map *m, int min_views);

/* The preview's PNG bytes (the caller frees *png), or *png = NULL when there is none. */
int jm_diffuse_file_preview(const char *ws, char **png, size_t *n);

#endif
