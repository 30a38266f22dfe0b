#include "check.h"

#include "../core/numeric.h"
#include "../core/status.h"
#include "../io/cv.h"

#include <lapacke.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Transfer error of x (undistorted pixel) through H against y. */
static double transfer(const double H[9], const double x[2], const double y[2])
{
    double u, v;
    if (!(fabs(jm_homography_apply(H, x[0], x[1], &u, &v)) > 1e-12)) return INFINITY;
    return hypot(u - y[0], v - y[1]);
}

/* The image's camera and plane homography (plane frame -> undistorted pixels), or 0. */
static int image_h(const jm_colmap_model *m, const char *name, const jm_plane *pl, const jm_camera **cam, double H[9])
{
    const jm_colmap_image *im = jm_colmap_image_by_name(m, name);
    if (!im || !(*cam = jm_colmap_camera_by_id(m, im->camera_id))) return 0;
    double K[9], R[9];
    jm_camera_K(*cam, K);
    jm_quat_to_R(im->q, R);
    jm_plane_homography(pl, K, R, im->t, H);
    return 1;
}

int jm_plane_agreement_measure(const jm_colmap_db *db, const jm_colmap_model *m, const jm_plane *pl, double tol_px,
                               jm_plane_agreement *out)
{
    memset(out, 0, sizeof *out);
    const size_t np = db->npairs ? db->npairs : 1;
    size_t maxn = 1;
    for (size_t p = 0; p < db->npairs; p++) maxn = db->pairs[p].n > maxn ? db->pairs[p].n : maxn;
    double *frac = malloc(2 * np * sizeof(double)), *own = frac ? frac + np : NULL;
    float *pa = malloc(4 * maxn * sizeof(float)), *pb = pa ? pa + 2 * maxn : NULL;
    unsigned char *inl = malloc(maxn);
    if (!frac || !pa || !inl) {
        free(frac), free(pa), free(inl);
        return jm_nomem("check");
    }
    for (size_t p = 0; p < db->npairs; p++) {
        const jm_db_pair *pr = &db->pairs[p];
        const jm_db_image *ia = jm_colmap_db_image(db, pr->a), *ib = jm_colmap_db_image(db, pr->b);
        const jm_camera *ca, *cb;
        double Ha[9], Hb[9], Hai[9], Hbi[9], Hab[9], Hba[9];
        if (!ia || !ib || !image_h(m, ia->name, pl, &ca, Ha) || !image_h(m, ib->name, pl, &cb, Hb) || jm_mat3_inverse(Ha, Hai) ||
            jm_mat3_inverse(Hb, Hbi))
            continue;
        jm_mat3_mul(Hb, Hai, Hab);
        jm_mat3_mul(Ha, Hbi, Hba);
        size_t agree = 0, n = 0;
        for (size_t k = 0; k < pr->n; k++) {
            uint32_t i = pr->idx[2 * k], j = pr->idx[2 * k + 1];
            if (i >= ia->nkp || j >= ib->nkp) continue;
            double x[2], y[2];
            jm_camera_undistort_pixel(ca, ia->xy[2 * i], ia->xy[2 * i + 1], &x[0], &x[1]);
            jm_camera_undistort_pixel(cb, ib->xy[2 * j], ib->xy[2 * j + 1], &y[0], &y[1]);
            pa[2 * n] = (float)x[0], pa[2 * n + 1] = (float)x[1], pb[2 * n] = (float)y[0], pb[2 * n + 1] = (float)y[1];
            n++;
            if (fmax(transfer(Hab, x, y), transfer(Hba, y, x)) < tol_px) agree++;
        }
        if (!n) continue;
        double H[9];
        size_t fit = 0;
        if (n >= 8 && !jm_cv_ransac(pa, pb, (int)n, false, tol_px, H, inl))
            for (size_t q = 0; q < n; q++) fit += inl[q];
        jm_clear_error();
        own[out->pairs] = (double)(fit > agree ? fit : agree) / (double)n;
        frac[out->pairs++] = (double)agree / (double)n;
        out->matches += n, out->agree += agree;
    }
    out->pair_median = out->pairs ? jm_median(frac, out->pairs) : 0;
    out->own_median = out->pairs ? jm_median(own, out->pairs) : 0;
    free(pa), free(inl);
    out->fraction = out->matches ? (double)out->agree / (double)out->matches : 0;
    free(frac);
    return JM_OK;
}

#define MAX_REFS_PAIRS 12

/* A reference image and the homographies (undistorted pixels) to its pairs. */
typedef struct {
    unsigned id;
    int n;
    double H[MAX_REFS_PAIRS][9];
} ref_t;

/* Spread of the references' middle singular vectors out of a plane, for focal f. */
static double focal_cost(const ref_t *r, size_t nr, double f, double cx, double cy)
{
    double K[9] = {f, 0, cx, 0, f, cy, 0, 0, 1}, Ki[9] = {1 / f, 0, -cx / f, 0, 1 / f, -cy / f, 0, 0, 1}, cost = 0;
    for (size_t k = 0; k < nr; k++) {
        double V[MAX_REFS_PAIRS * 3], wsum = 0;
        for (int j = 0; j < r[k].n; j++) {
            double A[9], Hn[9], S[3], U[9], Vt[9], sup[2];
            jm_mat3_mul(r[k].H[j], K, A);
            jm_mat3_mul(Ki, A, Hn);
            if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', 3, 3, Hn, 3, S, U, 3, Vt, 3, sup)) return INFINITY;
            /* v2 is only as well defined as the middle singular value is apart from the others
             * (a pair with little translation has all three near 1) */
            double w = fmin(S[0] - S[1], S[1] - S[2]) / S[1];
            for (int c = 0; c < 3; c++) V[3 * j + c] = w * Vt[3 + c];
            wsum += w * w;
        }
        double S[3], U[1], Vt[1], sup[2];
        if (LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'N', r[k].n, 3, V, 3, S, U, 1, Vt, 1, sup)) return INFINITY;
        /* out of the plane, relative to the spread within it (a stack of nearly parallel vectors,
         * as very short focal lengths give, is no evidence of coplanarity) */
        if (wsum > 0 && S[1] > 0) cost += (S[2] / S[1]) * (S[2] / S[1]);
    }
    return cost;
}

