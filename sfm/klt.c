#include "klt.h"

#include "../core/log.h"
#include "../core/numeric.h"
#include "../core/status.h"
#include "../io/cv.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MIN_DIST 8 /* px between corners */
/* Tracked on each image's local contrast (jm_cv_local_contrast) over this many px: through a
 * light switched on or off, raw intensities tracked 0 and 8 corners on dev_pair_switch and
 * dev_bulbs_marble, the local contrast 772 and 1573 */
#define CONTRAST_SIGMA 6.0

void jm_klt_free(jm_klt *k)
{
    free(k->H), free(k->inliers), free(k->steps);
    memset(k, 0, sizeof *k);
}

/* The pairs (pa[i], pb[i]) flagged in ok, into qa, qb; returns their count. */
static int gather(const float *pa, const float *pb, int n, const unsigned char *ok, float *qa, float *qb)
{
    int m = 0;
    for (int i = 0; i < n; i++)
        if (ok[i]) qa[2 * m] = pa[2 * i], qa[2 * m + 1] = pa[2 * i + 1], qb[2 * m] = pb[2 * i], qb[2 * m + 1] = pb[2 * i + 1], m++;
    return m;
}

/* Refines homography H (a -> b, OpenCV's pixel convention) on the local contrast images: every
 * corner is tracked again from where H puts it with a two-level pyramid (a step of a few pixels,
 * far below a texture's period, so no corner slips by one), and H refitted to those that agree
 * within 1.5 px; twice. *inliers gets their count (0: the step does not track from H). */
static int refine(const jm_image *a, const jm_image *b, const float *pa, int n, float *pb, unsigned char *ok, float *qa, float *qb,
                  unsigned char *inl, double H[9], int *inliers)
{
    *inliers = 0;
    for (int round = 0; round < 2; round++) {
        for (int i = 0; i < n; i++) {
            double u, v;
            jm_homography_apply(H, pa[2 * i], pa[2 * i + 1], &u, &v);
            pb[2 * i] = (float)u, pb[2 * i + 1] = (float)v;
        }
        int rc = jm_cv_flow(a, b, pa, n, pb, true, 1, 0.5, ok), m = rc ? 0 : gather(pa, pb, n, ok, qa, qb);
        if (rc) return rc;
        double Hn[9];
        if (m < 8 || jm_cv_ransac(qa, qb, m, false, 1.5, Hn, inl)) {
            jm_clear_error();
            *inliers = 0;
            return JM_OK;
        }
        memcpy(H, Hn, sizeof Hn);
        *inliers = 0;
        for (int j = 0; j < m; j++) *inliers += inl[j];
    }
    return JM_OK;
}

/* Up to MAX_MODELS homographies that the corners tracked from a to b with a LEVELS pyramid
 * support, the best supported first: on a periodic texture the corners split into groups one
 * period apart, and the largest group need not be the true motion. Appended to H (9 each). */
#define LEVELS 4
#define MAX_MODELS 3
static int coarse_models(const jm_image *a, const jm_image *b, const float *pa, int n, float *pb, unsigned char *ok, float *qa,
                         float *qb, unsigned char *inl, double *H, int *nh)
{
    int rc = jm_cv_flow(a, b, pa, n, pb, false, LEVELS, 1.0, ok), m = rc ? 0 : gather(pa, pb, n, ok, qa, qb);
    for (int k = 0; k < MAX_MODELS && !rc && m >= 8; k++) {
        if (jm_cv_ransac(qa, qb, m, false, 3.0, H + 9 * *nh, inl)) break;
        int kept = 0, support = 0;
        for (int j = 0; j < m; j++) support += inl[j];
        if (support < 8) break;
        (*nh)++;
        for (int j = 0; j < m; j++) /* the rest, for the next model */
            if (!inl[j]) qa[2 * kept] = qa[2 * j], qa[2 * kept + 1] = qa[2 * j + 1], qb[2 * kept] = qb[2 * j], qb[2 * kept + 1] = qb[2 * j + 1], kept++;
        m = kept;
    }
    jm_clear_error();
    return rc;
}

/* Whether homographies G and H move the image's corners and centre to within SAME_PX of each other:
 * one motion, refined to two nearby ends (a period slip moves them a period apart, several times
 * this); the better supported is kept. */
