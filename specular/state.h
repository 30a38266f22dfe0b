/* Whether a light is lit in each frame, from what the frame shows in and around the light's
 * predicted conic (not from whether a blob was kept there), decided over the whole sequence.
 * Pure C. */
#ifndef JM_STATE_H
#define JM_STATE_H

#include "../sfm/camera.h"
#include "conic.h"

#include <stddef.h>

#define JM_STATE_SECTORS 8 /* angular sectors of the predicted ellipse */
#define JM_STATE_RINGS 7   /* rings of normalised radius, edges 0 0.5 0.8 1 1.2 1.5 2 2.5 */

/* Mean excess linear radiance (over the plane's diffuse level) of each sector and ring of the
 * pixels around a predicted ellipse, and their counts; a ring of a sector with no pixel in the
 * frame has n = 0. */
typedef struct {
    float v[JM_STATE_SECTORS][JM_STATE_RINGS];
    int n[JM_STATE_SECTORS][JM_STATE_RINGS];
} jm_profile;

/* The pixels jm_profile_measure reads around e (x0, y0, x1, y1, inclusive, within w x h; empty when
 * x1 < x0 or y1 < y0). */
void jm_profile_box(const jm_camera *cam, const jm_ellipse *e, int w, int h, int box[4]);

/* The profile of the 8-bit whiteness image `white` (w x h, min of the three channels) around the
 * undistorted ellipse e, seen through cam (NULL: pinhole), excess over the linear level `base`.
 * Pixels where `skip` (may be NULL) is non-zero are left out. undist (may be NULL) is cam's
 * jm_camera_undistort_table_f64 for w x h, which spares undistorting each pixel again. */
void jm_profile_measure(const jm_camera *cam, const double *undist, const jm_ellipse *e, const unsigned char *white, const unsigned char *skip,
                        int w, int h, double base, jm_profile *p);

/* A light's template from the profiles of frames where its highlight was detected: per ring, the
 * median over those profiles of their (pixel-weighted) mean over sectors. Returns 0 with n < 1. */
int jm_profile_template(const jm_profile *p, int n, double t[JM_STATE_RINGS]);

/* How well the frame shows the light's highlight, in [-1, 1]: per sector seen well enough, one
 * minus the pixel-weighted squared difference to the template relative to the template's own
 * energy; the frame's score is the mean of its best quarter of sectors (at least two), so that
 * a highlight cut by an occluder or the frame border counts by its visible part. NAN when fewer
 * than two sectors are seen. */
double jm_profile_evidence(const jm_profile *p, const double t[JM_STATE_RINGS]);

/* Two-state decision over a sequence: on[i] from per-frame log-likelihood ratios of on against
 * off (llr[i] > 0 favours on; NAN: no evidence, the state carries over), minimising the total
 * emission cost plus switch_cost per change of state (Viterbi). Starting state is free; ties go
 * to on. JM_OK, or JM_ERR_NOMEM. */
int jm_state_decide(const double *llr, size_t n, double switch_cost, unsigned char *on);

#endif
