#include "quadric.h"

#include "../core/status.h"
#include "conic.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void jm_ellipsoid_to_dual(const jm_ellipsoid *e, double Q[16])
{
    /* Q* = [R D R^T - t t^T, -t; -t^T, -1] */
    const double *R = e->R, *t = e->center;
    double d[3] = {e->axes[0] * e->axes[0], e->axes[1] * e->axes[1], e->axes[2] * e->axes[2]};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int k = 0; k < 3; k++) s += R[3 * i + k] * d[k] * R[3 * j + k];
            Q[4 * i + j] = s - t[i] * t[j];
        }
        Q[4 * i + 3] = Q[12 + i] = -t[i];
    }
    Q[15] = -1;
}

int jm_dual_to_ellipsoid(const double Qin[16], jm_ellipsoid *e)
{
    double Q[16];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) Q[4 * i + j] = 0.5 * (Qin[4 * i + j] + Qin[4 * j + i]);
    double scale = 0;
    for (int i = 0; i < 16; i++) scale = fmax(scale, fabs(Q[i]));
    if (!(fabs(Q[15]) > 1e-12 * scale)) return jm_fail(JM_ERR_GEOMETRY, "quadric: Q*44 ~ 0 (unbounded quadric)");
    double k = -1 / Q[15];
    for (int i = 0; i < 16; i++) Q[i] *= k;
    double c[3] = {-Q[3], -Q[7], -Q[11]}, A[9], w[3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) A[3 * i + j] = Q[4 * i + j] + c[i] * c[j];
    if (LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', 3, A, 3, w) != 0) return jm_fail(JM_ERR_GEOMETRY, "quadric: eigen-decomposition failed");
    if (!(w[0] > 0)) return jm_fail(JM_ERR_GEOMETRY, "quadric: not an ellipsoid (eigenvalues %.3g %.3g %.3g)", w[0], w[1], w[2]);
    memcpy(e->center, c, sizeof c);
    /* descending axes; columns of R in the same order, each with its largest component positive */
    for (int k2 = 0; k2 < 3; k2++) {
        int src = 2 - k2;
        e->axes[k2] = sqrt(w[src]);
        int big = 0;
        for (int i = 1; i < 3; i++)
            if (fabs(A[3 * i + src]) > fabs(A[3 * big + src])) big = i;
        double sgn = A[3 * big + src] < 0 ? -1 : 1;
        for (int i = 0; i < 3; i++) e->R[3 * i + k2] = sgn * A[3 * i + src];
    }
    double *R = e->R;
    double det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) + R[2] * (R[3] * R[7] - R[4] * R[6]);
    if (det < 0)
        for (int i = 0; i < 3; i++) R[3 * i + 2] = -R[3 * i + 2];
    return JM_OK;
}

void jm_quadric_project(const double P[12], const double Q[16], double Cs[9])
{
    double PQ[12];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 4; j++) {
            double s = 0;
            for (int k = 0; k < 4; k++) s += P[4 * i + k] * Q[4 * k + j];
            PQ[4 * i + j] = s;
        }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double s = 0;
            for (int k = 0; k < 4; k++) s += PQ[4 * i + k] * P[4 * j + k];
            Cs[3 * i + j] = s;
        }
}

void jm_mirror_camera(const double P[12], const double S[16], double Pm[12])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 4; j++) {
            double s = 0;
            for (int k = 0; k < 4; k++) s += P[4 * i + k] * S[4 * k + j];
            Pm[4 * i + j] = s;
        }
}

double jm_camera_depth(const double P[12], const double X[3]) { return P[8] * X[0] + P[9] * X[1] + P[10] * X[2] + P[11]; }

