/* The dominant plane of a point cloud, its mirror reflection and plane homographies. Pure C. */
#ifndef JM_PLANE_H
#define JM_PLANE_H

#include <stddef.h>

typedef struct {
    double n[3], d;      /* n.X + d = 0, |n| = 1, n towards the cameras */
    double origin[3];    /* inlier centroid (projected on the plane) */
    double u[3], v[3];   /* in-plane axes: (u, v, n) is right-handed */
    size_t inliers;
    double rms;          /* RMS distance of the inliers */
    double threshold;    /* inlier distance used */
} jm_plane;

typedef struct {
    int iterations;     /* RANSAC iterations (default 2000) */
    double threshold;   /* absolute inlier distance (world units) */
    size_t min_inliers; /* fail below this (default 30) */
    unsigned long long seed;
} jm_plane_opts;

void jm_plane_opts_init(jm_plane_opts *o);

/* Seeded RANSAC over 3-point samples, preferring planes that every camera sees from the same
 * side, then least-squares refits on the inliers. `inlier` (may be NULL) receives 1/0 per point.
 * JM_ERR_GEOMETRY with a reason when no plane has support. */
int jm_plane_fit(const double *pts, size_t n, const double *centres, size_t ncams, const jm_plane_opts *o,
                 jm_plane *out, unsigned char *inlier);

/* Least-squares plane through points (normal = smallest eigenvector of their covariance). */
int jm_plane_lsq(const double *pts, size_t n, const unsigned char *mask, double nrm[3], double *d, double centroid[3],
                 double axis_u[3]);

/* Mirror reflection S (4x4 row-major) of the plane: S = [I - 2nn^T, -2dn; 0 1]. */
void jm_plane_reflection(const jm_plane *p, double S[16]);

/* Reflects a point in the plane. */
void jm_plane_reflect_point(const jm_plane *p, const double X[3], double Y[3]);

/* Signed distance n.X + d. */
double jm_plane_distance(const jm_plane *p, const double X[3]);

/* Homography H = K [R u, R v, R origin + t] from plane coordinates (s, t) to pixels (undistorted). */
void jm_plane_homography(const jm_plane *p, const double K[9], const double R[9], const double t[3], double H[9]);

#endif
