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
    int diffuse_map;          /* in a workspace: measure against the plane's multi-view diffuse map */
    double map_percentile;    /* the map's statistic over the views of a plane point */
    int map_min_views;        /* a plane point seen by fewer views falls back to the frame's level */
    int map_max_views;        /* the map is built from at most this many registered frames, evenly spread */
    double map_max_spread;    /* so does one whose views disagree more than this (relative MAD): an object on the plane */
    double map_exposure_spread; /* a frame's gain this uniform over the plane is exposure (it scales the highlights too) */
    /* Not configured: the sharp-edged blobs of this frame to keep (their centroids (x, y) in frame
     * pixels, nkeep_sharp of them), which the other views show to be a light's highlight
     * (the detect stage's second pass). */
    const double *keep_sharp;
    int nkeep_sharp;
    /* Not configured: the regions of this frame's mask to clear, with the blobs centred in them
     * (their centroids as jm_detection_regions gives them, ndrop_regions of them), which the other
     * views show to be a lit surface, not a reflection (the detect stage's second pass). */
    const double *drop_regions;
    int ndrop_regions;
} jm_detect_opts;

/* Defaults documented in configs/default.ini. */
void jm_detect_opts_init(jm_detect_opts *o);

/* o's radiance levels, given for frames whose white is the reference white (SDR), for frames that
 * hold the radiance times exposure (an HDR video's, io/hdr.h): the specular level and the
 * threshold's floor scaled by it. */
void jm_detect_opts_expose(jm_detect_opts *o, double exposure);

typedef struct {
    double cx, cy;             /* centroid (pixels, COLMAP convention) */
    int area, x0, y0, w, h;    /* pixel count and bounding box */
    jm_ellipse ellipse;        /* fitted in the undistorted pinhole image (the model's geometry) */
    double fit_iou;            /* blob vs its ellipse, in the original image */
    int fit_ok;                /* ellipse usable for reconstruction */
    int border;                /* touches the image border (fitted to the free boundary only) */
    int cut;                   /* split from a merged blob (the cut is not a highlight edge) */
    double free_frac;          /* fraction of boundary samples that are real highlight edges */
    double clip_frac;          /* fraction of boundary samples left out because the threshold there was capped
                                  below the specular level (the edge is only a lower bound) */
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
    int nsharp;         /* of those, the ones rejected only for their sharp edge, clear of the border (a white object's, or
                           a sharp highlight's: the detect stage lets the views decide) */
    double *sharp;      /* 5 per such blob: its centroid (x, y) in frame pixels, undistorted (u, v)
                           and its major semi-axis (pixels) */
    unsigned char *mask; /* width*height, 255 = detected highlight (owned by the result) */
} jm_detection;

/* Detects highlights in a BGR frame. `cam` (may be NULL: identity) undistorts the fitted
 * geometry. The caller releases *out with jm_detection_free. */
int jm_detect_frame(const jm_image *bgr, const jm_camera *cam, const jm_detect_opts *o, jm_detection *out);

/* The same with the frame's diffuse level known per pixel (linear whiteness, w x h; NAN where
 * unknown, which falls back to the frame's level): a pixel is a candidate where its specular
 * residual reaches gain x specular_radiance (gain: the frame's exposure when it is known to
 * scale its highlights too, else 1). Where the threshold is capped below that (bright diffuse
 * under a clipped highlight) the blob's edge is only a lower bound: it is left out of the
 * samples, and a blob fitted to its measured edge keeps only the capped pixels inside its
 * ellipse. diffuse NULL: jm_detect_frame. */
int jm_detect_frame_diffuse(const jm_image *bgr, const jm_camera *cam, const jm_detect_opts *o, const float *diffuse, double gain,
                            jm_detection *out);

void jm_detection_free(jm_detection *d);

/* The 8-connected regions of d's mask, 5 doubles each into *regions (the caller frees; *n of
 * them): the centroid (x, y) in frame pixels, undistorted by cam (may be NULL) (u, v), and twice
 * the square root of the larger eigenvalue of its pixels' covariance (the major semi-axis of an
 * ellipse of the same moments). */
int jm_detection_regions(const jm_detection *d, const jm_camera *cam, double **regions, int *n);

/* Whiteness min(B, G, R) of every pixel of a BGR image into white (width x height, packed). */
void jm_whiteness(const jm_image *bgr, unsigned char *white);
/* The same for the pixels of box (x0, y0, x1, y1, inclusive, within the image) only; the rest of
 * white is left as it is. */
void jm_whiteness_box(const jm_image *bgr, const int box[4], unsigned char *white);

#endif
