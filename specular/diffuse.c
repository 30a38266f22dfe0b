#include "diffuse.h"

#include "../core/numeric.h"
#include "../core/status.h"
#include "../io/srgb.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define MISSING 0xffff
#define SCALE 65534.0 /* linear [0, 1] stored in 16 bits */
#define GAIN_BLOCKS 6  /* blocks per side of the map for the uniformity of a gain */

void jm_diffuse_free(jm_diffuse_map *m)
{
    if (!m) return;
    free(m->lin), free(m->count), free(m->spread), free(m->gain), free(m->gated), free(m->gain_spread);
    memset(m, 0, sizeof *m);
}

/* The k-th smallest of v[0..n-1] (Hoare's selection; reorders v): v[0..k-1] <= v[k] <= v[k+1..]. */
static float select_k(float *v, size_t n, size_t k)
{
    ptrdiff_t l = 0, r = (ptrdiff_t)n - 1, kk = (ptrdiff_t)k;
    while (l < r) {
        float x = v[kk];
        ptrdiff_t i = l, j = r;
        do {
            while (v[i] < x) i++;
            while (x < v[j]) j--;
            if (i <= j) {
                float t = v[i];
                v[i] = v[j], v[j] = t;
                i++, j--;
            }
        } while (i <= j);
        if (j < kk) l = i;
        if (kk < i) r = j;
    }
    return v[kk];
}

/* The q-quantile of v[0..n-1] (n >= 1; linear between order statistics; reorders v). */
static float quantile(float *v, size_t n, double q)
{
    double pos = q * (double)(n - 1);
    size_t lo = (size_t)pos;
    float a = select_k(v, n, lo);
    if (lo + 1 >= n || pos == (double)lo) return a;
    float b = v[lo + 1];
    for (size_t j = lo + 2; j < n; j++) b = v[j] < b ? v[j] : b;
    return (float)((1 - (pos - (double)lo)) * a + (pos - (double)lo) * b);
}

/* Plane point (s, t) of undistorted pixel (u, v) through Hinv; 0 when it has none. */
static int to_plane(const double Hi[9], double u, double v, double *s, double *t)
{
    double ps, pt;
    if (!(fabs(jm_homography_apply(Hi, u, v, &ps, &pt)) > 1e-12)) return 0;
    *s = ps, *t = pt;
    return 1;
}

/* The cell size (the plane's footprint of a pixel at the image centres, median over the views)
 * and the extent (2nd to 98th percentile of where a 9 x 9 grid of each image meets the plane). */
static int grid_of(const jm_diffuse_view *v, size_t n, int w, int h, size_t max_cells, jm_diffuse_map *m)
{
    double *fp = malloc(sizeof(double) * n), *ss = malloc(sizeof(double) * n * 81), *ts = malloc(sizeof(double) * n * 81);
    int rc = fp && ss && ts ? JM_OK : jm_nomem("diffuse");
    size_t nf = 0, np = 0;
    for (size_t i = 0; i < n && !rc; i++) {
        double Hi[9], s[3], t[3];
        if (jm_mat3_inverse(v[i].H, Hi)) continue;
        if (to_plane(Hi, w / 2.0, h / 2.0, &s[0], &t[0]) && to_plane(Hi, w / 2.0 + 1, h / 2.0, &s[1], &t[1]) &&
            to_plane(Hi, w / 2.0, h / 2.0 + 1, &s[2], &t[2]))
            fp[nf++] = sqrt(fabs((s[1] - s[0]) * (t[2] - t[0]) - (s[2] - s[0]) * (t[1] - t[0])));
        for (int a = 0; a < 9; a++)
            for (int b = 0; b < 9; b++)
                if (to_plane(Hi, w * a / 8.0, h * b / 8.0, &ss[np], &ts[np])) np++;
    }
    if (!rc && (!nf || np < 4)) rc = jm_fail(JM_ERR_GEOMETRY, "diffuse map: no view sees the plane");
    if (!rc) {
        m->cell = jm_median(fp, nf);
        qsort(ss, np, sizeof *ss, jm_cmp_double);
        qsort(ts, np, sizeof *ts, jm_cmp_double);
        double s0 = ss[np / 50], s1 = ss[np - 1 - np / 50], t0 = ts[np / 50], t1 = ts[np - 1 - np / 50];
        double cells = (s1 - s0) * (t1 - t0) / (m->cell * m->cell);
        if (cells > (double)max_cells) m->cell *= sqrt(cells / (double)max_cells);
        if (!(m->cell > 0)) rc = jm_fail(JM_ERR_GEOMETRY, "diffuse map: degenerate footprint");
        m->s0 = s0, m->t0 = t0;
        m->w = (int)ceil((s1 - s0) / m->cell), m->h = (int)ceil((t1 - t0) / m->cell);
        if (m->w < 1) m->w = 1;
        if (m->h < 1) m->h = 1;
    }
    free(fp), free(ss), free(ts);
    return rc;
}

