#include "viewcheck.h"

#include "../core/numeric.h"
#include "../core/status.h"
#include "../io/cv.h"
#include "../io/fs.h"
#include "camera.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MIN_OVERLAP 0.3
#define AGREE_PX 3.0

/* One image, blurred and averaged down (jm_cv_blur_down), and what carries the plane into it. */
typedef struct {
    const jm_colmap_image *im;
    const jm_camera *cam;
    double H[9], C[3]; /* plane frame -> undistorted pixels; the camera centre */
    float *px;         /* NULL until read */
} view_t;

/* The k-th smallest of v[0..n-1] (reordered). */
static float select_k(float *v, size_t n, size_t k)
{
    size_t lo = 0, hi = n - 1;
    while (lo < hi) {
        float p = v[(lo + hi) / 2];
        size_t i = lo, j = hi;
        while (i <= j) {
            while (v[i] < p) i++;
            while (v[j] > p) j--;
            if (i <= j) {
                float t = v[i];
                v[i] = v[j], v[j] = t;
                i++;
                if (j == 0) break;
                j--;
            }
        }
        if (k <= j) hi = j;
        else if (k >= i) lo = i;
        else return v[k];
    }
    return v[k];
}

static int read_view(const char *dir, view_t *v, double sigma, int d, int *w, int *h)
{
    if (v->px) return JM_OK;
    char path[4200];
    jm_image g;
    int rc = jm_path_join(path, sizeof path, dir, v->im->name);
    if (!rc) rc = jm_image_read(path, 1, 0, &g);
    if (rc) return rc;
    if (g.width != (int)v->cam->width || g.height != (int)v->cam->height)
        rc = jm_fail(JM_ERR_INPUT, "%s: %dx%d, its camera %lldx%lld", path, g.width, g.height, v->cam->width, v->cam->height);
    if (!rc) rc = jm_cv_blur_down(&g, sigma, d, &v->px, w, h);
    jm_image_free(&g);
    return rc;
}

/* b's blurred image carried onto a's coarse pixels by the model's plane homography (NAN where it
 * falls outside b). */
static void carry(const view_t *a, const view_t *b, int w, int h, int d, float *out)
{
    double Hai[9], Hab[9];
    if (jm_mat3_inverse(a->H, Hai)) {
        for (size_t p = 0; p < (size_t)w * h; p++) out[p] = NAN;
        return;
    }
    jm_mat3_mul(b->H, Hai, Hab);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double u, v, ub, vb, X, Y;
            jm_camera_undistort_pixel(a->cam, (x + 0.5) * d, (y + 0.5) * d, &u, &v);
            float val = NAN;
            if (jm_homography_apply(Hab, u, v, &ub, &vb) > 0) {
                jm_camera_distort_pixel(b->cam, ub, vb, &X, &Y);
                double cx = X / d - 0.5, cy = Y / d - 0.5;
                int i = (int)floor(cx), j = (int)floor(cy);
                if (i >= 0 && j >= 0 && i + 1 < w && j + 1 < h) {
                    double fx = cx - i, fy = cy - j;
                    const float *q = b->px + (size_t)j * w + i;
                    val = (float)((1 - fy) * ((1 - fx) * q[0] + fx * q[1]) + fy * ((1 - fx) * q[w] + fx * q[w + 1]));
                }
            }
            out[(size_t)y * w + x] = val;
        }
}

/* The median |A(p) - B(p + (dx, dy))| over the pixels where both are defined, or NAN when fewer
 * than MIN_OVERLAP of them are; every step-th pixel each way; tmp has room for w h floats. */
static double mad_at(const float *A, const float *B, int w, int h, int dx, int dy, int step, float *tmp)
{
    size_t n = 0;
    for (int y = dy < 0 ? -dy : 0; y < h && y + dy < h; y += step)
        for (int x = dx < 0 ? -dx : 0; x < w && x + dx < w; x += step) {
            float d = fabsf(A[(size_t)y * w + x] - B[(size_t)(y + dy) * w + x + dx]);
            if (!isnan(d)) tmp[n++] = d;
        }
    if ((double)n * step * step < MIN_OVERLAP * w * h) return NAN;
    return select_k(tmp, n, n / 2);
}

