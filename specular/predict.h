/* Predicted highlight of a light in a view, and its raster in the original (distorted) image. Pure C. */
#ifndef JM_PREDICT_H
#define JM_PREDICT_H

#include "../sfm/camera.h"
#include "conic.h"
#include "segment.h"

#include <stdbool.h>
#include <stddef.h>

/* Conic of dual quadric Q seen by the mirrored camera Pm (undistorted pixels). Returns true and fills
 * e and the point conic C (x^T C x < 0 inside) when the prediction is a real ellipse in front of
 * the camera, false otherwise (grazing view, or the quadric behind or crossing the principal plane). */
bool jm_predict_has_conic(const double Pm[12], const double Q[16], jm_ellipse *e, double C[9]);

/* Whether the ellipse's box overlaps the w x h image. */
bool jm_predict_is_in_view(const jm_ellipse *e, int w, int h);

/* Sets to `value` the pixels of the original image whose undistorted centre lies inside the
 * (undistorted) ellipse e / point conic C. cam NULL or distortion-free: exact pixel-centre raster.
 * Returns the number of pixels set. */
size_t jm_predict_raster(const jm_camera *cam, const jm_ellipse *e, unsigned char *mask, int w, int h, unsigned char value);

/* Soft prediction in [0, 1]: 1 inside, falling linearly to 0 at normalised radius 1 + falloff.
 * Writes max(existing, value) into a float image w x h. */
void jm_predict_soft(const jm_camera *cam, const jm_ellipse *e, double falloff, float *img, int w, int h);

/* The same for a light's whole shape (the union of its conics and a panel's quadrilateral,
 * jm_segment_shape). Returns the number of pixels set (each counted once). */
size_t jm_predict_shape_raster(const jm_camera *cam, const jm_shape *sh, unsigned char *mask, int w, int h, unsigned char value);
/* Sets to `value` the pixels (row stride `stride`) whose centre lies inside the quadrilateral q
 * ((x, y) of 4 corners, pixels of this image). */
void jm_predict_quad_raster(const double q[8], unsigned char *mask, int w, int h, size_t stride, unsigned char value);
/* Grows box (x0, y0, x1, y1 inclusive; start from {w, h, -1, -1}, which holds nothing) to hold the
 * pixels jm_predict_shape_soft may write. */
void jm_predict_shape_soft_box(const jm_camera *cam, const jm_shape *sh, double falloff, int w, int h, int box[4]);
/* jm_predict_soft over the shape: the largest of its conics' soft values. */
void jm_predict_shape_soft(const jm_camera *cam, const jm_shape *sh, double falloff, float *img, int w, int h);

#endif