#define SAME_PX 3.0
static int same_motion(const double G[9], const double H[9], int w, int h)
{
    const double at[5][2] = {{0, 0}, {w, 0}, {0, h}, {w, h}, {w / 2.0, h / 2.0}};
    for (int c = 0; c < 5; c++) {
        double gx, gy, hx, hy;
        jm_homography_apply(G, at[c][0], at[c][1], &gx, &gy);
        jm_homography_apply(H, at[c][0], at[c][1], &hx, &hy);
        if ((gx - hx) * (gx - hx) + (gy - hy) * (gy - hy) > SAME_PX * SAME_PX) return 0;
    }
    return 1;
}

/* One step a -> b from the n corners pa of a (OpenCV's pixel convention): candidates for the
 * plane's motion from every source that applies (the corners tracked on the local contrast and on
 * the raw grey images with a LEVELS pyramid, each split into the groups of corners that move
 * alike; the step before's motion, the camera moving on as it did; no motion), each refined on
 * the local contrast, then the one that lines the two raw images up best (jm_cv_warp_mad)
 * chosen: the images' non-periodic content decides between motions a period apart. st gets H,
 * its inliers (0: the step does not track), its agreement and the best other candidate's. */
#define MAX_CANDS (2 * MAX_MODELS + 2)
#define SUBSET 4
static int step(const jm_image *ga, const jm_image *gb, const jm_image *la, const jm_image *lb, const float *pa, int n, const double *prev,
                double H[9], jm_klt_step *st)
{
    memset(st, 0, sizeof *st);
    st->mad = st->alt_mad = NAN;
    st->first = -1;
    size_t cap = (size_t)(n ? n : 1);
    float *pb = malloc(sizeof(float) * 6 * cap);
    unsigned char *ok = malloc(cap), *inl = malloc(cap);
    if (!pb || !ok || !inl) {
        free(pb), free(ok), free(inl);
        return jm_nomem("klt");
    }
    float *qa = pb + 2 * cap, *qb = qa + 2 * cap;
    double C[9 * MAX_CANDS];
    int nc = 0, rc = coarse_models(la, lb, pa, n, pb, ok, qa, qb, inl, C, &nc);
    const int first_lc = nc > 0; /* candidate 0: the local contrast's best supported motion, what the tracker took before */
    if (!rc) rc = coarse_models(ga, gb, pa, n, pb, ok, qa, qb, inl, C, &nc);
    if (prev) memcpy(C + 9 * nc++, prev, 9 * sizeof(double));
    const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(C + 9 * nc++, I, sizeof I);
    /* each candidate refined on every SUBSET-th corner (enough to line the images up for the
     * comparison), the chosen one again on all of them */
    const int ns = n / SUBSET;
    float *ps = malloc(sizeof(float) * 2 * (size_t)(ns ? ns : 1));
    if (!rc && !ps) rc = jm_nomem("klt");
    for (int i = 0; i < ns && !rc; i++) ps[2 * i] = pa[2 * SUBSET * i], ps[2 * i + 1] = pa[2 * SUBSET * i + 1];
    double R[9 * MAX_CANDS], mad[MAX_CANDS];
    int inliers[MAX_CANDS], nr = 0, best = -1;
    for (int c = 0; c < nc && !rc; c++) {
        double Hc[9], ov;
        int in;
        memcpy(Hc, C + 9 * c, sizeof Hc);
        if ((rc = refine(la, lb, ps, ns, pb, ok, qa, qb, inl, Hc, &in)) || in < 8) continue;
        int dup = -1;
        for (int r = 0; r < nr && dup < 0; r++)
            if (same_motion(R + 9 * r, Hc, ga->width, ga->height)) dup = r;
        if (dup >= 0) { /* the same motion: the better supported end of it */
            if (in > inliers[dup]) {
                if ((rc = jm_cv_warp_mad(ga, gb, Hc, &mad[dup], &ov))) break;
                memcpy(R + 9 * dup, Hc, sizeof Hc), inliers[dup] = in;
            }
            continue;
        }
        if ((rc = jm_cv_warp_mad(ga, gb, Hc, &mad[nr], &ov))) break;
        if (!(ov > 0.2)) continue; /* too little of the frames overlap to judge */
        memcpy(R + 9 * nr, Hc, sizeof Hc);
        inliers[nr] = in;
        if (c == 0 && first_lc) st->first = nr;
        nr++;
    }
    free(ps);
    for (int r = 0; r < nr; r++)
        if (best < 0 || mad[r] < mad[best]) best = r;
    if (!rc && best >= 0) {
        memcpy(H, R + 9 * best, 9 * sizeof(double));
        rc = refine(la, lb, pa, n, pb, ok, qa, qb, inl, H, &st->inliers);
        st->mad = mad[best], st->candidates = nr;
        st->switched = first_lc && st->first != best;
        for (int r = 0; r < nr; r++)
            if (r != best && (isnan(st->alt_mad) || mad[r] < st->alt_mad)) st->alt_mad = mad[r];
    }
    if (!first_lc) st->switched = st->inliers > 0;
    if (!rc) jm_clear_error(); /* a step with no homography is not an error: it does not track */
    free(pb), free(ok), free(inl);
    return rc;
}