/* The focal minimising the references' cost: a log-spaced scan from f0 / 4 to 4 f0, then a
 * golden-section refinement around the best sample; 0 when the best sample is an end of the scan
 * (no minimum inside it: pairs that barely constrain the focal, e.g. views that nearly turn about
 * the plane's normal, pinned every estimate at 4 f0 with no spread, which "confirmed" it). */
static double focal_search(const ref_t *r, size_t nr, double f0, double cx, double cy)
{
    double lo = log(0.25 * f0), hi = log(4 * f0), best = lo, bc = INFINITY;
    int at = 0;
    for (int s = 0; s <= 80; s++) {
        double lf = lo + (hi - lo) * s / 80, c = focal_cost(r, nr, exp(lf), cx, cy);
        if (c < bc) bc = c, best = lf, at = s;
    }
    if (at == 0 || at == 80) return 0;
    double a = best - (hi - lo) / 80, b = best + (hi - lo) / 80, g = 0.5 * (sqrt(5) - 1);
    for (int it = 0; it < 40; it++) {
        double x1 = b - g * (b - a), x2 = a + g * (b - a);
        if (focal_cost(r, nr, exp(x1), cx, cy) < focal_cost(r, nr, exp(x2), cx, cy)) b = x2;
        else a = x1;
    }
    return exp(0.5 * (a + b));
}

int jm_focal_from_homographies(const jm_colmap_db *db, const jm_colmap_model *m, double *f, double *se, size_t *refs)
{
    *f = 0, *se = 0, *refs = 0;
    const jm_camera *cam = m->ncameras ? &m->cameras[0] : NULL;
    if (!cam) return JM_OK;
    double K0[9];
    jm_camera_K(cam, K0);
    ref_t *r = calloc(db->nimages ? db->nimages : 1, sizeof *r);
    size_t nr = 0, maxn = 1;
    for (size_t p = 0; p < db->npairs; p++) maxn = db->pairs[p].n > maxn ? db->pairs[p].n : maxn;
    float *pa = malloc(4 * maxn * sizeof(float)), *pb = pa ? pa + 2 * maxn : NULL;
    unsigned char *inl = malloc(maxn);
    int rc = r && pa && inl ? JM_OK : jm_nomem("check");
    for (size_t p = 0; p < db->npairs && !rc; p++) {
        const jm_db_pair *pr = &db->pairs[p];
        const jm_db_image *ia = jm_colmap_db_image(db, pr->a), *ib = jm_colmap_db_image(db, pr->b);
        if (!ia || !ib || pr->n < 50) continue;
        size_t k;
        for (k = 0; k < nr && r[k].id != pr->a; k++) {}
        if (k == nr) r[nr++].id = pr->a;
        if (r[k].n >= MAX_REFS_PAIRS) continue;
        int n = 0;
        for (size_t q = 0; q < pr->n; q++) {
            uint32_t i = pr->idx[2 * q], j = pr->idx[2 * q + 1];
            if (i >= ia->nkp || j >= ib->nkp) continue;
            double x, y;
            jm_camera_undistort_pixel(cam, ia->xy[2 * i], ia->xy[2 * i + 1], &x, &y);
            pa[2 * n] = (float)x, pa[2 * n + 1] = (float)y;
            jm_camera_undistort_pixel(cam, ib->xy[2 * j], ib->xy[2 * j + 1], &x, &y);
            pb[2 * n] = (float)x, pb[2 * n + 1] = (float)y;
            n++;
        }
        double H[9];
        if (jm_cv_ransac(pa, pb, n, false, 2.0, H, inl)) {
            jm_clear_error();
            continue;
        }
        int good = 0;
        for (int q = 0; q < n; q++) good += inl[q];
        if (good < 0.7 * n) continue; /* the plane does not dominate the pair */
        memcpy(r[k].H[r[k].n++], H, sizeof H);
    }
    size_t use = 0;
    for (size_t k = 0; k < nr; k++)
        if (r[k].n >= 3) r[use++] = r[k];
    double *fk = !rc && use >= 3 ? malloc(2 * use * sizeof(double)) : NULL;
    if (!rc && use >= 3 && !fk) rc = jm_nomem("check");
    if (fk) {
        /* one estimate per reference image, then their median: a few references with a poorly
         * conditioned set of pairs do not drag it; their spread says how far to trust it */
        size_t got = 0;
        for (size_t k = 0; k < use; k++)
            if ((fk[got] = focal_search(&r[k], 1, K0[0], K0[2], K0[5])) > 0) got++;
        if (got >= 3) {
            *f = jm_median(fk, got), *refs = got;
            for (size_t k = 0; k < got; k++) fk[use + k] = fabs(fk[k] - *f);
            *se = 1.2533 * 1.4826 * jm_median(fk + use, got) / sqrt((double)got);
        }
        free(fk);
    }
    free(r), free(pa), free(inl);
    return rc;
}

int jm_focal_disagrees(double f, double fh, double se, double tol)
{
    if (!(fh > 0)) return 0;
    return tol <= 0 || (fabs(f / fh - 1) > tol && fabs(f - fh) > 3 * se);
}

int jm_focal_confirms(double fh, double se, double tol) { return fh > 0 && se <= tol * fh; }
