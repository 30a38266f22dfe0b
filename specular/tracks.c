#include "tracks.h"

#include "../core/rng.h"
#include "../core/numeric.h"
#include "../core/status.h"
#include "conic.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

int jm_ray_from_pixel(const double P[12], double u, double v, jm_ray *r)
{
    double M[9] = {P[0], P[1], P[2], P[4], P[5], P[6], P[8], P[9], P[10]}, Mi[9];
    if (jm_mat3_inverse(M, Mi)) return JM_ERR_GEOMETRY;
    double p4[3] = {P[3], P[7], P[11]}, x[3] = {u, v, 1};
    for (int i = 0; i < 3; i++) {
        r->origin[i] = -(Mi[3 * i] * p4[0] + Mi[3 * i + 1] * p4[1] + Mi[3 * i + 2] * p4[2]);
        r->dir[i] = Mi[3 * i] * x[0] + Mi[3 * i + 1] * x[1] + Mi[3 * i + 2] * x[2];
    }
    double n = sqrt(dot3(r->dir, r->dir));
    /* orient towards positive depth: (P [C + d; 1])_3 = m3 . d must be > 0 */
    double s = (M[6] * r->dir[0] + M[7] * r->dir[1] + M[8] * r->dir[2]) < 0 ? -1 : 1;
    for (int i = 0; i < 3; i++) r->dir[i] *= s / n;
    return JM_OK;
}

double jm_ray_distance(const jm_ray *r, const double X[3])
{
    double d[3] = {X[0] - r->origin[0], X[1] - r->origin[1], X[2] - r->origin[2]};
    double t = dot3(d, r->dir);
    double e[3] = {d[0] - t * r->dir[0], d[1] - t * r->dir[1], d[2] - t * r->dir[2]};
    return sqrt(dot3(e, e));
}

int jm_ray_meet(const jm_ray *a, const jm_ray *b, double X[3])
{
    const jm_ray *rs[2] = {a, b};
    return jm_rays_meet(rs, 2, X);
}

int jm_rays_meet(const jm_ray *const *rays, int n, double X[3])
{
    /* minimise sum |(I - d d^T)(X - o)|^2: (sum I - d d^T) X = sum (I - d d^T) o */
    double A[9] = {0}, b[3] = {0}, Ai[9];
    for (int k = 0; k < n; k++) {
        const double *d = rays[k]->dir, *o = rays[k]->origin;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double m = (i == j) - d[i] * d[j];
                A[3 * i + j] += m;
                b[i] += m * o[j];
            }
    }
    if (jm_mat3_inverse(A, Ai)) return JM_ERR_GEOMETRY;
    for (int i = 0; i < 3; i++) X[i] = Ai[3 * i] * b[0] + Ai[3 * i + 1] * b[1] + Ai[3 * i + 2] * b[2];
    return JM_OK;
}

/* Marks, per frame, the closest free ray within tolerance; returns the count. */
static int support(const jm_ray *rays, int n, const int *taken, const double X[3], double tol, int *pick)
{
    int cnt = 0;
    for (int i = 0; i < n; i++) pick[i] = 0;
    for (int i = 0; i < n; i++) {
        if (taken[i] != -1) continue; /* assigned, or consumed by a rejected cluster (-2) */
        double d = jm_ray_distance(&rays[i], X);
        if (d >= tol) continue;
        /* in front of the ray's camera */
        double v[3] = {X[0] - rays[i].origin[0], X[1] - rays[i].origin[1], X[2] - rays[i].origin[2]};
        if (dot3(v, rays[i].dir) <= 0) continue;
        int better = 1;
        for (int j = 0; j < n; j++)
            if (j != i && pick[j] && rays[j].frame == rays[i].frame) {
                if (jm_ray_distance(&rays[j], X) <= d) better = 0;
                else pick[j] = 0, cnt--;
            }
        if (better) pick[i] = 1, cnt++;
    }
    return cnt;
}

static double spread(const jm_ray *rays, int n, const int *pick)
{
    double best = 1;
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++)
            if (pick[i] && pick[j]) {
                double c = dot3(rays[i].dir, rays[j].dir);
                if (c < best) best = c;
            }
    return acos(fmax(-1, fmin(1, best))) * 180 / 3.14159265358979323846;
}

