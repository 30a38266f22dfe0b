#include "align.h"

#include "../core/status.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

int jm_similarity_align(const double *a, const double *b, size_t n, double *s, double R[9], double t[3])
{
    if (n < 3) return jm_fail(JM_ERR_GEOMETRY, "align: %zu point pairs, need 3", n);
    double ma[3] = {0}, mb[3] = {0}, Sab[9] = {0}, va = 0;
    for (size_t i = 0; i < n; i++)
        for (int j = 0; j < 3; j++) ma[j] += a[3 * i + j] / (double)n, mb[j] += b[3 * i + j] / (double)n;
    for (size_t i = 0; i < n; i++) {
        double da[3], db[3];
        for (int j = 0; j < 3; j++) da[j] = a[3 * i + j] - ma[j], db[j] = b[3 * i + j] - mb[j];
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) Sab[3 * r + c] += db[r] * da[c] / (double)n;
        va += (da[0] * da[0] + da[1] * da[1] + da[2] * da[2]) / (double)n;
    }
    if (!(va > 0)) return jm_fail(JM_ERR_GEOMETRY, "align: the points coincide");
    double U[9], Vt[9], S[3], sup[2];
    if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', 3, 3, Sab, 3, S, U, 3, Vt, 3, sup) != 0)
        return jm_fail(JM_ERR_GEOMETRY, "align: SVD failed");
    double detU = U[0] * (U[4] * U[8] - U[5] * U[7]) - U[1] * (U[3] * U[8] - U[5] * U[6]) + U[2] * (U[3] * U[7] - U[4] * U[6]);
    double detV = Vt[0] * (Vt[4] * Vt[8] - Vt[5] * Vt[7]) - Vt[1] * (Vt[3] * Vt[8] - Vt[5] * Vt[6]) + Vt[2] * (Vt[3] * Vt[7] - Vt[4] * Vt[6]);
    double D[3] = {1, 1, detU * detV < 0 ? -1 : 1};
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            double v = 0;
            for (int k = 0; k < 3; k++) v += U[3 * r + k] * D[k] * Vt[3 * k + c];
            R[3 * r + c] = v;
        }
    *s = (S[0] * D[0] + S[1] * D[1] + S[2] * D[2]) / va;
    for (int r = 0; r < 3; r++) t[r] = mb[r] - *s * (R[3 * r] * ma[0] + R[3 * r + 1] * ma[1] + R[3 * r + 2] * ma[2]);
    return JM_OK;
}

void jm_similarity_apply(double s, const double R[9], const double t[3], const double x[3], double y[3])
{
    double r[3];
    for (int i = 0; i < 3; i++) r[i] = s * (R[3 * i] * x[0] + R[3 * i + 1] * x[1] + R[3 * i + 2] * x[2]) + t[i];
    memcpy(y, r, sizeof r);
}
