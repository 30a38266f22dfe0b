/* Small numeric helpers every floor may use: 3-vectors, 3x3 matrices (row-major), the median and quantiles. */
#ifndef JM_NUMERIC_H
#define JM_NUMERIC_H

#include <stddef.h>

double jm_vec3_dot(const double a[3], const double b[3]);
void jm_vec3_cross(const double a[3], const double b[3], double c[3]);

/* out = A B (out may alias A or B). */
void jm_mat3_mul(const double A[9], const double B[9], double out[9]);
/* out = A^T (out may alias A). */
void jm_mat3_transpose(const double A[9], double out[9]);
/* out = A^-1; JM_ERR_GEOMETRY (no message) if A is singular relative to its scale. */
int jm_mat3_inverse(const double A[9], double out[9]);

/* The point H (x, y, 1) dehomogenised into (*u, *v); returns its scale w, which the caller tests
 * (0 or negative: at infinity, or behind). */
double jm_homography_apply(const double H[9], double x, double y, double *u, double *v);

/* qsort comparator of doubles, ascending. */
int jm_cmp_double(const void *a, const void *b);
int jm_cmp_int64(const void *a, const void *b); /* int64_t, ascending */

/* The median of v[0..n-1]: the middle value, or the mean of the two middle values when n is
 * even; 0 for n = 0. Sorts v in place. */
double jm_median(double *v, size_t n);

/* The q-quantile (0 <= q <= 1) of v[0..n-1], linear between order statistics; 0 for n = 0. Sorts
 * v in place. */
double jm_quantile(double *v, size_t n, double q);

/* The one-sided sign test: the probability of at least `wins` successes in wins + losses tosses of
 * a fair coin (1 when there are none). */
double jm_sign_test_p(int wins, int losses);

/* Held-out evidence for a model b with `extra` more parameters than model a, from their residuals
 * ra, rb on n held-out observations (each observation's RMS residual; INFINITY where a model
 * predicts nothing): how many b predicts better and worse, p the sign test of those, gain b's
 * log-likelihood gain sum ln(ra / rb), each residual taken as its observation's scale (-INFINITY
 * when b predicts nothing where a does; observations a does not predict add nothing), and price
 * the Bayesian information criterion's extra / 2 ln n. */
typedef struct {
    int better, worse;
    double p, gain, price;
} jm_heldout_evidence;

/* Fills *e; whether b wins: p < 0.05, or gain > price. */
int jm_heldout_prefers(const double *ra, const double *rb, int n, int extra, jm_heldout_evidence *e);

#endif