/* View v's whiteness at pixel (x, y). */
static inline unsigned char white_at(const jm_diffuse_view *v, int w, int x, int y)
{
    if (v->white) return v->white[(size_t)y * w + x];
    const unsigned char *p = v->bgr + (size_t)y * v->stride + 3 * (size_t)x, m = p[0] < p[1] ? p[0] : p[1];
    return p[2] < m ? p[2] : m;
}

/* Bilinear linear whiteness of view v at COLMAP-convention (x, y), or -1 outside the image. */
static double sample_lin(const jm_diffuse_view *v, int w, int h, const double *lut, double x, double y)
{
    double px = x - 0.5, py = y - 0.5;
    if (!(px >= 0 && py >= 0 && px <= w - 1 && py <= h - 1)) return -1;
    int x0 = (int)px, y0 = (int)py, x1 = x0 + 1 < w ? x0 + 1 : x0, y1 = y0 + 1 < h ? y0 + 1 : y0;
    double fx = px - x0, fy = py - y0;
    return (1 - fy) * ((1 - fx) * lut[white_at(v, w, x0, y0)] + fx * lut[white_at(v, w, x1, y0)]) +
           fy * ((1 - fx) * lut[white_at(v, w, x0, y1)] + fx * lut[white_at(v, w, x1, y1)]);
}

/* View v's sample of every cell centre it sees into out (MISSING elsewhere; with need, only in the
 * columns a and rows b where need[a] and need[m->w + b]): within the cells its
 * image's corners and edge midpoints map to, when they all meet the plane; along a row of cells
 * the homography's numerators and denominator are linear. */
static void sample_view(const jm_diffuse_view *v, const jm_camera *cam, int w, int h, const double lut[256], const jm_diffuse_map *m,
                        const unsigned char *need, uint16_t *out)
{
    const double *H = v->H;
    for (size_t c = 0; c < (size_t)m->w * m->h; c++) out[c] = MISSING;
    int a0 = 0, b0 = 0, a1 = m->w - 1, b1 = m->h - 1;
    double Hi[9], ps, pt, lo_s = INFINITY, hi_s = -INFINITY, lo_t = INFINITY, hi_t = -INFINITY;
    int all = !jm_mat3_inverse(H, Hi);
    for (int k = 0; k < 9 && all; k++) {
        all = jm_homography_apply(Hi, w * (k % 3) / 2.0, h * (k / 3) / 2.0, &ps, &pt) > 1e-12;
        lo_s = fmin(lo_s, ps), hi_s = fmax(hi_s, ps), lo_t = fmin(lo_t, pt), hi_t = fmax(hi_t, pt);
    }
    if (all) {
        a0 = (int)fmax(0, floor((lo_s - m->s0) / m->cell) - 1), a1 = (int)fmin(m->w - 1, ceil((hi_s - m->s0) / m->cell) + 1);
        b0 = (int)fmax(0, floor((lo_t - m->t0) / m->cell) - 1), b1 = (int)fmin(m->h - 1, ceil((hi_t - m->t0) / m->cell) + 1);
    }
    const double s_a0 = m->s0 + (a0 + 0.5) * m->cell, dX = H[0] * m->cell, dY = H[3] * m->cell, dZ = H[6] * m->cell;
    for (int b = b0; b <= b1; b++) {
        const double t = m->t0 + (b + 0.5) * m->cell;
        double X = H[0] * s_a0 + H[1] * t + H[2], Y = H[3] * s_a0 + H[4] * t + H[5], Z = H[6] * s_a0 + H[7] * t + H[8];
        uint16_t *row = out + (size_t)b * m->w;
        if (need && !need[m->w + b]) continue;
        for (int a = a0; a <= a1; a++, X += dX, Y += dY, Z += dZ) {
            if (!(Z > 0) || (need && !need[a])) continue;
            double x = X / Z, y = Y / Z;
            if (cam) jm_camera_distort_pixel(cam, x, y, &x, &y);
            double val = sample_lin(v, w, h, lut, x, y);
            if (val >= 0) row[a] = (uint16_t)(val * SCALE + 0.5);
        }
    }
}

