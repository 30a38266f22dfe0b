/* Every frame of a video posed against the keyframes' model: the keyframes' triangulated keypoints
 * tracked by pyramidal Lucas-Kanade forward from the keyframe before and backward from the one
 * after (each step refined straight from the keyframe warped by the homography of the tracks, so
 * that a camera turning several degrees per frame does not bias them), a pose from those 2D-3D pairs (PnP, RANSAC, Levenberg-Marquardt), checked against the
 * plane: the homography it and the plane induce from the nearer keyframe must agree with the one
 * the images imply (RANSAC over that keyframe's tracked plane points). */
#ifndef JM_LOCALISE_H
#define JM_LOCALISE_H

#include "colmap_model.h"
#include "plane.h"

#include <stddef.h>

typedef struct {
    int min_inliers;      /* PnP inliers a pose needs */
    double min_inlier_share; /* of the tracked pairs */
    double ransac_px;     /* PnP inlier threshold (undistorted pixels) */
    double agree_px;      /* plane check: the pose's plane homography from the nearer keyframe and the images' may differ this much */
    double plane_px;      /* a 3D point within this of the plane (world units) is a plane point */
    double fb_px;         /* Lucas-Kanade forward-backward tolerance */
    int threads;          /* gaps between keyframes tracked at once */
} jm_localise_opts;

/* Defaults: 30 inliers and half the pairs, 2 px, plane check 3 px, fb 1 px, one thread. */
void jm_localise_opts_init(jm_localise_opts *o);

typedef struct {
    int key;           /* the frame was in the model already */
    int posed;         /* a pose was added to the model */
    int pairs, inliers;
    double rms_px;     /* of the inliers */
    double plane_px;   /* plane check: median distance between the two homographies' transfers (NAN: not measured) */
    char why[160];     /* when not posed */
} jm_localise_result;

/* The n frames in capture order (names as in the model, paths of their images): those in *m are
 * keyframes; every other frame that localises is added to *m as an image with the keyframes'
 * camera, its inlier observations (distorted pixels, COLMAP's convention) added to the points'
 * tracks. res[i] (caller's array of n) says what happened to frame i. Frames that do not localise
 * are not an error. */
int jm_localise(jm_colmap_model *m, const jm_plane *pl, char *const *names, char *const *paths, size_t n, const jm_localise_opts *o,
                jm_localise_result *res);

#endif
