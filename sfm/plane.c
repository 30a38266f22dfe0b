#include "plane.h"

#include "../core/rng.h"
#include "../core/numeric.h"
#include "../core/status.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void jm_plane_opts_init(jm_plane_opts *o)
{
    o->iterations = 2000;
    o->threshold = 0.01;
    o->min_inliers = 30;
    o->seed = 1;
}


int jm_plane_lsq(const double *pts, size_t n, const unsigned char *mask, double nrm[3], double *d, double centroid[3],
                 double axis_u[3])
{
    double c[3] = {0, 0, 0};
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        if (mask && !mask[i]) continue;
        for (int j = 0; j < 3; j++) c[j] += pts[3 * i + j];
        k++;
    }
    if (k < 3) return jm_fail(JM_ERR_GEOMETRY, "plane: fewer than 3 points");
    for (int j = 0; j < 3; j++) c[j] /= (double)k;
    double A[9] = {0}, w[3];
    for (size_t i = 0; i < n; i++) {
        if (mask && !mask[i]) continue;
        double x[3] = {pts[3 * i] - c[0], pts[3 * i + 1] - c[1], pts[3 * i + 2] - c[2]};
        for (int r = 0; r < 3; r++)
            for (int s = 0; s < 3; s++) A[3 * r + s] += x[r] * x[s];
    }
    if (LAPACKE_dsyev(LAPACK_ROW_MAJOR, 'V', 'U', 3, A, 3, w) != 0)
        return jm_fail(JM_ERR_GEOMETRY, "plane: eigen-decomposition failed");
    /* eigenvalues ascending: column 0 is the normal, column 2 the main in-plane axis */
    for (int j = 0; j < 3; j++) {
        nrm[j] = A[3 * j];
        if (axis_u) axis_u[j] = A[3 * j + 2];
    }
    *d = -jm_vec3_dot(nrm, c);
    if (centroid) memcpy(centroid, c, sizeof c);
    return JM_OK;
}

/* Number of points within thr; with cams, -1 if the cameras are on both sides. */
static size_t count_inliers(const double *pts, size_t n, const double nrm[3], double d, double thr, unsigned char *mask)
{
    size_t k = 0;
    for (size_t i = 0; i < n; i++) {
        int in = fabs(jm_vec3_dot(nrm, pts + 3 * i) + d) < thr;
        if (mask) mask[i] = (unsigned char)in;
        k += (size_t)in;
    }
    return k;
}

static int cameras_one_side(const double *centres, size_t ncams, const double nrm[3], double d)
{
    int pos = 0, neg = 0;
    for (size_t i = 0; i < ncams; i++) {
        double s = jm_vec3_dot(nrm, centres + 3 * i) + d;
        pos += s > 0, neg += s < 0;
    }
    return !(pos && neg);
}

