/* Specular highlight detection in one frame: blobs with fitted ellipses and contour samples. */
#ifndef JM_DETECT_H
#define JM_DETECT_H

#include "../io/cv.h"
#include "../sfm/camera.h"
#include "conic.h"

typedef struct {
    double specular_radiance; /* linear radiance above the frame's diffuse level (1 = clip) */
    double diffuse_percentile; /* the diffuse level: this percentile of the frame's whiteness */
    double value_floor;       /* threshold never below this (0-255) */
    double value_margin;      /* threshold never above the frame's clip level minus this */
    double saturation_max;    /* HSV saturation cap of highlight pixels (0-255) */
    double min_core_rise;     /* blob max - threshold must reach this */
    double max_edge_drop;     /* threshold - mean whiteness just outside the blob must stay below this */
    int min_area;
    double max_area_frac;
    int close_px;
    double min_fit_iou;       /* below: the blob is kept in the mask but flagged not an ellipse */
    double max_axis_ratio;
    int samples;              /* boundary samples kept per blob */
    double min_part_frac;     /* a part split off a merged blob smaller than this fraction of it is not fitted */
} jm_detect_opts;

/* Defaults documented in configs/default.ini. */
void jm_detect_opts_init(jm_detect_opts *o);

typedef struct {
    double cx, cy;             /* centroid (pixels, COLMAP convention) */
    int area, x0, y0, w, h;    /* pixel count and bounding box */
    jm_ellipse ellipse;        /* fitted in the undistorted pinhole image (the model's geometry) */
    double fit_iou;            /* blob vs its ellipse, in the original image */
    int fit_ok;                /* ellipse usable for reconstruction */
    int border;                /* touches the image border (fitted to the free boundary only) */
    int cut;                   /* split from a merged blob (the cut is not a highlight edge) */
    double free_frac;          /* fraction of boundary samples that are real highlight edges */
    double mean_v, max_v, saturated_frac, edge_drop;
    int nsamples;
    double *samples;           /* undistorted boundary samples, 2 per point (owned by the result) */
} jm_blob;

typedef struct {
    int width, height;
    double threshold;   /* whiteness threshold used (0-255) */
    double diffuse_w;    /* the diffuse level: whiteness (min of B, G, R) at diffuse_percentile */
    int nblobs;
    jm_blob *blobs;
    int rejected;       /* candidate blobs rejected as not specular */
    unsigned char *mask; /* width*height, 255 = detected highlight (owned by the result) */
} jm_detection;

/* Detects highlights in a BGR frame. `cam` (may be NULL: identity) undistorts the fitted
 * geometry. The caller releases *out with jm_detection_free. */
int jm_detect_frame(const jm_image *bgr, const jm_camera *cam, const jm_detect_opts *o, jm_detection *out);

void jm_detection_free(jm_detection *d);

/* Whiteness min(B, G, R) of every pixel of a BGR image into white (width x height, packed). */
void jm_whiteness(const jm_image *bgr, unsigned char *white);

#endif
