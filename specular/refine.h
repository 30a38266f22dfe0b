/* Refinement of a light's dual quadric on the Sampson distance of contour samples, in a
 * parameterisation that stays an ellipsoid (centre, axis-angle, log semi-axes). */
#ifndef JM_REFINE_H
#define JM_REFINE_H

#include "lsq.h"

typedef struct {
    int max_iterations;
    int loss;          /* JM_LOSS_* */
    double loss_scale; /* pixels */
} jm_refine_opts;

void jm_refine_opts_init(jm_refine_opts *o);

/* Ellipsoid parameters (t, w, log s) <-> dual quadric with Q*44 = -1. */
void jm_refine_params_to_dual(const double th[9], double Q[16]);
int jm_refine_dual_to_params(const double Q[16], double th[9]);

/* Refines Q0 from n views: mirrored cameras Pm[i] (3x4) and ns[i] undistorted contour samples
 * samples[i] (2 per point). Q receives the refined Q*; s (may be NULL) the solver summary. */
int jm_refine_quadric(const double *const *Pm, const double *const *samples, const int *ns, int n, const double Q0[16],
                      const jm_refine_opts *o, double Q[16], jm_lsq_summary *s);

#endif