int jm_plane_fit(const double *pts, size_t n, const double *centres, size_t ncams, const jm_plane_opts *o,
                 jm_plane *out, unsigned char *inlier)
{
    memset(out, 0, sizeof *out);
    if (n < 3 || n < o->min_inliers)
        return jm_fail(JM_ERR_GEOMETRY, "plane: only %zu 3D points, need at least %zu", n, o->min_inliers < 3 ? 3 : o->min_inliers);
    jm_rng rng;
    jm_rng_seed(&rng, o->seed);
    double best_n[3] = {0, 0, 1}, best_d = 0;
    size_t best = 0, best_any = 0;
    for (int it = 0; it < o->iterations; it++) {
        size_t a = jm_rng_below(&rng, n), b = jm_rng_below(&rng, n), c = jm_rng_below(&rng, n);
        if (a == b || b == c || a == c) continue;
        double e1[3], e2[3], nr[3];
        for (int j = 0; j < 3; j++) e1[j] = pts[3 * b + j] - pts[3 * a + j], e2[j] = pts[3 * c + j] - pts[3 * a + j];
        jm_vec3_cross(e1, e2, nr);
        double len = sqrt(jm_vec3_dot(nr, nr));
        if (len < 1e-12) continue;
        for (int j = 0; j < 3; j++) nr[j] /= len;
        double d = -jm_vec3_dot(nr, pts + 3 * a);
        size_t k = count_inliers(pts, n, nr, d, o->threshold, NULL);
        if (k > best_any) best_any = k;
        if (k > best && cameras_one_side(centres, ncams, nr, d)) {
            best = k;
            memcpy(best_n, nr, sizeof nr);
            best_d = d;
        }
    }
    if (best < o->min_inliers) {
        if (best_any >= o->min_inliers)
            return jm_fail(JM_ERR_GEOMETRY, "plane: the best-supported planes (%zu points) cut through the cameras", best_any);
        return jm_fail(JM_ERR_GEOMETRY, "plane: no plane has enough support (best %zu of %zu points within %g, need %zu)",
                       best_any, n, o->threshold, o->min_inliers);
    }
    unsigned char *mask = malloc(n);
    if (!mask) return jm_nomem("plane");
    double nr[3], d = best_d, c[3], u[3];
    memcpy(nr, best_n, sizeof nr);
    int rc = JM_OK;
    for (int refit = 0; refit < 3 && rc == JM_OK; refit++) {
        count_inliers(pts, n, nr, d, o->threshold, mask);
        rc = jm_plane_lsq(pts, n, mask, nr, &d, c, u);
    }
    if (rc) { free(mask); return rc; }
    size_t k = count_inliers(pts, n, nr, d, o->threshold, mask);
    /* orient towards the cameras */
    double side = 0;
    for (size_t i = 0; i < ncams; i++) side += jm_vec3_dot(nr, centres + 3 * i) + d;
    if (side < 0) {
        for (int j = 0; j < 3; j++) nr[j] = -nr[j];
        d = -d;
    }
    double ss = 0;
    for (size_t i = 0; i < n; i++)
        if (mask[i]) {
            double e = jm_vec3_dot(nr, pts + 3 * i) + d;
            ss += e * e;
        }
    memcpy(out->n, nr, sizeof nr);
    out->d = d;
    double dc = jm_vec3_dot(nr, c) + d;
    for (int j = 0; j < 3; j++) out->origin[j] = c[j] - dc * nr[j];
    /* u: main in-plane direction, sign fixed (largest component positive) for stable output */
    double um = jm_vec3_dot(u, nr);
    for (int j = 0; j < 3; j++) u[j] -= um * nr[j];
    double ul = sqrt(jm_vec3_dot(u, u));
    int big = 0;
    for (int j = 0; j < 3; j++) {
        u[j] /= ul;
        if (fabs(u[j]) > fabs(u[big])) big = j;
    }
    if (u[big] < 0)
        for (int j = 0; j < 3; j++) u[j] = -u[j];
    memcpy(out->u, u, sizeof u);
    jm_vec3_cross(nr, u, out->v);
    out->inliers = k;
    out->rms = sqrt(ss / (double)k);
    out->threshold = o->threshold;
    if (inlier) memcpy(inlier, mask, n);
    free(mask);
    return JM_OK;
}

void jm_plane_reflection(const jm_plane *p, double S[16])
{
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) S[4 * r + c] = (r == c) - 2 * p->n[r] * p->n[c];
        S[4 * r + 3] = -2 * p->d * p->n[r];
    }
    S[12] = S[13] = S[14] = 0;
    S[15] = 1;
}

void jm_plane_reflect_point(const jm_plane *p, const double X[3], double Y[3])
{
    double s = jm_plane_distance(p, X);
    for (int j = 0; j < 3; j++) Y[j] = X[j] - 2 * s * p->n[j];
}

double jm_plane_distance(const jm_plane *p, const double X[3]) { return jm_vec3_dot(p->n, X) + p->d; }

void jm_plane_homography(const jm_plane *p, const double K[9], const double R[9], const double t[3], double H[9])
{
    double cols[3][3];
    for (int r = 0; r < 3; r++) {
        cols[0][r] = R[3 * r] * p->u[0] + R[3 * r + 1] * p->u[1] + R[3 * r + 2] * p->u[2];
        cols[1][r] = R[3 * r] * p->v[0] + R[3 * r + 1] * p->v[1] + R[3 * r + 2] * p->v[2];
        cols[2][r] = R[3 * r] * p->origin[0] + R[3 * r + 1] * p->origin[1] + R[3 * r + 2] * p->origin[2] + t[r];
    }
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) H[3 * r + c] = K[3 * r] * cols[c][0] + K[3 * r + 1] * cols[c][1] + K[3 * r + 2] * cols[c][2];
}
