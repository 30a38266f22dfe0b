/* Conics: ellipse parameters <-> point conic <-> dual conic, fitting, rasterisation. Pure C.
 * Pixel convention (COLMAP): pixel (i, j) covers [i, i+1) x [j, j+1) and has centre (i+0.5, j+0.5).
 * Matrices are 3x3 row-major. Dual conics are normalised to C*33 = -1; point conics are their
 * exact inverse, so x^T C x < 0 inside. */
#ifndef JM_CONIC_H
#define JM_CONIC_H

#include <stdbool.h>
#include <stddef.h>

typedef struct {
    double cx, cy;  /* centre (pixels) */
    double a, b;    /* semi-axes, a >= b > 0 */
    double theta;   /* direction of the a axis, radians in (-pi/2, pi/2] */
} jm_ellipse;

void jm_ellipse_to_dual(const jm_ellipse *e, double Cs[9]);
void jm_ellipse_to_point(const jm_ellipse *e, double C[9]);

/* Ellipse of a dual conic (any scale). JM_ERR_GEOMETRY if it is not a real ellipse. */
int jm_dual_to_ellipse(const double Cs[9], jm_ellipse *e);
/* Ellipse of a point conic (any scale and sign). JM_ERR_GEOMETRY if it is not a real ellipse. */
int jm_point_to_ellipse(const double C[9], jm_ellipse *e);

/* Scales a dual conic so that C*33 = -1; JM_ERR_GEOMETRY if C*33 is ~0. */
int jm_dual_normalize(double Cs[9]);

/* out = H C* H^T (dual conics map with H). */
void jm_dual_transform(const double H[9], const double Cs[9], double out[9]);
/* out = H^-T C H^-1 (point conics map with the inverse transpose). JM_ERR_GEOMETRY if H is singular. */
int jm_point_transform(const double H[9], const double C[9], double out[9]);

/* Sampson distance (pixels, signed: < 0 inside) of x to the point conic C. */
double jm_conic_sampson(const double C[9], double x, double y);

/* Whether (x, y) lies strictly inside. */
bool jm_ellipse_has_point(const jm_ellipse *e, double x, double y);

/* Exact axis-aligned bounding box. */
void jm_ellipse_bbox(const jm_ellipse *e, double *x0, double *y0, double *x1, double *y1);

/* Sets mask pixels whose centre lies strictly inside the ellipse to `value` (others untouched);
 * the mask is w x h, rows `stride` bytes apart. Returns the number of pixels set. */
size_t jm_ellipse_raster(const jm_ellipse *e, unsigned char *mask, int w, int h, size_t stride, unsigned char value);

/* n points on the boundary, evenly spaced in angle, into pts (2n doubles). */
void jm_ellipse_sample(const jm_ellipse *e, int n, double *pts);

/* IoU of two masks of n pixels (nonzero = set); 1 if both are empty. *union_px (may be NULL)
 * receives the size of their union. */
double jm_mask_iou(const unsigned char *a, const unsigned char *b, size_t n, size_t *union_px);

/* IoU of two ellipses (area overlap, sampled on a grid of at most 256 x 256 over their joint box). */
double jm_ellipse_iou(const jm_ellipse *p, const jm_ellipse *q);

/* Direct least-squares ellipse fit (Fitzgibbon, in Halir-Flusser's stable form) on centred and
 * scaled points. rms (may be NULL) receives the RMS Sampson distance of the points in pixels.
 * JM_ERR_GEOMETRY with fewer than 6 points or no ellipse solution. */
int jm_ellipse_fit(const double *pts, int n, jm_ellipse *e, double *rms);

#endif
