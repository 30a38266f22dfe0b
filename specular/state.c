#include "state.h"

#include "../core/numeric.h"
#include "../core/status.h"
#include "../io/srgb.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const double RING_EDGE[JM_STATE_RINGS + 1] = {0, 0.5, 0.8, 1.0, 1.2, 1.5, 2.0, 2.5};

void jm_profile_box(const jm_camera *cam, const jm_ellipse *e, int w, int h, int box[4])
{
    jm_ellipse big = *e;
    big.a *= RING_EDGE[JM_STATE_RINGS], big.b *= RING_EDGE[JM_STATE_RINGS];
    double x0, y0, x1, y1, pts[2 * 72];
    jm_ellipse_bbox(&big, &x0, &y0, &x1, &y1);
    if (cam && !jm_camera_is_pinhole(cam)) { /* the box in the distorted image */
        jm_ellipse_sample(&big, 72, pts);
        x0 = y0 = 1e300, x1 = y1 = -1e300;
        for (int k = 0; k < 72; k++) {
            double x, y;
            jm_camera_distort_pixel(cam, pts[2 * k], pts[2 * k + 1], &x, &y);
            x0 = fmin(x0, x), y0 = fmin(y0, y), x1 = fmax(x1, x), y1 = fmax(y1, y);
        }
        x0 -= 2, y0 -= 2, x1 += 2, y1 += 2;
    }
    box[0] = (int)fmax(0, floor(x0)), box[1] = (int)fmax(0, floor(y0)), box[2] = (int)fmin(w - 1, ceil(x1)), box[3] = (int)fmin(h - 1, ceil(y1));
}

void jm_profile_measure(const jm_camera *cam, const double *undist, const jm_ellipse *e, const unsigned char *white, const unsigned char *skip,
                        int w, int h, double base, jm_profile *p)
{
    double lin[256];
    jm_srgb_to_linear_table(lin);
    double sum[JM_STATE_SECTORS][JM_STATE_RINGS] = {{0}};
    memset(p, 0, sizeof *p);
    const double rmax = RING_EDGE[JM_STATE_RINGS];
    int b[4];
    jm_profile_box(cam, e, w, h, b);
    if (cam && jm_camera_is_pinhole(cam)) cam = NULL;
    const int i0 = b[0], j0 = b[1], i1 = b[2], j1 = b[3];
    const double c = cos(e->theta), s = sin(e->theta);
    for (int j = j0; j <= j1; j++)
        for (int i = i0; i <= i1; i++) {
            size_t q = (size_t)j * w + i;
            if (skip && skip[q]) continue;
            double u = i + 0.5, v = j + 0.5;
            if (cam && undist) u = undist[2 * q], v = undist[2 * q + 1];
            else if (cam) jm_camera_undistort_pixel(cam, u, v, &u, &v);
            double du = u - e->cx, dv = v - e->cy, xa = (c * du + s * dv) / e->a, yb = (-s * du + c * dv) / e->b;
            double rho = sqrt(xa * xa + yb * yb);
            if (rho >= rmax) continue;
            int r = 0;
            while (rho >= RING_EDGE[r + 1]) r++;
            int sec = (int)floor((atan2(yb, xa) + M_PI) / (2 * M_PI) * JM_STATE_SECTORS);
            if (sec >= JM_STATE_SECTORS) sec = JM_STATE_SECTORS - 1;
            sum[sec][r] += lin[white[q]] - base;
            p->n[sec][r]++;
        }
    for (int k = 0; k < JM_STATE_SECTORS; k++)
        for (int r = 0; r < JM_STATE_RINGS; r++) p->v[k][r] = p->n[k][r] ? (float)(sum[k][r] / p->n[k][r]) : 0;
}

