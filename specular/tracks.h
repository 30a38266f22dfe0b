/* Which light made which highlight: mirrored rays (from the camera centre reflected in the plane
 * through the highlight centre) meet near their light. Pure C. */
#ifndef JM_TRACKS_H
#define JM_TRACKS_H

typedef struct {
    double origin[3], dir[3]; /* unit direction */
    int frame, det;           /* frame index and detection index in that frame */
} jm_ray;

typedef struct {
    double tolerance;      /* ray-to-light distance (world units) */
    int min_views;         /* distinct frames */
    double min_spread_deg; /* largest angle between the rays' directions */
    int iterations;
    unsigned long long seed;
    int max_lights;
} jm_tracks_opts;

typedef struct {
    double X[3];        /* least-squares meeting point of its rays */
    int nviews;
    double spread_deg;
    double rms;         /* RMS ray distance */
} jm_light_hyp;

/* Ray through the undistorted pixel (u, v) of camera P (3x4, possibly mirrored): origin = the
 * camera centre, direction towards the points that project to (u, v) in front of the camera. */
int jm_ray_from_pixel(const double P[12], double u, double v, jm_ray *r);

/* Distance from X to the ray's line, and the closest points of two rays' lines. */
double jm_ray_distance(const jm_ray *r, const double X[3]);
int jm_ray_meet(const jm_ray *a, const jm_ray *b, double X[3]);

/* Point closest (least squares) to a set of rays; JM_ERR_GEOMETRY if they are all parallel. */
int jm_rays_meet(const jm_ray *const *rays, int n, double X[3]);

/* Seeded multi-model RANSAC over ray pairs from different frames. assign[i] receives the light
 * index of ray i or -1; a frame gives each light at most one ray (the closest). Lights are
 * returned in decreasing support; *lights is malloc'ed (caller frees). `valid` (may be NULL)
 * vetoes candidate points (e.g. behind the plane). */
int jm_tracks_find(const jm_ray *rays, int n, const jm_tracks_opts *o, int (*valid)(const double X[3], void *u),
                   void *user, int *assign, jm_light_hyp **lights, int *nlights);

/* Optimal assignment (Hungarian method): rows to columns of the rows x cols score matrix
 * (row-major), maximising the total score over pairs scoring at least min_score. assign[r]
 * receives its column or -1. JM_ERR_NOMEM on allocation failure. */
int jm_assign_max(const double *score, int rows, int cols, double min_score, int *assign);

#endif