int jm_tracks_find(const jm_ray *rays, int n, const jm_tracks_opts *o, int (*valid)(const double X[3], void *u),
                   void *user, int *assign, jm_light_hyp **lights, int *nlights)
{
    *lights = NULL;
    *nlights = 0;
    for (int i = 0; i < n; i++) assign[i] = -1;
    int *pick = malloc((size_t)(n ? n : 1) * sizeof *pick), *best_pick = malloc((size_t)(n ? n : 1) * sizeof *best_pick);
    const jm_ray **sel = malloc((size_t)(n ? n : 1) * sizeof *sel);
    jm_light_hyp *out = calloc((size_t)(o->max_lights > 0 ? o->max_lights : 1), sizeof *out);
    if (!pick || !best_pick || !sel || !out) {
        free(pick), free(best_pick), free(sel), free(out);
        return jm_nomem("tracks");
    }
    jm_rng rng;
    jm_rng_seed(&rng, o->seed);
    int nl = 0;
    while (nl < o->max_lights) {
        int best = 0;
        double bestX[3] = {0, 0, 0};
        for (int it = 0; it < o->iterations && n >= 2; it++) {
            int a = (int)jm_rng_below(&rng, (uint64_t)n), b = (int)jm_rng_below(&rng, (uint64_t)n);
            if (assign[a] != -1 || assign[b] != -1 || rays[a].frame == rays[b].frame) continue;
            double X[3];
            if (jm_ray_meet(&rays[a], &rays[b], X)) continue;
            if (jm_ray_distance(&rays[a], X) >= o->tolerance || jm_ray_distance(&rays[b], X) >= o->tolerance) continue;
            if (valid && !valid(X, user)) continue;
            int s = support(rays, n, assign, X, o->tolerance, pick);
            if (s > best) {
                best = s;
                memcpy(bestX, X, sizeof X);
                memcpy(best_pick, pick, (size_t)n * sizeof *pick);
            }
        }
        if (best < o->min_views) break;
        /* refine: least squares on the inliers, re-collect, once more */
        double X[3];
        memcpy(X, bestX, sizeof X);
        for (int r = 0; r < 2; r++) {
            int k = 0;
            for (int i = 0; i < n; i++)
                if (best_pick[i]) sel[k++] = &rays[i];
            double Y[3];
            if (k >= 2 && jm_rays_meet(sel, k, Y) == JM_OK && (!valid || valid(Y, user))) {
                int s = support(rays, n, assign, Y, o->tolerance, pick);
                if (s >= best) {
                    best = s;
                    memcpy(X, Y, sizeof Y);
                    memcpy(best_pick, pick, (size_t)n * sizeof *pick);
                }
            }
        }
        double sp = spread(rays, n, best_pick), ss = 0;
        for (int i = 0; i < n; i++)
            if (best_pick[i]) {
                double d = jm_ray_distance(&rays[i], X);
                ss += d * d;
            }
        /* consume the rays either way, so a weak cluster is not retried forever */
        int accept = sp >= o->min_spread_deg;
        for (int i = 0; i < n; i++)
            if (best_pick[i]) assign[i] = accept ? nl : -2;
        if (!accept) continue;
        memcpy(out[nl].X, X, sizeof X);
        out[nl].nviews = best;
        out[nl].spread_deg = sp;
        out[nl].rms = sqrt(ss / best);
        nl++;
    }
    for (int i = 0; i < n; i++)
        if (assign[i] == -2) assign[i] = -1;
    free(pick);
    free(best_pick);
    free(sel);
    *lights = out;
    *nlights = nl;
    return JM_OK;
}

int jm_assign_max(const double *score, int rows, int cols, double min_score, int *assign)
{
    for (int r = 0; r < rows; r++) assign[r] = -1;
    const int n = rows > cols ? rows : cols;
    if (n == 0) return JM_OK;
    /* square cost matrix, 1-based as in the potentials formulation; pairs below min_score cost
     * nothing, like leaving both unassigned */
    double *u = calloc((size_t)n + 1, sizeof *u), *v = calloc((size_t)n + 1, sizeof *v), *minv = malloc(((size_t)n + 1) * sizeof *minv);
    int *p = calloc((size_t)n + 1, sizeof *p), *way = calloc((size_t)n + 1, sizeof *way);
    unsigned char *used = malloc((size_t)n + 1);
    int rc = u && v && minv && p && way && used ? JM_OK : jm_nomem("assignment");
#define COST(i, j) ((i) <= rows && (j) <= cols && score[((i) - 1) * cols + (j) - 1] >= min_score ? -score[((i) - 1) * cols + (j) - 1] : 0.0)
    for (int i = 1; i <= n && !rc; i++) {
        p[0] = i;
        int j0 = 0;
        for (int j = 0; j <= n; j++) minv[j] = INFINITY, used[j] = 0;
        do {
            used[j0] = 1;
            int i0 = p[j0], j1 = 0;
            double delta = INFINITY;
            for (int j = 1; j <= n; j++) {
                if (used[j]) continue;
                double cur = COST(i0, j) - u[i0] - v[j];
                if (cur < minv[j]) minv[j] = cur, way[j] = j0;
                if (minv[j] < delta) delta = minv[j], j1 = j;
            }
            for (int j = 0; j <= n; j++) {
                if (used[j]) u[p[j]] += delta, v[j] -= delta;
                else minv[j] -= delta;
            }
            j0 = j1;
        } while (p[j0] != 0);
        do {
            int j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
        } while (j0);
    }
    for (int j = 1; j <= n && !rc; j++) {
        int i = p[j];
        if (i >= 1 && i <= rows && j <= cols && score[(i - 1) * cols + j - 1] >= min_score) assign[i - 1] = j - 1;
    }
#undef COST
    free(u), free(v), free(minv), free(p), free(way), free(used);
    return rc;
}