/* Pair (a, b)'s best translation over +-R coarse pixels; *measured = 0 when they overlap too little. */
static void measure_pair(const view_t *a, const view_t *b, int w, int h, int d, int R, double sigma, float *carried, float *tmp, jm_view_pair *out,
                         int *measured)
{
    memset(out, 0, sizeof *out);
    snprintf(out->a, sizeof out->a, "%s", a->im->name);
    snprintf(out->b, sizeof out->b, "%s", b->im->name);
    carry(a, b, w, h, d, carried);
    out->mad0 = mad_at(a->px, carried, w, h, 0, 0, 1, tmp);
    *measured = !isnan(out->mad0);
    if (!*measured) return;
    /* the search on every other pixel and every other offset (the blur is three coarse pixels
     * wide), then the best offset's neighbours, then the best on every pixel */
    int bx = 0, by = 0;
    double best = mad_at(a->px, carried, w, h, 0, 0, 2, tmp);
    for (int dy = -R; dy <= R; dy += 2)
        for (int dx = -R; dx <= R; dx += 2) {
            double m = dx || dy ? mad_at(a->px, carried, w, h, dx, dy, 2, tmp) : NAN;
            if (m < best) best = m, bx = dx, by = dy;
        }
    const int cx = bx, cy = by;
    for (int dy = cy - 1; dy <= cy + 1; dy++)
        for (int dx = cx - 1; dx <= cx + 1; dx++) {
            double m = (dx || dy) && (dx != cx || dy != cy) ? mad_at(a->px, carried, w, h, dx, dy, 2, tmp) : NAN;
            if (m < best) best = m, bx = dx, by = dy;
        }
    best = bx || by ? mad_at(a->px, carried, w, h, bx, by, 1, tmp) : out->mad0;
    if (!(best < out->mad0)) best = out->mad0, bx = by = 0;
    out->mad = best;
    out->offset_px[0] = bx * d, out->offset_px[1] = by * d;
    /* and over most of the image, not only in the median: the broad glossy tails of a large
     * highlight change the plane's shading from view to view, which a translation may follow
     * better in a part of the image (on dev captures' true poses, up to 42 % of it); and further
     * than half the blur, the precision of blurred content (a glossy shading's drift moved the
     * best translation of a true pair by 7 px at a 16 px blur) */
    long better = 0, both = 0;
    for (int y = by < 0 ? -by : 0; y < h && y + by < h; y++)
        for (int x = bx < 0 ? -bx : 0; x < w && x + bx < w; x++) {
            float b0 = carried[(size_t)y * w + x], b1 = carried[(size_t)(y + by) * w + x + bx], av = a->px[(size_t)y * w + x];
            if (isnan(b0) || isnan(b1) || isnan(av)) continue;
            both++, better += fabsf(av - b1) < fabsf(av - b0);
        }
    out->better_share = both ? (double)better / (double)both : 0;
    out->disagrees = hypot(bx, by) * d > fmax(AGREE_PX, sigma / 2) && best < JM_VIEW_BETTER * out->mad0 && out->better_share > 0.5;
}

static int add_pair(size_t *pair, size_t *np, size_t i, size_t j)
{
    size_t a = i < j ? i : j, b = i < j ? j : i;
    for (size_t k = 0; k < *np; k++)
        if (pair[2 * k] == a && pair[2 * k + 1] == b) return 0;
    pair[2 * *np] = a, pair[2 * *np + 1] = b, (*np)++;
    return 1;
}

static int cmp_view_name(const void *x, const void *y) { return strcmp(((const view_t *)x)->im->name, ((const view_t *)y)->im->name); }

/* The pairs to compare, each once (pair[2k], pair[2k + 1]): each image (in name order, v sorted)
 * with the next, and with the nearest by camera centre. A slipped model puts the frames either
 * side of the slip apart (by a period), so the nearest alone may never span it; an unordered
 * folder's neighbours by name may not overlap, and are then not measured. Images further apart
 * are not compared: the plane's glossy shading, the boxes' parallax and the highlights change
 * more with the baseline, and on one rendered brick floor pairs two frames apart lined up better
 * 10-15 px away from the true poses. */
