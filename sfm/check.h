/* Checks of a reconstruction before anything is built on it. */
#ifndef JM_CHECK_H
#define JM_CHECK_H

#include "colmap_db.h"
#include "colmap_model.h"
#include "plane.h"

typedef struct {
    size_t pairs;          /* verified pairs whose two images are in the model */
    size_t matches, agree; /* their matches, and those the plane's homography transfers within tol_px */
    double pair_median;    /* median over the pairs of each pair's agreeing fraction */
    double fraction;       /* agree / matches */
    double own_median;     /* median over the pairs of the share their own best homography (RANSAC, tol_px)
                              transfers: what any one plane could reproduce of them */
} jm_plane_agreement;

/* How many of the database's verified matches agree with the homography that plane pl and the
 * model's poses induce between the two images (distortion removed; transfer error in the second
 * image, both ways, the larger below tol_px). Objects off the plane disagree, as do matches that
 * slipped by a period of a repetitive texture; neither fits the pair's own best homography
 * either, which wrong poses of a plane's matches do. */
int jm_plane_agreement_measure(const jm_colmap_db *db, const jm_colmap_model *m, const jm_plane *pl, double tol_px,
                               jm_plane_agreement *out);


/* The focal length the plane's inter-image homographies imply (Malis and Cipolla's constraint,
 * the same normal in every view): with K right, each H between images a and b normalised as
 * K^-1 H K = R + t n^T / d has its middle right singular vector orthogonal to a's plane normal n,
 * so those of all of a's pairs are coplanar. For every reference image with at least 3 pairs, the
 * focal (principal point and distortion from the model's camera) minimising their spread out of a
 * plane, searched from 0.25 to 4 times the model's; *f is the median over the references and *se
 * its standard error (from their median absolute deviation). Homographies are fitted (RANSAC) to
 * the verified matches of the pairs they dominate. *f = 0 if fewer than 3 references qualify
 * (a reference whose pairs put the focal at an end of the search, f / 4 or 4 f, does not).
 * Cameras that only turn about the plane's normal (a walk on a level circle, always looking at its
 * centre) leave the focal length unobservable this way; on the dev captures and the generator's
 * scenes the estimate is within 2 % of the truth. */
int jm_focal_from_homographies(const jm_colmap_db *db, const jm_colmap_model *m, double *f, double *se, size_t *refs);

/* Whether a focal length f disagrees with the homographies' estimate fh (standard error se) by
 * more than the fraction tol, beyond three standard errors; with tol <= 0, whenever there is an
 * estimate. */
int jm_focal_disagrees(double f, double fh, double se, double tol);

/* Whether the homographies' estimate fh (standard error se) can confirm a focal length to within
 * the fraction tol: there is one, and it is itself known that well (se <= tol fh). One known only
 * to +-36 % "agrees" with any focal within three standard errors: a rendered phone walk over a
 * dark top passed 1431 +- 519 px against COLMAP's 767 (truth 747) with its poses 5 degrees off. */
int jm_focal_confirms(double fh, double se, double tol);
#endif