int jm_profile_template(const jm_profile *p, int n, double t[JM_STATE_RINGS])
{
    if (n < 1) return 0;
    double *m = malloc(sizeof(double) * (size_t)n);
    if (!m) return 0;
    for (int r = 0; r < JM_STATE_RINGS; r++) {
        int k = 0;
        for (int f = 0; f < n; f++) {
            double sv = 0;
            int sn = 0;
            for (int sct = 0; sct < JM_STATE_SECTORS; sct++) sv += (double)p[f].v[sct][r] * p[f].n[sct][r], sn += p[f].n[sct][r];
            if (sn) m[k++] = sv / sn;
        }
        if (!k) {
            free(m);
            return 0;
        }
        t[r] = jm_median(m, (size_t)k);
    }
    free(m);
    return 1;
}

/* A sector is seen when most of its rings, the centre's and the conic's among them, have pixels. */
static int sector_seen(const jm_profile *p, int k)
{
    int rings = 0;
    for (int r = 0; r < JM_STATE_RINGS; r++) rings += p->n[k][r] > 0;
    return rings >= JM_STATE_RINGS - 2 && p->n[k][0] > 0 && p->n[k][2] > 0;
}

/* A seen sector's agreement with the template: the scale a of the template that best explains
 * it (least squares over its rings, each ring one sample), less the relative residual of that
 * fit, three times. A highlight like the template scores near 1, the bare plane near 0, and a
 * flat, sharp-edged bright object or a neighbour's glow, which no scale of the falloff explains,
 * by its residual less. */
static double sector_score(const jm_profile *p, int k, const double t[JM_STATE_RINGS])
{
    double vt = 0, tt = 0, vv = 0;
    const int o = JM_STATE_RINGS - 1;
    if (!p->n[k][o]) return NAN;
    for (int r = 0; r < o; r++) {
        if (!p->n[k][r]) continue;
        double v = p->v[k][r] - p->v[k][o], tr = t[r] - t[o];
        vt += v * tr, tt += tr * tr, vv += v * v;
    }
    if (!(tt > 0)) return NAN;
    double a = vt / tt, res = sqrt(fmax(0, vv - 2 * a * vt + a * a * tt) / tt);
    return fmax(-1, fmin(1, fmin(a, 1.0) - 3 * res));
}

double jm_profile_evidence(const jm_profile *p, const double t[JM_STATE_RINGS])
{
    double sc[JM_STATE_SECTORS];
    int ns = 0;
    for (int k = 0; k < JM_STATE_SECTORS; k++)
        if (sector_seen(p, k) && !isnan(sc[ns] = sector_score(p, k, t))) ns++;
    if (ns < 2) return NAN;
    qsort(sc, (size_t)ns, sizeof *sc, jm_cmp_double);
    int best = ns / 4 > 2 ? ns / 4 : 2;
    double sum = 0;
    for (int k = ns - best; k < ns; k++) sum += sc[k];
    return sum / best;
}

int jm_state_decide(const double *llr, size_t n, double switch_cost, unsigned char *on)
{
    if (!n) return JM_OK;
    /* cost[s] of the best path ending in state s (0 off, 1 on); back[i] bit s: it came from the other state */
    unsigned char *back = malloc(n);
    if (!back) return jm_nomem("state");
    double cost[2] = {0, 0};
    for (size_t i = 0; i < n; i++) {
        double e_on = isnan(llr[i]) ? 0 : fmax(0, -llr[i]), e_off = isnan(llr[i]) ? 0 : fmax(0, llr[i]);
        double nc[2];
        unsigned char b = 0;
        for (int st = 0; st < 2; st++) {
            double stay = cost[st], sw = cost[1 - st] + (i ? switch_cost : 0);
            nc[st] = (stay <= sw ? stay : sw) + (st ? e_on : e_off);
            if (stay > sw) b |= (unsigned char)(1 << st); /* came from the other state */
        }
        cost[0] = nc[0], cost[1] = nc[1];
        back[i] = b;
    }
    int st = cost[1] <= cost[0]; /* ties: on (the light was found lit somewhere) */
    for (size_t i = n; i-- > 0;) {
        on[i] = (unsigned char)st;
        if (back[i] >> st & 1) st = 1 - st;
    }
    free(back);
    return JM_OK;
}