/* The statistic (and, at step 1, its spread) of every step-th cell of every step-th row over the
 * n views' gain-corrected samples; the other cells get a count of 0. buf: n floats. */
static void cell_statistics(const uint16_t *smp, size_t n, double percentile, int step, const float *inv_gain, float *buf, jm_diffuse_map *m)
{
    const size_t nc = (size_t)m->w * m->h;
    for (int b = 0; b < m->h; b++)
        for (int a = 0; a < m->w; a++) {
            const size_t c = (size_t)b * m->w + a;
            if (step > 1 && (a % step || b % step)) {
                m->count[c] = 0;
                continue;
            }
            size_t k = 0;
            for (size_t i = 0; i < n; i++)
                if (smp[i * nc + c] != MISSING) buf[k++] = smp[i * nc + c] * inv_gain[i];
            m->count[c] = (unsigned short)(k < 65535 ? k : 65535);
            if (!k) {
                m->lin[c] = NAN, m->spread[c] = NAN;
                continue;
            }
            const float val = quantile(buf, k, percentile / 100);
            m->lin[c] = val;
            if (step > 1) continue;
            for (size_t j = 0; j < k; j++) buf[j] = fabsf(buf[j] - val);
            m->spread[c] = val > 0 ? quantile(buf, k, 0.5) / val : INFINITY;
        }
}

/* One view's ratios sample / map over the cells [a0, a1) x [b0, b1), every step-th, seen by at
 * least five views and not black; returns their number. */
static size_t view_ratios(const uint16_t *out, const jm_diffuse_map *m, int a0, int a1, int b0, int b1, int step, float *ratio)
{
    size_t k = 0;
    for (int b = b0; b < b1; b += step)
        for (int a = a0; a < a1; a += step) {
            size_t c = (size_t)b * m->w + a;
            if (out[c] != MISSING && m->count[c] >= 5 && m->lin[c] > 0.01f) ratio[k++] = (float)(out[c] / SCALE / m->lin[c]);
        }
    return k;
}

/* How uniform view i's gain is over the plane: the relative spread of its median ratio in blocks
 * of the map (an exposure change scales every block alike; a light switched on or off changes
 * the blocks near it most); NAN when fewer than 4 blocks hold 50 samples. */
static double gain_spread(const uint16_t *out, const jm_diffuse_map *m, float *ratio)
{
    float med[GAIN_BLOCKS * GAIN_BLOCKS];
    int nb = 0;
    for (int bb = 0; bb < GAIN_BLOCKS; bb++)
        for (int ba = 0; ba < GAIN_BLOCKS; ba++) {
            size_t k = view_ratios(out, m, ba * m->w / GAIN_BLOCKS, (ba + 1) * m->w / GAIN_BLOCKS, bb * m->h / GAIN_BLOCKS,
                                   (bb + 1) * m->h / GAIN_BLOCKS, 2, ratio);
            if (k >= 50) med[nb++] = quantile(ratio, k, 0.5);
        }
    if (nb < 4) return NAN;
    float centre = quantile(med, (size_t)nb, 0.5);
    for (int k = 0; k < nb; k++) med[k] = fabsf(med[k] - centre);
    return centre > 0 ? 1.4826 * quantile(med, (size_t)nb, 0.5) / centre : NAN;
}

