#include "numeric.h"

#include "status.h"

#include <math.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>

double jm_vec3_dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

void jm_vec3_cross(const double a[3], const double b[3], double c[3])
{
    double r[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    memcpy(c, r, sizeof r);
}

void jm_mat3_mul(const double A[9], const double B[9], double out[9])
{
    double r[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) r[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
    memcpy(out, r, sizeof r);
}

void jm_mat3_transpose(const double A[9], double out[9])
{
    double r[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) r[3 * j + i] = A[3 * i + j];
    memcpy(out, r, sizeof r);
}

int jm_mat3_inverse(const double A[9], double out[9])
{
    double c[9];
    c[0] = A[4] * A[8] - A[5] * A[7];
    c[1] = A[2] * A[7] - A[1] * A[8];
    c[2] = A[1] * A[5] - A[2] * A[4];
    c[3] = A[5] * A[6] - A[3] * A[8];
    c[4] = A[0] * A[8] - A[2] * A[6];
    c[5] = A[2] * A[3] - A[0] * A[5];
    c[6] = A[3] * A[7] - A[4] * A[6];
    c[7] = A[1] * A[6] - A[0] * A[7];
    c[8] = A[0] * A[4] - A[1] * A[3];
    double det = A[0] * c[0] + A[1] * c[3] + A[2] * c[6];
    double scale = 0;
    for (int i = 0; i < 9; i++) scale = fmax(scale, fabs(A[i]));
    if (!(fabs(det) > 1e-300) || fabs(det) < 1e-14 * scale * scale * scale) return JM_ERR_GEOMETRY;
    for (int i = 0; i < 9; i++) out[i] = c[i] / det;
    return JM_OK;
}

int jm_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int jm_cmp_int64(const void *a, const void *b)
{
    const int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

double jm_median(double *v, size_t n)
{
    if (!n) return 0;
    qsort(v, n, sizeof *v, jm_cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double jm_quantile(double *v, size_t n, double q)
{
    if (!n) return 0;
    qsort(v, n, sizeof *v, jm_cmp_double);
    double r = fmin(fmax(q, 0), 1) * (double)(n - 1);
    size_t i = (size_t)r;
    return i + 1 < n ? v[i] + (r - (double)i) * (v[i + 1] - v[i]) : v[n - 1];
}

double jm_homography_apply(const double H[9], double x, double y, double *u, double *v)
{
    double w = H[6] * x + H[7] * y + H[8];
    *u = (H[0] * x + H[1] * y + H[2]) / w, *v = (H[3] * x + H[4] * y + H[5]) / w;
    return w;
}

double jm_sign_test_p(int wins, int losses)
{
    const int n = wins + losses;
    double p = 0, lt = -n * M_LN2; /* ln(C(n, k) / 2^n) from k = 0, in logarithms: 2^-n underflows past n = 1074 */
    for (int k = 0; k <= n; k++) {
        if (k >= wins) p += exp(lt);
        lt += log((double)(n - k) / (k + 1));
    }
    return p < 1 ? p : 1;
}

int jm_heldout_prefers(const double *ra, const double *rb, int n, int extra, jm_heldout_evidence *e)
{
    *e = (jm_heldout_evidence){0, 0, 1, 0, n > 0 ? 0.5 * extra * log((double)n) : 0};
    for (int v = 0; v < n; v++) {
        e->better += rb[v] < ra[v], e->worse += rb[v] > ra[v];
        if (isfinite(ra[v])) e->gain += isfinite(rb[v]) ? log(ra[v] / rb[v]) : -INFINITY;
    }
    e->p = jm_sign_test_p(e->better, e->worse);
    return (e->better + e->worse > 0 && e->p < 0.05) || e->gain > e->price;
}