static size_t choose_pairs(const view_t *v, size_t n, size_t *pair)
{
    size_t np = 0;
    for (size_t i = 0; i < n; i++) {
        if (i + 1 < n) add_pair(pair, &np, i, i + 1);
        size_t best = n;
        double bd = INFINITY;
        for (size_t j = 0; j < n; j++) {
            double dd = j == i ? INFINITY : hypot(hypot(v[i].C[0] - v[j].C[0], v[i].C[1] - v[j].C[1]), v[i].C[2] - v[j].C[2]);
            if (dd < bd) bd = dd, best = j;
        }
        if (best < n) add_pair(pair, &np, i, best);
    }
    return np;
}

int jm_view_check_run(const jm_colmap_model *m, const jm_plane *pl, const char *image_dir, jm_view_check *out)
{
    memset(out, 0, sizeof *out);
    const size_t n = m->nimages;
    view_t *v = calloc(n ? n : 1, sizeof *v);
    size_t *pair = malloc(2 * 2 * (n ? n : 1) * sizeof *pair);
    int rc = v && pair ? JM_OK : jm_nomem("view check");
    size_t nv = 0;
    for (size_t i = 0; i < n && !rc; i++) {
        view_t *x = &v[nv];
        x->im = &m->images[i];
        if (!(x->cam = jm_colmap_camera_by_id(m, x->im->camera_id))) continue;
        double K[9], R[9];
        jm_camera_K(x->cam, K);
        jm_quat_to_R(x->im->q, R);
        jm_plane_homography(pl, K, R, x->im->t, x->H);
        jm_colmap_image_center(x->im, x->C);
        nv++;
    }
    float *carried = NULL, *tmp = NULL;
    if (!rc) qsort(v, nv, sizeof *v, cmp_view_name);
    const size_t np = rc ? 0 : choose_pairs(v, nv, pair);
    unsigned char *bad = calloc(np ? np : 1, 1), *measured_any = calloc(np ? np : 1, 1);
    if (!rc && (!bad || !measured_any)) rc = jm_nomem("view check");
    double worst = INFINITY;
    if (!rc && nv >= 2) {
        const jm_camera *c0 = v[0].cam;
        const double sigma = out->sigma_px = JM_VIEW_SIGMA * hypot((double)c0->width, (double)c0->height);
        const int d = (int)fmax(1, round(sigma / 3)), R = (int)ceil(JM_VIEW_RANGE * sigma / d);
        int w = 0, h = 0;
        for (size_t k = 0; k < np && !rc; k++) {
            view_t *a = &v[pair[2 * k]], *b = &v[pair[2 * k + 1]];
            if (a->cam->width != c0->width || b->cam->width != c0->width || a->cam->height != c0->height || b->cam->height != c0->height)
                continue; /* one coarse grid for every image: cameras of another size are not compared */
            if ((rc = read_view(image_dir, a, sigma, d, &w, &h)) || (rc = read_view(image_dir, b, sigma, d, &w, &h))) break;
            if (!carried && (!(carried = malloc(sizeof *carried * (size_t)w * h)) || !(tmp = malloc(sizeof *tmp * (size_t)w * h)))) {
                rc = jm_nomem("view check");
                break;
            }
            jm_view_pair r;
            int measured;
            measure_pair(a, b, w, h, d, R, sigma, carried, tmp, &r, &measured);
            if (!measured) continue;
            measured_any[k] = 1;
            bad[k] = (unsigned char)r.disagrees;
            double ratio = (r.mad + 1e-9) / (r.mad0 + 1e-9);
            if (ratio < worst) worst = ratio, out->worst = r;
        }
    }
    for (size_t k = 0; k < np && !rc; k++) out->pairs += measured_any[k], out->disagree += bad[k];
    free(bad), free(measured_any);
    for (size_t i = 0; v && i < nv; i++) free(v[i].px);
    free(v), free(pair), free(carried), free(tmp);
    return rc;
}