int jm_diffuse_view_gain(const jm_diffuse_map *m, const jm_diffuse_view *v, const jm_camera *cam, int w, int h, double *gain, double *spread)
{
    if (cam && jm_camera_is_pinhole(cam)) cam = NULL;
    const size_t nc = (size_t)m->w * m->h;
    uint16_t *smp = malloc(sizeof *smp * (nc ? nc : 1));
    float *ratio = malloc(sizeof *ratio * (nc ? nc : 1));
    unsigned char *need = calloc((size_t)m->w + m->h + 1, 1);
    double lut[256];
    *gain = 1, *spread = NAN;
    if (!smp || !ratio || !need) {
        free(smp), free(ratio), free(need);
        return jm_nomem("diffuse map");
    }
    jm_srgb_to_linear_table(lut);
    /* the cells that the gain and its spread read: every 4th, and every 2nd from each block's first */
    for (int k = 0; k < m->w; k += 4) need[k] = 1;
    for (int k = 0; k < m->h; k += 4) need[m->w + k] = 1;
    for (int bk = 0; bk < GAIN_BLOCKS; bk++) {
        for (int k = bk * m->w / GAIN_BLOCKS; k < (bk + 1) * m->w / GAIN_BLOCKS; k += 2) need[k] = 1;
        for (int k = bk * m->h / GAIN_BLOCKS; k < (bk + 1) * m->h / GAIN_BLOCKS; k += 2) need[m->w + k] = 1;
    }
    sample_view(v, cam, w, h, lut, m, need, smp);
    free(need);
    size_t k = view_ratios(smp, m, 0, m->w, 0, m->h, 4, ratio); /* as the built views' gains: every 4th cell */
    if (k) *gain = quantile(ratio, k, 0.5);
    *spread = gain_spread(smp, m, ratio);
    free(smp), free(ratio);
    return JM_OK;
}

int jm_diffuse_build(const jm_diffuse_view *v, size_t n, const jm_camera *cam, int w, int h, double percentile, size_t max_cells,
                     jm_diffuse_map *m)
{
    memset(m, 0, sizeof *m);
    if (cam && jm_camera_is_pinhole(cam)) cam = NULL;
    int rc = n ? grid_of(v, n, w, h, max_cells ? max_cells : 1, m) : jm_fail(JM_ERR_GEOMETRY, "diffuse map: no registered view");
    if (rc) return rc;
    const size_t nc = (size_t)m->w * m->h;
    uint16_t *smp = malloc(sizeof *smp * nc * n);
    float *buf = malloc(sizeof *buf * (n + 1)), *ratio = malloc(sizeof *ratio * nc), *inv_gain = malloc(sizeof *inv_gain * n);
    double lut[256];
    m->lin = malloc(sizeof *m->lin * nc), m->count = calloc(nc, sizeof *m->count), m->spread = malloc(sizeof *m->spread * nc);
    m->gain = malloc(sizeof *m->gain * n), m->gain_spread = malloc(sizeof *m->gain_spread * n), m->nframes = n;
    if (!smp || !buf || !ratio || !inv_gain || !m->lin || !m->count || !m->spread || !m->gain || !m->gain_spread) rc = jm_nomem("diffuse map");
    jm_srgb_to_linear_table(lut);
    for (size_t i = 0; i < n && !rc; i++) sample_view(&v[i], cam, w, h, lut, m, NULL, smp + i * nc), m->gain[i] = 1;
    /* the statistic over the gain-corrected samples, then each view's gain against it (the median
     * ratio, from every 4th cell of every 4th row), three times; gains keep a median of 1 */
    for (int round = 0; round < 3 && !rc; round++) {
        const int step = round < 2 ? 4 : 1;
        for (size_t i = 0; i < n; i++) inv_gain[i] = (float)(1 / (SCALE * m->gain[i]));
        cell_statistics(smp, n, percentile, step, inv_gain, buf, m);
        if (round == 2) break;
        for (size_t i = 0; i < n; i++) {
            size_t k = view_ratios(smp + i * nc, m, 0, m->w, 0, m->h, step, ratio);
            if (k) m->gain[i] = quantile(ratio, k, 0.5); /* the samples already carry the view's gain */
        }
        for (size_t i = 0; i < n; i++) buf[i] = (float)m->gain[i];
        double med = quantile(buf, n, 0.5);
        for (size_t i = 0; i < n && med > 0; i++) m->gain[i] /= med;
    }
    for (size_t i = 0; i < n && !rc; i++) m->gain_spread[i] = gain_spread(smp + i * nc, m, ratio);
    free(ratio), free(smp), free(buf), free(inv_gain);
    if (rc) jm_diffuse_free(m);
    return rc;
}

