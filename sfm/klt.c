#include "klt.h"

#include "../core/log.h"
#include "../core/numeric.h"
#include "../core/status.h"
#include "../io/cv.h"

#include <stdlib.h>
#include <string.h>

#define MIN_DIST 8 /* px between corners */
/* Tracked on each image's local contrast (jm_cv_local_contrast) over this many px: through a
 * light switched on or off, raw intensities tracked 0 and 8 corners on dev_pair_switch and
 * dev_bulbs_marble, the local contrast 772 and 1573 */
#define CONTRAST_SIGMA 6.0

void jm_klt_free(jm_klt *k)
{
    free(k->H), free(k->inliers);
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

/* One step a -> b from the n corners pa of a: H (OpenCV's pixel convention) and its inliers (0:
 * the step does not track). */
static int step(const jm_image *a, const jm_image *b, const float *pa, int n, double H[9], int *inliers)
{
    *inliers = 0;
    size_t cap = (size_t)(n ? n : 1);
    float *pb = malloc(sizeof(float) * 6 * cap);
    unsigned char *ok = malloc(cap), *inl = malloc(cap);
    if (!pb || !ok || !inl) {
        free(pb), free(ok), free(inl);
        return jm_nomem("klt");
    }
    float *qa = pb + 2 * cap, *qb = qa + 2 * cap;
    int rc = jm_cv_flow(a, b, pa, n, pb, false, 4, 1.0, ok), m = rc ? 0 : gather(pa, pb, n, ok, qa, qb);
    if (!rc && m >= 8 && !jm_cv_ransac(qa, qb, m, false, 3.0, H, inl)) {
        for (int i = 0; i < n; i++) {
            double u, v;
            jm_homography_apply(H, pa[2 * i], pa[2 * i + 1], &u, &v);
            pb[2 * i] = (float)u, pb[2 * i + 1] = (float)v;
        }
        if (!(rc = jm_cv_flow(a, b, pa, n, pb, true, 1, 0.5, ok))) {
            m = gather(pa, pb, n, ok, qa, qb);
            if (m >= 8 && !jm_cv_ransac(qa, qb, m, false, 1.5, H, inl))
                for (int j = 0; j < m; j++) *inliers += inl[j];
        }
    }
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
    float *pa = malloc(sizeof(float) * 2 * (size_t)max_corners);
    int rc = out->H && out->inliers && pa ? JM_OK : jm_nomem("klt");
    jm_image prev = {0}, cur = {0};
    for (size_t f = 0; f < n && !rc; f++) {
        if ((rc = jm_image_read(paths[f], 1, 0, &cur)) || (rc = jm_cv_local_contrast(&cur, CONTRAST_SIGMA))) break;
        if (f > 0) {
            int nc = 0;
            double Hcv[9];
            if ((rc = jm_cv_corners(&prev, max_corners, MIN_DIST, pa, &nc)) ||
                (rc = step(&prev, &cur, pa, nc, Hcv, &out->inliers[f - 1])))
                break;
            /* COLMAP's pixels are OpenCV's + 0.5: H = T Hcv T^-1 with T a shift by 0.5 */
            double T[9] = {1, 0, 0.5, 0, 1, 0.5, 0, 0, 1}, Ti[9] = {1, 0, -0.5, 0, 1, -0.5, 0, 0, 1}, A[9];
            jm_mat3_mul(Hcv, Ti, A);
            jm_mat3_mul(T, A, out->H + 9 * (f - 1));
            jm_debug("klt: %s -> %s: %d inliers", paths[f - 1], paths[f], out->inliers[f - 1]);
        }
        jm_image_free(&prev);
        prev = cur;
        memset(&cur, 0, sizeof cur);
    }
    jm_image_free(&prev);
    jm_image_free(&cur);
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
