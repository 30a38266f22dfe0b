/* Similarity alignment (Umeyama) of point sets, to compare COLMAP's frame with ground truth. Pure C. */
#ifndef JM_ALIGN_H
#define JM_ALIGN_H

#include <stddef.h>

/* s, R (row-major 3x3), t minimising sum |s R a_i + t - b_i|^2 over n >= 3 pairs. */
int jm_similarity_align(const double *a, const double *b, size_t n, double *s, double R[9], double t[3]);

/* y = s R x + t */
void jm_similarity_apply(double s, const double R[9], const double t[3], const double x[3], double y[3]);

#endif
