/* The plane's diffuse map: every registered frame warped onto the plane through its homography,
 * a robust low statistic per plane point over the views that see it (highlights move across the
 * surface with the camera, the texture stays), each frame's exposure gain estimated against it;
 * and, per frame, the whiteness threshold it implies for the specular residual. Pure C. */
#ifndef JM_DIFFUSE_H
#define JM_DIFFUSE_H

#include "../sfm/camera.h"

#include <stddef.h>

typedef struct {
    int w, h;              /* cells */
    double s0, t0, cell;   /* plane coordinates of cell (0, 0)'s corner; cell size (plane units) */
    float *lin;            /* w*h: diffuse linear whiteness (min of B, G, R), NAN where unseen */
    unsigned short *count; /* w*h: views that see the cell */
    float *spread;         /* w*h: median absolute deviation of the views over the value (relative) */
    size_t nframes;
    double *gain;          /* per frame: its exposure against the map (1: as the map) */
} jm_diffuse_map;

/* One registered frame: its whiteness (8-bit min of B, G, R, width x height) and the homography
 * from plane coordinates to its undistorted pixels. */
typedef struct {
    const unsigned char *white;
    double H[9];
} jm_diffuse_view;

/* Builds the map from n views of a w x h camera (cam NULL: pinhole). max_cells caps its size
 * (the cell grows). The statistic is the `percentile`-th of the gain-corrected samples (a median
 * at 50: a highlight covers a plane point in few of its views). Caller frees with jm_diffuse_free. */
int jm_diffuse_build(const jm_diffuse_view *v, size_t n, const jm_camera *cam, int w, int h, double percentile, size_t max_cells,
                     jm_diffuse_map *m);
void jm_diffuse_free(jm_diffuse_map *m);

/* The map at plane point (s, t) (bilinear), or NAN where a cell involved has fewer than min_views
 * views or a spread above max_spread, or lies outside the map. */
double jm_diffuse_at(const jm_diffuse_map *m, double s, double t, int min_views, double max_spread);

/* The diffuse linear whiteness the map predicts at each pixel of a view (gain applied; NAN where
 * the map has fewer than min_views views or a spread above max_spread). out: w x h. */
void jm_diffuse_render(const jm_diffuse_map *m, const double H[9], double gain, const jm_camera *cam, int w, int h, int min_views,
                       double max_spread, float *out);

#endif
