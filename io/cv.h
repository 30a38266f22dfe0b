/* C interface to the few OpenCV calls jolimas needs. Only io/cv.cpp includes OpenCV.
 * Every call returns 0 or a negative jm_status with the thread-local message set. */
#ifndef JM_CV_H
#define JM_CV_H

#include "image.h"

#include <stdbool.h>
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Reads an image file ignoring EXIF orientation (as COLMAP does); channels 1 or 3. Images larger
 * than max_dim in either direction are rejected before decoding (0 = no limit). */
int jm_image_read(const char *path, int channels, int max_dim, jm_image *out);

/* Width and height: from the file header for PNG and JPEG; other formats are decoded. */
int jm_image_size(const char *path, int *width, int *height);

/* Writes JPEG (quality 90) for a .jpg or .jpeg path, otherwise PNG (jm_png_write, zlib level 1),
 * atomically (temp file, rename). */
int jm_image_write(const char *path, const jm_image *img);

/* The same with the JPEG's quality (1-100) given. */
int jm_image_write_quality(const char *path, const jm_image *img, int quality);

/* img as a JPEG file's bytes (quality 1-100) into *buf (malloc'ed, *n bytes). */
int jm_image_encode_jpeg(const jm_image *img, int quality, unsigned char **buf, size_t *n);

/* Video decoding through the FFMPEG backend. Frames come out upright (rotation metadata applied). */
typedef struct jm_video jm_video;
typedef struct {
    int width, height;  /* of the decoded (rotated) frames */
    double fps;
    long frame_count;   /* from the container; may be approximate */
    int rotation;       /* degrees from the metadata */
} jm_video_info;

int jm_video_open(const char *path, jm_video **v, jm_video_info *info);
/* Reads the next frame into *frame (allocated by the shim); *got is false at the end. */
int jm_video_read(jm_video *v, jm_image *frame, bool *got);
void jm_video_close(jm_video *v);

/* Variance of the Laplacian of the grey image (sharpness). */
int jm_cv_sharpness(const jm_image *img, double *out);

/* In-place morphological closing of a 0/255 mask with an elliptic kernel of this radius. */
int jm_cv_close(jm_image *mask, int radius);
/* In-place dilation of a 0/255 mask by `radius` pixels (elliptic kernel). */
int jm_cv_dilate(jm_image *mask, int radius);
/* The same with an exact Euclidean disc (pixel centres within radius of a set pixel become 255),
 * from a distance transform: its time does not grow with the radius, unlike jm_cv_dilate's. */
int jm_cv_dilate_disc(jm_image *mask, double radius);
/* src downscaled by an integer factor to ceil(w / factor) x ceil(h / factor) into out (allocated):
 * pixel areas averaged, or (nearest != 0, for masks) the nearest pixel, never interpolated. */
int jm_cv_downscale(const jm_image *src, int factor, int nearest, jm_image *out);
/* In-place opening of a 0/255 mask (elliptic kernel of this radius): parts thinner than the kernel
 * go; the frame's edge does not erode. */
int jm_cv_open(jm_image *mask, int radius);

/* 4- or 8-connected components of a 0/255 mask: labels (int32 per pixel, 0 = background,
 * row-major width*height, malloc'ed; numbered in raster order of first appearance) and the
 * number of labels including background. */
int jm_cv_components(const jm_image *mask, int connectivity, int **labels, int *count);

/* How jm_cv_outer_contour traces a blob: the convex hull of its boundary pixels' centres, or the
 * midpoints of the boundary pixels' sides that face outside (the line where a pixel-centre
 * raster of the outline changes: unbiased for a fit). */
enum { JM_OUTLINE_HULL = 0, JM_OUTLINE_SIDES = 1 };

/* Outer boundary of the pixels with label `label` in `labels` (bounding box x0,y0,w,h), in
 * order along it, as COLMAP-convention points (OpenCV coordinates + 0.5), traced as `mode`
 * (JM_OUTLINE_*) says. *pts is malloc'ed: 2 doubles per point. */
int jm_cv_outer_contour(const int *labels, int width, int height, int label, int x0, int y0, int w, int h,
                        int mode, double **pts, int *npts);

/* The largest outer contour of a 0/255 mask (every pixel on it, *n points of 2 ints into the
 * malloc'ed *contour; none: *n = 0) and the deepest convexity defect of its simplified polygon:
 * its point into deepest and its depth in pixels into *depth, or *depth = -1 when there is none
 * (fewer than 8 polygon corners, a degenerate hull, or no concavity). */
int jm_cv_concavity(const jm_image *mask, int **contour, int *n, int deepest[2], double *depth);

/* Draws a straight 8-connected line of `thickness` pixels into a 1-channel image. */
int jm_cv_draw_line(jm_image *mask, int x0, int y0, int x1, int y1, unsigned char value, int thickness);

/* Per pixel, the distance (L2, 3x3 approximation) to the nearest nonzero pixel of `set`, into
 * dist (width x height floats). */
int jm_cv_distance_to(const jm_image *set, float *dist);

