#include "tracks.h"

#include "../core/rng.h"
#include "../core/numeric.h"
#include "../core/status.h"
#include "conic.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void project(const double P[12], const double X[3], double x[3])
{
    for (int k = 0; k < 3; k++) x[k] = P[4 * k] * X[0] + P[4 * k + 1] * X[1] + P[4 * k + 2] * X[2] + P[4 * k + 3];
}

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

/* The image in camera Q of the ray of P's undistorted pixel (u, v) between the points near_h
 * above the plane and far_h below it: its ends x (false: the ray does not cross the plane in
 * front of P, or an end is behind Q). */
static bool ray_segment(const jm_plane *pl, const double P[12], const double Q[12], double u, double v, double near_h, double far_h, double x[4])
{
    jm_ray r;
    if (jm_ray_from_pixel(P, u, v, &r)) return false;
    const double h0 = jm_plane_distance(pl, r.origin), rate = dot3(pl->n, r.dir); /* height along the ray: h0 + s rate */
    if (!(h0 > near_h) || !(rate < -1e-12)) return false;
    for (int k = 0; k < 2; k++) {
        const double sk = ((k ? -far_h : near_h) - h0) / rate, X[3] = {r.origin[0] + sk * r.dir[0], r.origin[1] + sk * r.dir[1], r.origin[2] + sk * r.dir[2]};
        double y[3];
        project(Q, X, y);
        if (!(y[2] > 0)) return false;
        x[2 * k] = y[0] / y[2], x[2 * k + 1] = y[1] / y[2];
    }
    return true;
}

/* Distance from (u, v) to the segment x[0..1] - x[2..3]. */
static double segment_distance(const double x[4], double u, double v)
{
    const double dx = x[2] - x[0], dy = x[3] - x[1], L2 = dx * dx + dy * dy;
    const double t = L2 > 0 ? fmax(0, fmin(1, ((u - x[0]) * dx + (v - x[1]) * dy) / L2)) : 0;
    return hypot(u - x[0] - t * dx, v - x[1] - t * dy);
}

void jm_chains_link(const jm_chain_obs *o, int n, const jm_plane *pl, int gap, double near_h, double far_h, int *next, int *prev)
{
    for (int a = 0; a < n; a++) next[a] = prev[a] = -1;
    for (int a = 0; a < n; a++) {
        int best = -1;
        for (int g = 1; g <= gap && best < 0; g++) {
            double bd = INFINITY, x[4];
            for (int b = a + 1; b < n && o[b].frame <= o[a].frame + g; b++) {
                if (o[b].frame != o[a].frame + g || prev[b] >= 0 || !ray_segment(pl, o[a].P, o[b].P, o[a].u, o[a].v, near_h, far_h, x)) continue;
                const double d = segment_distance(x, o[b].u, o[b].v);
                if (d < o[a].a + o[b].a && d < bd) bd = d, best = b;
            }
        }
        if (best >= 0) next[a] = best, prev[best] = a;
    }
}

jm_chain_kind jm_chain_classify(const jm_chain_obs *o, const int *idx, int m, const jm_plane *pl, double fixed_px, double min_spread_deg,
                                double min_height, double X[3], double *rms_px)
{
    jm_ray *r = malloc(sizeof *r * (size_t)(m > 0 ? m : 1));
    const jm_ray **rp = malloc(sizeof *rp * (size_t)(m > 0 ? m : 1));
    int ok = r && rp && m >= 2;
    for (int k = 0; k < m && ok; k++) ok = !jm_ray_from_pixel(o[idx[k]].P, o[idx[k]].u, o[idx[k]].v, &r[k]), rp[k] = &r[k];
    ok = ok && !jm_rays_meet(rp, m, X);
    double ss = 0, cmin = 1;
    for (int k = 0; k < m && ok; k++) {
        double x[3];
        project(o[idx[k]].P, X, x);
        if (!(x[2] > 0)) ok = 0;
        else ss += pow(x[0] / x[2] - o[idx[k]].u, 2) + pow(x[1] / x[2] - o[idx[k]].v, 2);
        for (int j = k + 1; j < m; j++) cmin = fmin(cmin, dot3(r[k].dir, r[j].dir));
    }
    free(r), free(rp);
    *rms_px = ok ? sqrt(ss / m) : INFINITY;
    if (!(*rms_px <= fixed_px) || acos(fmax(-1, fmin(1, cmin))) * 180 / M_PI < min_spread_deg) return JM_CHAIN_MOVING;
    return jm_plane_distance(pl, X) > -min_height ? JM_CHAIN_SURFACE : JM_CHAIN_MIRROR;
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
