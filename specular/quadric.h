/* Dual quadrics of lights: construction, checks, projection through (mirrored) cameras, and the
 * linear reconstruction from conics (Cross & Zisserman; layout of Rubino et al.). Pure C.
 * 4x4 matrices are row-major; P is 3x4 row-major; dual conics are 3x3. */
#ifndef JM_QUADRIC_H
#define JM_QUADRIC_H

typedef struct {
    double center[3];
    double axes[3];  /* semi-axes, descending */
    double R[9];     /* columns: axis directions (det +1) */
} jm_ellipsoid;

/* Q* = Z diag(a^2, b^2, c^2, -1) Z^T with Z = [R t; 0 1] (so Q*44 = -1). */
void jm_ellipsoid_to_dual(const jm_ellipsoid *e, double Q[16]);

/* Normalises Q* (symmetrise, Q*44 = -1) and extracts the ellipsoid. JM_ERR_GEOMETRY if Q*44 ~ 0
 * or the centred block is not positive definite (not an ellipsoid). */
int jm_dual_to_ellipsoid(const double Q[16], jm_ellipsoid *e);

/* C* = P Q* P^T (3x3). */
void jm_quadric_project(const double P[12], const double Q[16], double Cs[9]);

/* P' = P S (3x4). */
void jm_mirror_camera(const double P[12], const double S[16], double Pm[12]);

/* Depth sign of a point for a (mirrored) camera: w = (P X~)_3 with X~4 = 1. */
double jm_camera_depth(const double P[12], const double X[3]);

/* Linear dual-quadric reconstruction from n >= 3 views: cameras Ps (n x 12) and dual conics Cs
 * (n x 9). With precondition != 0 every view is normalised by its ellipse (mandatory in practice).
 * Q receives Q* normalised to Q*44 = -1; alpha (may be NULL, n values) the per-view scales, which
 * are all > 0 for a consistent ellipsoid. JM_ERR_GEOMETRY for fewer than 3 views, a conic that is not
 * an ellipse, or a degenerate system. */
int jm_quadric_linear(const double *Ps, const double *Cs, int n, int precondition, double Q[16], double *alpha);

/* Rodrigues: axis-angle (3) -> rotation (row-major 3x3). */
void jm_rodrigues(const double w[3], double R[9]);
/* Rotation -> axis-angle. */
void jm_rotation_log(const double R[9], double w[3]);

#endif
