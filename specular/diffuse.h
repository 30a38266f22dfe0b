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
    double *gain_spread;   /* per frame: relative spread of its gain over blocks of the plane (NAN: too few seen) */
    float *gated;          /* w*h: lin where trusted (jm_diffuse_gate), NAN elsewhere; NULL before */
} jm_diffuse_map;

/* One registered frame: its whiteness (8-bit min of B, G, R, width x height) and the homography
 * from plane coordinates to its undistorted pixels. */
typedef struct {
    const unsigned char *white; /* w x h whiteness (min of B, G, R); NULL: computed from bgr where read */
    double H[9];
    const unsigned char *bgr;   /* with white NULL: the BGR frame, rows `stride` bytes apart */
    size_t stride;
} jm_diffuse_view;

/* Builds the map from n views of a w x h camera (cam NULL: pinhole). max_cells caps its size
 * (the cell grows). The statistic is the `percentile`-th of the gain-corrected samples (a median
 * at 50: a highlight covers a plane point in few of its views). Caller frees with jm_diffuse_free. */
int jm_diffuse_build(const jm_diffuse_view *v, size_t n, const jm_camera *cam, int w, int h, double percentile, size_t max_cells,
                     jm_diffuse_map *m);
void jm_diffuse_free(jm_diffuse_map *m);

/* The gain and its spread over blocks (see gain / gain_spread above) of a view the map was not
 * built from, against the built map (before or after jm_diffuse_gate). */
int jm_diffuse_view_gain(const jm_diffuse_map *m, const jm_diffuse_view *v, const jm_camera *cam, int w, int h, double *gain, double *spread);

/* Frame i's exposure against the map: its gain where that is uniform over the plane (relative
 * spread over blocks at most max_spread: auto-exposure or white balance, which scale its
 * highlights too), 1 where not (a light switched on or off, which changes the diffuse near it and
 * leaves the other lights' highlights as they are) or unknown. */
double jm_diffuse_exposure(const jm_diffuse_map *m, size_t i, double max_spread);

/* Marks the cells to trust: seen by at least min_views views, with a spread of at most
 * max_spread (m->gated). jm_diffuse_at and jm_diffuse_render read only those. */
int jm_diffuse_gate(jm_diffuse_map *m, int min_views, double max_spread);

/* The gated map at plane point (s, t) (bilinear), or NAN where a cell involved is not trusted,
 * or outside the map, or before jm_diffuse_gate. */
double jm_diffuse_at(const jm_diffuse_map *m, double s, double t);

/* The diffuse linear whiteness the gated map predicts at each pixel of a view, gain applied (NAN
 * where it has none). undist: the undistorted position of every pixel centre (2 floats per pixel,
 * jm_camera_undistort_table), NULL for a pinhole camera. out: w x h. */
void jm_diffuse_render(const jm_diffuse_map *m, const double H[9], double gain, const float *undist, int w, int h, float *out);

#endif