int jm_klt_track(char *const *paths, size_t n, int max_corners, jm_klt *out)
{
    memset(out, 0, sizeof *out);
    out->n = n;
    size_t steps = n > 1 ? n - 1 : 1;
    out->H = calloc(9 * steps, sizeof(double));
    out->inliers = calloc(steps, sizeof(int));
    out->steps = calloc(steps, sizeof *out->steps);
    float *pa = malloc(sizeof(float) * 2 * (size_t)max_corners);
    int rc = out->H && out->inliers && out->steps && pa ? JM_OK : jm_nomem("klt");
    jm_image prev = {0}, cur = {0}, prevl = {0}, curl = {0};
    double Hprev[9];
    int have_prev = 0;
    for (size_t f = 0; f < n && !rc; f++) {
        if ((rc = jm_image_read(paths[f], 1, 0, &cur))) break;
        if ((rc = jm_image_alloc(&curl, cur.width, cur.height, 1))) break;
        for (int y = 0; y < cur.height; y++) memcpy(curl.data + (size_t)y * curl.stride, cur.data + (size_t)y * cur.stride, (size_t)cur.width);
        if ((rc = jm_cv_local_contrast(&curl, CONTRAST_SIGMA))) break;
        if (f > 0) {
            int nc = 0;
            double Hcv[9];
            jm_klt_step *st = &out->steps[f - 1];
            if ((rc = jm_cv_corners(&prevl, max_corners, MIN_DIST, pa, &nc)) ||
                (rc = step(&prev, &cur, &prevl, &curl, pa, nc, have_prev ? Hprev : NULL, Hcv, st)))
                break;
            out->inliers[f - 1] = st->inliers;
            have_prev = st->inliers > 0;
            if (have_prev) memcpy(Hprev, Hcv, sizeof Hcv);
            /* COLMAP's pixels are OpenCV's + 0.5: H = T Hcv T^-1 with T a shift by 0.5 */
            double T[9] = {1, 0, 0.5, 0, 1, 0.5, 0, 0, 1}, Ti[9] = {1, 0, -0.5, 0, 1, -0.5, 0, 0, 1}, A[9];
            jm_mat3_mul(Hcv, Ti, A);
            jm_mat3_mul(T, A, out->H + 9 * (f - 1));
            jm_debug("klt: %s -> %s: %d inliers, agreement %.2f (the next best of %d motions %.2f)%s", paths[f - 1], paths[f], st->inliers, st->mad,
                     st->candidates, st->alt_mad, st->switched ? "; not the motion most corners support" : "");
        }
        jm_image_free(&prev), jm_image_free(&prevl);
        prev = cur, prevl = curl;
        memset(&cur, 0, sizeof cur), memset(&curl, 0, sizeof curl);
    }
    jm_image_free(&prev), jm_image_free(&prevl);
    jm_image_free(&cur), jm_image_free(&curl);
    free(pa);
    if (rc) jm_klt_free(out);
    return rc;
}

int jm_klt_chain(const jm_klt *k, size_t a, size_t b, double H[9])
{
    double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, T[9];
    memcpy(H, I, sizeof I);
    for (size_t s = a; s < b; s++) {
        if (s + 1 >= k->n || !k->inliers[s]) return 0;
        jm_mat3_mul(k->H + 9 * s, H, T);
        memcpy(H, T, sizeof T);
    }
    return 1;
}

int jm_klt_weakest(const jm_klt *k, size_t *at)
{
    int w = -1;
    *at = 0;
    for (size_t s = 0; s + 1 < k->n; s++)
        if (w < 0 || k->inliers[s] < w) w = k->inliers[s], *at = s;
    return w < 0 ? 0 : w;
}
