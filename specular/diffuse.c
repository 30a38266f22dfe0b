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

void jm_diffuse_free(jm_diffuse_map *m)
{
    if (!m) return;
    free(m->lin), free(m->count), free(m->spread), free(m->gain);
    memset(m, 0, sizeof *m);
}

/* Ascending; insertion sort (a plane point's views are a few dozen), qsort beyond. */
static void sort_small(double *v, size_t n)
{
    if (n > 64) {
        qsort(v, n, sizeof *v, jm_cmp_double);
        return;
    }
    for (size_t i = 1; i < n; i++) {
        double x = v[i];
        size_t j = i;
        for (; j > 0 && v[j - 1] > x; j--) v[j] = v[j - 1];
        v[j] = x;
    }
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

/* Bilinear linear whiteness at COLMAP-convention (x, y), or -1 outside the image. */
static double sample_lin(const unsigned char *white, int w, int h, const double *lut, double x, double y)
{
    double px = x - 0.5, py = y - 0.5;
    if (!(px >= 0 && py >= 0 && px <= w - 1 && py <= h - 1)) return -1;
    int x0 = (int)px, y0 = (int)py, x1 = x0 + 1 < w ? x0 + 1 : x0, y1 = y0 + 1 < h ? y0 + 1 : y0;
    double fx = px - x0, fy = py - y0;
    const unsigned char *r0 = white + (size_t)y0 * w, *r1 = white + (size_t)y1 * w;
    return (1 - fy) * ((1 - fx) * lut[r0[x0]] + fx * lut[r0[x1]]) + fy * ((1 - fx) * lut[r1[x0]] + fx * lut[r1[x1]]);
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
    double *buf = malloc(sizeof *buf * (n + 1)), lut[256];
    m->lin = malloc(sizeof *m->lin * nc), m->count = calloc(nc, sizeof *m->count), m->spread = malloc(sizeof *m->spread * nc);
    m->gain = malloc(sizeof *m->gain * n), m->nframes = n;
    if (!smp || !buf || !m->lin || !m->count || !m->spread || !m->gain) rc = jm_nomem("diffuse map");
    jm_srgb_to_linear_table(lut);
    /* every view's sample of every cell centre it sees (within the cells its image's corners and
     * edge midpoints map to, when they all meet the plane) */
    for (size_t i = 0; i < n && !rc; i++) {
        const double *H = v[i].H;
        uint16_t *out = smp + i * nc;
        m->gain[i] = 1;
        for (size_t c = 0; c < nc; c++) out[c] = MISSING;
        int a0 = 0, b0 = 0, a1 = m->w - 1, b1 = m->h - 1;
        double Hi[9], ps, pt, lo_s = INFINITY, hi_s = -INFINITY, lo_t = INFINITY, hi_t = -INFINITY;
        int all = !jm_mat3_inverse(H, Hi);
        for (int k = 0; k < 9 && all; k++) {
            double u = w * (k % 3) / 2.0, vv = h * (k / 3) / 2.0;
            all = jm_homography_apply(Hi, u, vv, &ps, &pt) > 1e-12;
            lo_s = fmin(lo_s, ps), hi_s = fmax(hi_s, ps), lo_t = fmin(lo_t, pt), hi_t = fmax(hi_t, pt);
        }
        if (all) {
            a0 = (int)fmax(0, floor((lo_s - m->s0) / m->cell) - 1), a1 = (int)fmin(m->w - 1, ceil((hi_s - m->s0) / m->cell) + 1);
            b0 = (int)fmax(0, floor((lo_t - m->t0) / m->cell) - 1), b1 = (int)fmin(m->h - 1, ceil((hi_t - m->t0) / m->cell) + 1);
        }
        for (int b = b0; b <= b1; b++)
            for (int a = a0; a <= a1; a++) {
                double x, y, val = -1;
                if (jm_homography_apply(H, m->s0 + (a + 0.5) * m->cell, m->t0 + (b + 0.5) * m->cell, &x, &y) > 0) {
                    if (cam) jm_camera_distort_pixel(cam, x, y, &x, &y);
                    val = sample_lin(v[i].white, w, h, lut, x, y);
                }
                out[(size_t)b * m->w + a] = val < 0 ? MISSING : (uint16_t)(val * SCALE + 0.5);
            }
    }
    /* the statistic over the gain-corrected samples, then each view's gain against it (the median
     * ratio over the cells seen by at least five views), three times; gains keep a median of 1 */
    double *ratio = rc ? NULL : malloc(sizeof *ratio * nc);
    if (!rc && !ratio) rc = jm_nomem("diffuse map");
    for (int round = 0; round < 3 && !rc; round++) {
        const int step = round < 2 ? 4 : 1; /* the gains from every 4th cell of every 4th row */
        for (size_t c = 0; c < nc; c++) {
            if (step > 1 && ((c % (size_t)m->w) % step || (c / (size_t)m->w) % step)) {
                m->count[c] = 0;
                continue;
            }
            size_t k = 0;
            for (size_t i = 0; i < n; i++)
                if (smp[i * nc + c] != MISSING) buf[k++] = smp[i * nc + c] / SCALE / m->gain[i];
            m->count[c] = (unsigned short)(k < 65535 ? k : 65535);
            if (!k) {
                m->lin[c] = NAN, m->spread[c] = NAN;
                continue;
            }
            sort_small(buf, k);
            double pos = percentile / 100 * (double)(k - 1), f = pos - floor(pos);
            size_t lo = (size_t)floor(pos), hi = lo + 1 < k ? lo + 1 : lo;
            double val = (1 - f) * buf[lo] + f * buf[hi];
            m->lin[c] = (float)val;
            if (step > 1) continue;
            for (size_t j = 0; j < k; j++) buf[j] = fabs(buf[j] - val);
            sort_small(buf, k);
            m->spread[c] = (float)(val > 0 ? (k % 2 ? buf[k / 2] : 0.5 * (buf[k / 2 - 1] + buf[k / 2])) / val : INFINITY);
        }
        if (round == 2) break;
        for (size_t i = 0; i < n; i++) {
            size_t k = 0;
            for (int b = 0; b < m->h; b += step)
                for (int a = 0; a < m->w; a += step) {
                    size_t c = (size_t)b * m->w + a;
                    if (smp[i * nc + c] != MISSING && m->count[c] >= 5 && m->lin[c] > 0.01) ratio[k++] = smp[i * nc + c] / SCALE / m->lin[c];
                }
            if (k) m->gain[i] = jm_median(ratio, k); /* the samples already carry the view's gain */
        }
        for (size_t i = 0; i < n; i++) buf[i] = m->gain[i];
        double med = jm_median(buf, n);
        for (size_t i = 0; i < n && med > 0; i++) m->gain[i] /= med;
    }
    free(ratio), free(smp), free(buf);
    if (rc) jm_diffuse_free(m);
    return rc;
}

double jm_diffuse_at(const jm_diffuse_map *m, double s, double t, int min_views, double max_spread)
{
    double a = (s - m->s0) / m->cell - 0.5, b = (t - m->t0) / m->cell - 0.5;
    if (!(a >= 0 && b >= 0 && a <= m->w - 1 && b <= m->h - 1)) return NAN;
    int a0 = (int)a, b0 = (int)b, a1 = a0 + 1 < m->w ? a0 + 1 : a0, b1 = b0 + 1 < m->h ? b0 + 1 : b0;
    double fa = a - a0, fb = b - b0, acc = 0;
    const int ca[4] = {a0, a1, a0, a1}, cb[4] = {b0, b0, b1, b1};
    const double wt[4] = {(1 - fa) * (1 - fb), fa * (1 - fb), (1 - fa) * fb, fa * fb};
    for (int k = 0; k < 4; k++) {
        size_t c = (size_t)cb[k] * m->w + ca[k];
        if (!(m->count[c] >= min_views && m->spread[c] <= max_spread)) return NAN;
        acc += wt[k] * m->lin[c];
    }
    return acc;
}

void jm_diffuse_render(const jm_diffuse_map *m, const double H[9], double gain, const jm_camera *cam, int w, int h, int min_views,
                       double max_spread, float *out)
{
    double Hi[9];
    if (cam && jm_camera_is_pinhole(cam)) cam = NULL;
    int inv = jm_mat3_inverse(H, Hi) == 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double u = x + 0.5, v = y + 0.5, s, t;
            if (cam) jm_camera_undistort_pixel(cam, u, v, &u, &v);
            out[(size_t)y * w + x] = inv && to_plane(Hi, u, v, &s, &t) ? (float)(gain * jm_diffuse_at(m, s, t, min_views, max_spread)) : NAN;
        }
}