/* B(P): c = B q for the upper triangles c = (C11 C12 C13 C22 C23 C33), q = (Q11 Q12 Q13 Q14 Q22 Q23 Q24 Q33 Q34 Q44). */
static void build_B(const double P[12], double B[60])
{
    static const int ca[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
    static const int qa[10][2] = {{0, 0}, {0, 1}, {0, 2}, {0, 3}, {1, 1}, {1, 2}, {1, 3}, {2, 2}, {2, 3}, {3, 3}};
    for (int r = 0; r < 6; r++) {
        int a = ca[r][0], b = ca[r][1];
        for (int c = 0; c < 10; c++) {
            int j = qa[c][0], k = qa[c][1];
            double v = P[4 * a + j] * P[4 * b + k];
            if (j != k) v += P[4 * a + k] * P[4 * b + j];
            B[10 * r + c] = v;
        }
    }
}

int jm_quadric_linear(const double *Ps, const double *Cs, int n, int precondition, double Q[16], double *alpha)
{
    if (n < 3) return jm_fail(JM_ERR_GEOMETRY, "quadric: %d views, need at least 3", n);
    double N[100] = {0};
    double *Bs = malloc((size_t)n * 60 * sizeof(double)), *cs = malloc((size_t)n * 6 * sizeof(double));
    if (!Bs || !cs) {
        free(Bs);
        free(cs);
        return jm_nomem("quadric");
    }
    int rc = JM_OK;
    for (int v = 0; v < n && rc == JM_OK; v++) {
        double P[12], C[9];
        memcpy(P, Ps + 12 * v, sizeof P);
        memcpy(C, Cs + 9 * v, sizeof C);
        if (precondition) {
            jm_ellipse e;
            if (jm_dual_to_ellipse(C, &e)) {
                rc = jm_fail(JM_ERR_GEOMETRY, "quadric: view %d: conic is not an ellipse", v + 1);
                break;
            }
            double s = sqrt(e.a * e.a + e.b * e.b);
            double Hi[9] = {1 / s, 0, -e.cx / s, 0, 1 / s, -e.cy / s, 0, 0, 1};
            double Cn[9], Pn[12];
            jm_dual_transform(Hi, C, Cn);
            if (jm_dual_normalize(Cn)) {
                rc = jm_fail(JM_ERR_GEOMETRY, "quadric: view %d: degenerate conic", v + 1);
                break;
            }
            memcpy(C, Cn, sizeof C);
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 4; j++) Pn[4 * i + j] = Hi[3 * i] * P[j] + Hi[3 * i + 1] * P[4 + j] + Hi[3 * i + 2] * P[8 + j];
            memcpy(P, Pn, sizeof P);
        }
        /* unit camera scale (the per-view alpha absorbs it) */
        double pn = 0;
        for (int i = 0; i < 12; i++) pn += P[i] * P[i];
        pn = sqrt(pn);
        for (int i = 0; i < 12; i++) P[i] /= pn;
        double *B = Bs + 60 * v, *c = cs + 6 * v;
        build_B(P, B);
        c[0] = C[0], c[1] = C[1], c[2] = C[2], c[3] = C[4], c[4] = C[5], c[5] = C[8];
        double cn = 0;
        for (int i = 0; i < 6; i++) cn += c[i] * c[i];
        cn = sqrt(cn);
        for (int i = 0; i < 6; i++) c[i] /= cn;
        /* A = (I - c c^T) B; N += A^T A */
        double A[60];
        for (int col = 0; col < 10; col++) {
            double d = 0;
            for (int r = 0; r < 6; r++) d += c[r] * B[10 * r + col];
            for (int r = 0; r < 6; r++) A[10 * r + col] = B[10 * r + col] - c[r] * d;
        }
        for (int i = 0; i < 10; i++)
            for (int j = 0; j < 10; j++) {
                double s = 0;
                for (int r = 0; r < 6; r++) s += A[10 * r + i] * A[10 * r + j];
                N[10 * i + j] += s;
            }
    }
    double w[10];
    if (rc == JM_OK && LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', 10, N, 10, w) != 0)
        rc = jm_fail(JM_ERR_GEOMETRY, "quadric: eigen-decomposition failed");
    if (rc == JM_OK) {
        double q[10];
        for (int i = 0; i < 10; i++) q[i] = N[10 * i]; /* eigenvector of the smallest eigenvalue */
        static const int qa[10][2] = {{0, 0}, {0, 1}, {0, 2}, {0, 3}, {1, 1}, {1, 2}, {1, 3}, {2, 2}, {2, 3}, {3, 3}};
        for (int i = 0; i < 10; i++) Q[4 * qa[i][0] + qa[i][1]] = Q[4 * qa[i][1] + qa[i][0]] = q[i];
        if (!(fabs(Q[15]) > 1e-14)) {
            rc = jm_fail(JM_ERR_GEOMETRY, "quadric: the solution is unbounded (Q*44 ~ 0)");
        } else {
            double k = -1 / Q[15];
            for (int i = 0; i < 16; i++) Q[i] *= k;
            for (int i = 0; i < 10; i++) q[i] *= k;
            if (alpha)
                for (int v = 0; v < n; v++) {
                    double s = 0;
                    for (int r = 0; r < 6; r++) {
                        double bq = 0;
                        for (int c2 = 0; c2 < 10; c2++) bq += Bs[60 * v + 10 * r + c2] * q[c2];
                        s += cs[6 * v + r] * bq;
                    }
                    /* conics are normalised to C*33 = -1 before scaling, so a positive alpha means
                     * B q has the sign of c */
                    alpha[v] = s;
                }
        }
    }
    free(Bs);
    free(cs);
    return rc;
}

void jm_rodrigues(const double w[3], double R[9])
{
    double th = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
    double k[3] = {0, 0, 1};
    if (th > 1e-300) k[0] = w[0] / th, k[1] = w[1] / th, k[2] = w[2] / th;
    double c = cos(th), s = sin(th), v = 1 - c;
    R[0] = c + k[0] * k[0] * v, R[1] = k[0] * k[1] * v - k[2] * s, R[2] = k[0] * k[2] * v + k[1] * s;
    R[3] = k[1] * k[0] * v + k[2] * s, R[4] = c + k[1] * k[1] * v, R[5] = k[1] * k[2] * v - k[0] * s;
    R[6] = k[2] * k[0] * v - k[1] * s, R[7] = k[2] * k[1] * v + k[0] * s, R[8] = c + k[2] * k[2] * v;
}

void jm_rotation_log(const double R[9], double w[3])
{
    double c = 0.5 * (R[0] + R[4] + R[8] - 1);
    c = fmax(-1, fmin(1, c));
    double th = acos(c);
    double v[3] = {R[7] - R[5], R[2] - R[6], R[3] - R[1]};
    if (th < 1e-12) {
        w[0] = v[0] / 2, w[1] = v[1] / 2, w[2] = v[2] / 2;
        return;
    }
    if (M_PI - th < 1e-6) {
        /* near pi: axis from the diagonal */
        int i = (R[0] >= R[4] && R[0] >= R[8]) ? 0 : (R[4] >= R[8] ? 1 : 2);
        double a[3];
        a[i] = sqrt(fmax(0, (R[4 * i] + 1) / 2));
        for (int j = 0; j < 3; j++)
            if (j != i) a[j] = (R[3 * i + j] + R[3 * j + i]) / (4 * a[i]);
        double nrm = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        for (int j = 0; j < 3; j++) w[j] = th * a[j] / nrm;
        return;
    }
    double s = th / (2 * sin(th));
    w[0] = s * v[0], w[1] = s * v[1], w[2] = s * v[2];
}
