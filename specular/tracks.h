/* Which light made which highlight: mirrored rays (from the camera centre reflected in the plane
 * through the highlight centre) meet near their light. Pure C. */
#ifndef JM_TRACKS_H
#define JM_TRACKS_H

#include "../sfm/plane.h"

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

/* A highlight to follow from frame to frame: its frame, the frame's camera P (3x4, undistorted,
 * not mirrored), its undistorted centre and major semi-axis (pixels). */
typedef struct {
    int frame;
    const double *P;
    double u, v, a;
} jm_chain_obs;

/* Chains of the n observations (in increasing frame order): each links to the one without a
 * predecessor, in the first of the next `gap` frames that holds any, that lies nearest the image
 * there of its own camera ray between near_h above the plane and far_h below it, and within the
 * two major semi-axes of it. Whatever stays put in space lies on that ray: a surface or mark on
 * or above the plane (up to near_h), a fixed light's mirror image below it (a light up to far_h
 * high); a moving light drifts off it by its own motion between the frames. next[i] and prev[i]:
 * the linked observations, -1 for none. */
void jm_chains_link(const jm_chain_obs *o, int n, const jm_plane *pl, int gap, double near_h, double far_h, int *next, int *prev);

typedef enum {
    JM_CHAIN_MOVING,  /* the cameras' rays do not meet within fixed_px, or too close to parallel
                         to pin a point: a light that moves, or a fixed one whose highlight's centre
                         is not one point's image (a rough lobe's peak, a lens, a rolling shutter:
                         4.4 px RMS for dev_phone_panel's bulb) */
    JM_CHAIN_MIRROR,  /* they meet below the plane: a fixed light's mirror image (a reflection) */
    JM_CHAIN_SURFACE, /* they meet on or above the plane: a lit surface (an object, a mark), no reflection */
} jm_chain_kind;

/* What the chain idx[0..m) of observations is, from where the cameras' direct rays through its
 * centres meet (X, least squares): JM_CHAIN_SURFACE or MIRROR when they reproject within fixed_px
 * RMS (*rms_px) in front of every camera and spread over at least min_spread_deg (else the point
 * is not pinned down: MOVING), SURFACE when X lies less than min_height below the plane. */
jm_chain_kind jm_chain_classify(const jm_chain_obs *o, const int *idx, int m, const jm_plane *pl, double fixed_px, double min_spread_deg,
                                double min_height, double X[3], double *rms_px);

/* Optimal assignment (Hungarian method): rows to columns of the rows x cols score matrix
 * (row-major), maximising the total score over pairs scoring at least min_score. assign[r]
 * receives its column or -1. JM_ERR_NOMEM on allocation failure. */
int jm_assign_max(const double *score, int rows, int cols, double min_score, int *assign);

#endif