/* Fills masked (nonzero) pixels of a BGR image by Telea inpainting with this radius. */
int jm_cv_inpaint(const jm_image *bgr, const jm_image *mask, double radius, jm_image *out);

/* Draws an ellipse outline (COLMAP-convention centre, semi-axes, angle in radians) in place. */
int jm_cv_draw_ellipse(jm_image *bgr, double cx, double cy, double a, double b, double angle,
                       unsigned char r, unsigned char g, unsigned char bl, int thickness);

/* Up to max corners (Shi-Tomasi) of a grey image, at least min_dist apart; xy gets 2 floats per
 * corner (OpenCV's pixel convention: the first pixel's centre is 0, 0), *n their count. */
int jm_cv_corners(const jm_image *gray, int max, double min_dist, float *xy, int *n);

/* Grey image g rewritten as its local contrast, 128 + 40 (g - mean) / (sd + 2) clipped to 8 bits, with
 * mean and sd Gaussian-weighted over sigma px: a light switched on or off between two frames
 * scales and shifts their intensities, which Lucas-Kanade's brightness constancy does not allow;
 * the local contrast stays. */
int jm_cv_local_contrast(jm_image *g, double sigma);

/* Pyramidal Lucas-Kanade from grey image a to b of the n points pa (2 floats each). pb holds the
 * initial guesses in b when guess is true and gets the tracked positions; ok[i] is 1 where the
 * point tracked both ways back to within fb_px of where it started. levels: pyramid levels above
 * the image (0 = the image only). */
int jm_cv_flow(const jm_image *a, const jm_image *b, const float *pa, int n, float *pb, bool guess, int levels, double fb_px,
               unsigned char *ok);

/* A grey image's Lucas-Kanade pyramid with `levels` levels above it and their derivatives, built
 * once for the several jm_cv_flow_pyrs it takes part in (what jm_cv_flow builds anew at every
 * call: the same tracks). The image must outlive it. */
typedef struct jm_flow_pyr jm_flow_pyr;
int jm_cv_flow_pyr(const jm_image *img, int levels, jm_flow_pyr **out);
void jm_cv_flow_pyr_free(jm_flow_pyr *p);
/* jm_cv_flow between two built pyramids (levels at most those they were built with). */
int jm_cv_flow_pyrs(const jm_flow_pyr *a, const jm_flow_pyr *b, const float *pa, int n, float *pb, bool guess, int levels, double fb_px,
                    unsigned char *ok);

/* src seen through the homography H (row-major, OpenCV's pixel convention, maps src to out):
 * out (allocated, src's size and channels) = src(H^-1 x), bilinear, 0 outside src. */
int jm_cv_warp(const jm_image *src, const double H[9], jm_image *out);

/* How well the homography H (row-major, OpenCV's pixel convention, maps a to b) lines up grey
 * images a and b: the median over a's pixels that land inside b of |a(x) - b(H x)| (bilinear), in
 * grey levels, into *mad, and the share of a's pixels that land inside b into *overlap. Two
 * alignments of a periodic texture one period apart agree on the texture and differ on what is
 * not periodic (shading, objects, the texture's irregularities), where the wrong one disagrees. */
int jm_cv_warp_mad(const jm_image *a, const jm_image *b, const double H[9], double *mad, double *overlap);

/* Grey image g blurred by a Gaussian of sigma px, then averaged over factor x factor blocks:
 * *out (malloc'ed, (*w) x (*h) floats, rows of *w; the caller frees) is pixel (x, y)'s block
 * whose centre is ((x + 0.5) factor, (y + 0.5) factor) in COLMAP's pixel convention. */
int jm_cv_blur_down(const jm_image *g, double sigma, int factor, float **out, int *w, int *h);

/* RANSAC over the n point pairs (pa[i], pb[i]): a homography (H row-major, maps a to b) or, with
 * fundamental, a fundamental matrix; inl[i] = 1 for pairs within thr_px of it. JM_ERR_GEOMETRY if
 * there are too few pairs or no model. */
int jm_cv_ransac(const float *pa, const float *pb, int n, bool fundamental, double thr_px, double H[9], unsigned char *inl);

/* A camera pose from n 2D-3D pairs (X: 3 doubles each, world; x: 2 doubles each, pixels of the
 * pinhole K, any convention consistent with K): RANSAC (thr_px) from the initial world->camera
 * pose R, t, then a Levenberg-Marquardt refinement on the inliers. R, t get the pose, inl[i] = 1
 * for the pairs within thr_px of it, *ninl their count. JM_ERR_GEOMETRY if there are fewer than 6
 * pairs or no pose. */
int jm_cv_pnp(const double *X, const double *x, int n, const double K[9], double thr_px, double R[9], double t[3],
              unsigned char *inl, int *ninl);

/* Limits OpenCV's internal threads to n (n <= 0: OpenCV's default, every core). jolimas run sets
 * run.threads here, so OpenCV's pool (TBB) and the stages' own threads share those cores. */
void jm_cv_set_threads(int n);

/* Quiets OpenCV's own logging (called once by main). */
void jm_cv_quiet(void);

#ifdef __cplusplus
}
#endif
#endif