double jm_diffuse_exposure(const jm_diffuse_map *m, size_t i, double max_spread)
{
    if (i >= m->nframes || !m->gain_spread || !isfinite(m->gain[i]) || !(m->gain[i] > 0)) return 1;
    return m->gain_spread[i] <= max_spread ? m->gain[i] : 1;
}

int jm_diffuse_gate(jm_diffuse_map *m, int min_views, double max_spread)
{
    const size_t nc = (size_t)m->w * m->h;
    free(m->gated);
    if (!(m->gated = malloc(sizeof *m->gated * (nc ? nc : 1)))) return jm_nomem("diffuse map");
    for (size_t c = 0; c < nc; c++) m->gated[c] = m->count[c] >= min_views && m->spread[c] <= max_spread ? m->lin[c] : NAN;
    return JM_OK;
}

/* The gated map at cell coordinates (a, b) (cell centres at integers), bilinear; NAN outside or
 * where a cell involved is not trusted. */
static inline float gated_at(const jm_diffuse_map *m, double a, double b)
{
    if (!(a >= 0 && b >= 0 && a <= m->w - 1 && b <= m->h - 1)) return NAN;
    int a0 = (int)a, b0 = (int)b;
    int da = a0 + 1 < m->w, db = b0 + 1 < m->h;
    float fa = (float)(a - a0), fb = (float)(b - b0);
    const float *p = m->gated + (size_t)b0 * m->w + a0, *q = db ? p + m->w : p;
    return (1 - fb) * ((1 - fa) * p[0] + fa * p[da]) + fb * ((1 - fa) * q[0] + fa * q[da]);
}

double jm_diffuse_at(const jm_diffuse_map *m, double s, double t)
{
    return m->gated ? gated_at(m, (s - m->s0) / m->cell - 0.5, (t - m->t0) / m->cell - 0.5) : NAN;
}

void jm_diffuse_render(const jm_diffuse_map *m, const double H[9], double gain, const float *undist, int w, int h, float *out)
{
    double Hi[9];
    if (!m->gated || jm_mat3_inverse(H, Hi)) {
        for (size_t p = 0; p < (size_t)w * h; p++) out[p] = NAN;
        return;
    }
    /* plane point -> cell coordinates folded into the inverse homography */
    const double ic = 1 / m->cell;
    double G[9];
    for (int k = 0; k < 3; k++) {
        G[k] = (Hi[k] - m->s0 * Hi[6 + k]) * ic - 0.5 * Hi[6 + k];
        G[3 + k] = (Hi[3 + k] - m->t0 * Hi[6 + k]) * ic - 0.5 * Hi[6 + k];
        G[6 + k] = Hi[6 + k];
    }
    const float g = (float)gain;
    typedef double pair __attribute__((vector_size(16))); /* both cell coordinates in one division, as exact as two */
    for (int y = 0; y < h; y++) {
        float *o = out + (size_t)y * w;
        const float *uv = undist ? undist + 2 * (size_t)y * w : NULL;
        for (int x = 0; x < w; x++) {
            double u = uv ? uv[2 * x] : x + 0.5, v = uv ? uv[2 * x + 1] : y + 0.5;
            double Z = G[6] * u + G[7] * v + G[8];
            const pair ab = (pair){G[0] * u + G[1] * v + G[2], G[3] * u + G[4] * v + G[5]} / (pair){Z, Z};
            o[x] = fabs(Z) > 1e-12 ? g * gated_at(m, ab[0], ab[1]) : NAN;
        }
    }
}
