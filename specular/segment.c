#include "segment.h"

#include "../core/numeric.h"
#include "../core/status.h"
#include "quadric.h"
#include "refine.h"

#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

bool jm_segment_is_compact(const jm_segment *s) { return s->h[0] == 0 && s->h[1] == 0 && s->h[2] == 0; }

void jm_segment_ends(const jm_segment *s, double c[3], double a[3], double b[3])
{
    double cc[3] = {s->Q[3] / s->Q[15], s->Q[7] / s->Q[15], s->Q[11] / s->Q[15]};
    for (int i = 0; i < 3; i++) {
        if (c) c[i] = cc[i];
        if (a) a[i] = cc[i] - s->h[i];
        if (b) b[i] = cc[i] + s->h[i];
    }
}

/* The bead's dual conic along the sweep, C*(t) = A + t B + t^2 D: the camera that sees the bead
 * moved by t h is Pm + t (Pm3 h) e4^T, Pm3 its left 3x3 block. The bulge scales the bead's shape
 * matrix M (Q = lambda [M - c c^T, -c; -c^T, -1]) by 1 + bulge (1 - t^2), which adds
 * (1 - t^2) bulge E with E = Pm3 lambda M Pm3^T (the translation leaves [M 0; 0 0] alone): still
 * quadratic in t. */
typedef struct {
    double A[9], B[9], D[9];
} sweep_t;

static bool sweep_init(const double Pm[12], const jm_segment *s, sweep_t *w)
{
    double u[3], m[3], c[3], a[3], b[3];
    jm_quadric_project(Pm, s->Q, w->A);
    for (int i = 0; i < 3; i++) {
        u[i] = Pm[4 * i] * s->h[0] + Pm[4 * i + 1] * s->h[1] + Pm[4 * i + 2] * s->h[2];
        m[i] = 0;
        for (int k = 0; k < 4; k++) m[i] += Pm[4 * i + k] * s->Q[4 * k + 3];
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) w->B[3 * i + j] = u[i] * m[j] + m[i] * u[j], w->D[3 * i + j] = s->Q[15] * u[i] * u[j];
    if (s->bulge != 0 && !jm_segment_is_compact(s)) {
        double LM[9], T[9];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) LM[3 * i + j] = s->Q[4 * i + j] - s->Q[4 * i + 3] * s->Q[4 * j + 3] / s->Q[15];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                T[3 * i + j] = 0;
                for (int k = 0; k < 3; k++) T[3 * i + j] += Pm[4 * i + k] * LM[3 * k + j];
            }
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double e = 0;
                for (int k = 0; k < 3; k++) e += T[3 * i + k] * Pm[4 * j + k];
                w->A[3 * i + j] += s->bulge * e, w->D[3 * i + j] -= s->bulge * e;
            }
    }
    jm_segment_ends(s, c, a, b);
    return jm_camera_depth(Pm, a) > 0 && jm_camera_depth(Pm, b) > 0;
}

static void sweep_dual(const sweep_t *w, double t, double Cs[9])
{
    for (int i = 0; i < 9; i++) Cs[i] = w->A[i] + t * (w->B[i] + t * w->D[i]);
}

/* Sampson distance of (x, y) to the conic at t (NAN: no ellipse there, the principal plane
 * meets the bead). Scaled as jm_refine_quadric's residuals. */
static double sweep_sampson(const sweep_t *w, double t, double x, double y)
{
    double Cs[9], C[9];
    sweep_dual(w, t, Cs);
    if (!(Cs[8] < 0) || jm_dual_normalize(Cs) || jm_mat3_inverse(Cs, C)) return NAN;
    return jm_conic_sampson(C, x, y);
}

/* ---- panels (issue 37): the bead swept over centre + t h + u g, t, u in [-1, 1] ----
 *
 * Its outline is the quadrilateral of its corners grown by the bead: four edge sweeps, each a
 * segment (the bead moved to an edge's middle, swept along the edge). The distance of a point to
 * it is the Euclidean signed distance to the quadrilateral of the corners' conic centres, less
 * the bead's reach (its conic's support) in the direction from the nearest point of the
 * quadrilateral: the Sampson distance to the nearest conic, which the other kinds use, runs to
 * minus infinity at a conic's centre, and a panel's interior is made of them. */
enum { PANEL_EDGES = 4 };

bool jm_segment_is_panel(const jm_segment *s) { return s->g[0] != 0 || s->g[1] != 0 || s->g[2] != 0; }

/* Edge k of panel s as a segment: 0 and 1 along h at -g and +g, 2 and 3 along g at -h and +h. */
static void panel_edge(const jm_segment *s, int k, jm_segment *e)
{
    const double *off = k < 2 ? s->g : s->h, *half = k < 2 ? s->h : s->g, sg = k & 1 ? 1 : -1;
    double T[16] = {1, 0, 0, sg * off[0], 0, 1, 0, sg * off[1], 0, 0, 1, sg * off[2], 0, 0, 0, 1}, TQ[16];
    for (int i = 0; i < 4; i++) /* the bead moved by sg off: T Q T^T */
        for (int j = 0; j < 4; j++) {
            TQ[4 * i + j] = 0;
            for (int k2 = 0; k2 < 4; k2++) TQ[4 * i + j] += T[4 * i + k2] * s->Q[4 * k2 + j];
        }
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            e->Q[4 * i + j] = 0;
            for (int k2 = 0; k2 < 4; k2++) e->Q[4 * i + j] += TQ[4 * i + k2] * T[4 * j + k2];
        }
    memcpy(e->h, half, sizeof e->h), memset(e->g, 0, sizeof e->g), e->bulge = 0;
}

/* The centre and shape matrix M (support in direction u: sqrt(u^T M u)) of the conic at t. */
static bool sweep_conic(const sweep_t *w, double t, double c[2], double M[3])
{
    double Cs[9];
    sweep_dual(w, t, Cs);
    if (!(Cs[8] < 0)) return false;
    for (int i = 0; i < 9; i++) Cs[i] /= -Cs[8];
    c[0] = -Cs[2], c[1] = -Cs[5];
    M[0] = Cs[0] + c[0] * c[0], M[1] = Cs[1] + c[0] * c[1], M[2] = Cs[4] + c[1] * c[1];
    return M[0] > 0 && M[2] > 0 && M[0] * M[2] > M[1] * M[1];
}

/* What every consumer of one shape needs: one sweep (the segment, or the compact bead at t = 0),
 * or a panel's four edges and its corners (q[2 k]: edge k's ends run q[2 k] -> q[2 k + 1] as t
 * goes -1 -> 1). */
typedef struct {
    int n, compact;
    sweep_t w[PANEL_EDGES];
    double end[PANEL_EDGES][2][2]; /* a panel: edge k's conic centres at t = -1 and 1 */
    double quad[8];                /* a panel: its corners in order round it */
} sweeps_t;

static bool sweeps_init(const double Pm[12], const jm_segment *s, sweeps_t *ws)
{
    if (!jm_segment_is_panel(s)) {
        ws->n = 1, ws->compact = jm_segment_is_compact(s);
        return sweep_init(Pm, s, &ws->w[0]);
    }
    ws->n = PANEL_EDGES, ws->compact = 0;
    for (int k = 0; k < PANEL_EDGES; k++) {
        jm_segment e;
        double M[3];
        panel_edge(s, k, &e);
        if (!sweep_init(Pm, &e, &ws->w[k]) || !sweep_conic(&ws->w[k], -1, ws->end[k][0], M) || !sweep_conic(&ws->w[k], 1, ws->end[k][1], M)) return false;
    }
    /* round it: c-g-h (edge 0 at -1), c-g+h (0 at 1), c+g+h (1 at 1), c+g-h (1 at -1) */
    const double *q[4] = {ws->end[0][0], ws->end[0][1], ws->end[1][1], ws->end[1][0]};
    for (int i = 0; i < 4; i++) ws->quad[2 * i] = q[i][0], ws->quad[2 * i + 1] = q[i][1];
    return true;
}

static bool in_quad(const double q[8], double x, double y)
{
    bool in = false;
    for (int i = 0, j = 3; i < 4; j = i++) {
        const double xi = q[2 * i], yi = q[2 * i + 1], xj = q[2 * j], yj = q[2 * j + 1];
        if ((yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi) in = !in;
    }
    return in;
}

/* The panel's signed distance at (x, y) measured from edge k's point at t (inside: across the
 * edge's line; outside: from that point), less the reach there of edge k's conic at t. */
static double panel_edge_value(const sweeps_t *ws, int k, double t, int inside, double x, double y)
{
    double c[2], M[3];
    if (!sweep_conic(&ws->w[k], t, c, M)) return NAN;
    const double *a = ws->end[k][0], *b = ws->end[k][1], s = 0.5 * (t + 1);
    double fx = a[0] + s * (b[0] - a[0]) - x, fy = a[1] + s * (b[1] - a[1]) - y, ux, uy, dist;
    if (inside) { /* the edge's normal, pointing away from the quadrilateral's middle */
        double ex = b[0] - a[0], ey = b[1] - a[1], el = hypot(ex, ey), mx = 0, my = 0;
        if (!(el > 0)) return NAN;
        for (int i = 0; i < 4; i++) mx += 0.25 * ws->quad[2 * i], my += 0.25 * ws->quad[2 * i + 1];
        ux = -ey / el, uy = ex / el;
        if (ux * (a[0] - mx) + uy * (a[1] - my) < 0) ux = -ux, uy = -uy;
        dist = -fabs(fx * ux + fy * uy);
    } else {
        dist = hypot(fx, fy);
        ux = dist > 0 ? -fx / dist : 0, uy = dist > 0 ? -fy / dist : 0;
        if (!(dist > 0)) { /* on the quadrilateral's outline: across the edge */
            double ex = b[0] - a[0], ey = b[1] - a[1], el = hypot(ex, ey);
            if (!(el > 0)) return NAN;
            ux = -ey / el, uy = ex / el;
        }
    }
    return dist - sqrt(fmax(0, M[0] * ux * ux + 2 * M[1] * ux * uy + M[2] * uy * uy));
}

/* The nearest edge and its t for (x, y), and the distance there; *in whether inside the
 * quadrilateral. */
static double panel_nearest(const sweeps_t *ws, double x, double y, int *kout, double *tout, int *in)
{
    const int inside = in_quad(ws->quad, x, y);
    double best = INFINITY, bt = 0;
    int bk = 0;
    for (int k = 0; k < PANEL_EDGES; k++) {
        const double *a = ws->end[k][0], *b = ws->end[k][1];
        double ex = b[0] - a[0], ey = b[1] - a[1], l2 = ex * ex + ey * ey;
        double s = l2 > 0 ? ((x - a[0]) * ex + (y - a[1]) * ey) / l2 : 0;
        s = s < 0 ? 0 : s > 1 ? 1 : s;
        double fx = a[0] + s * ex - x, fy = a[1] + s * ey - y;
        double d = inside ? (l2 > 0 ? fabs(fx * -ey + fy * ex) / sqrt(l2) : INFINITY) : hypot(fx, fy);
        if (d < best) best = d, bk = k, bt = 2 * s - 1;
    }
    if (kout) *kout = bk;
    if (tout) *tout = bt;
    if (in) *in = inside;
    return panel_edge_value(ws, bk, bt, inside, x, y);
}

bool jm_shape_in_quad(const jm_shape *sh, double x, double y) { return sh->nq == 4 && in_quad(sh->quad, x, y); }

bool jm_shape_has_point(const jm_shape *sh, double x, double y)
{
    if (jm_shape_in_quad(sh, x, y)) return true;
    for (int k = 0; k < sh->n; k++)
        if (jm_ellipse_has_point(&sh->e[k], x, y)) return true;
    return false;
}

/* A panel's shape: conics along each edge, its corners' quadrilateral, and the ellipse of the
 * union's moments: the quadrilateral grown by the bead (each side moved out by its middle conic's
 * reach across it, the corners left sharp), filled. */
static bool panel_shape(const double Pm[12], const jm_segment *s, double spacing, jm_shape *out)
{
    sweeps_t ws;
    out->n = out->nq = 0;
    if (!sweeps_init(Pm, s, &ws)) return false;
    for (int k = 0; k < PANEL_EDGES; k++) {
        jm_ellipse e0, e1;
        double Cs[9];
        sweep_dual(&ws.w[k], -1, Cs);
        if (jm_dual_to_ellipse(Cs, &e0)) return false;
        sweep_dual(&ws.w[k], 1, Cs);
        if (jm_dual_to_ellipse(Cs, &e1)) return false;
        const double len = hypot(e1.cx - e0.cx, e1.cy - e0.cy), step = spacing * fmin(e0.b, e1.b);
        const int n = 2 + (int)fmin(JM_CHAIN_MAX / PANEL_EDGES - 2, ceil(len / fmax(step, 1e-9)));
        for (int j = 0; j < n; j++) {
            sweep_dual(&ws.w[k], -1 + 2.0 * j / (n - 1), Cs);
            if (!(Cs[8] < 0) || jm_dual_to_ellipse(Cs, &out->e[out->n])) return false;
            out->n++;
        }
    }
    out->nq = 4;
    memcpy(out->quad, ws.quad, sizeof out->quad);
    /* the sides q[i] -> q[i + 1] are edges 0, 3, 1, 2 */
    static const int side_edge[4] = {0, 3, 1, 2};
    double qx = 0, qy = 0, nrm[4][3], g[8];
    for (int i = 0; i < 4; i++) qx += 0.25 * ws.quad[2 * i], qy += 0.25 * ws.quad[2 * i + 1];
    for (int i = 0; i < 4; i++) {
        const double *a = ws.quad + 2 * i, *b = ws.quad + (2 * i + 2) % 8;
        double ex = b[0] - a[0], ey = b[1] - a[1], el = hypot(ex, ey), c[2], M[3];
        if (!(el > 0) || !sweep_conic(&ws.w[side_edge[i]], 0, c, M)) return false;
        double ux = -ey / el, uy = ex / el;
        if (ux * (a[0] - qx) + uy * (a[1] - qy) < 0) ux = -ux, uy = -uy;
        const double reach = sqrt(fmax(0, M[0] * ux * ux + 2 * M[1] * ux * uy + M[2] * uy * uy));
        nrm[i][0] = ux, nrm[i][1] = uy, nrm[i][2] = ux * a[0] + uy * a[1] + reach; /* the side moved out: u.x = that */
    }
    for (int i = 0; i < 4; i++) { /* corner i: where sides i - 1 and i meet */
        const double *p = nrm[(i + 3) % 4], *q = nrm[i], det = p[0] * q[1] - p[1] * q[0];
        if (!(fabs(det) > 1e-12)) return false;
        g[2 * i] = (p[2] * q[1] - p[1] * q[2]) / det, g[2 * i + 1] = (p[0] * q[2] - p[2] * q[0]) / det;
    }
    double A = 0, mx = 0, my = 0, ixx = 0, ixy = 0, iyy = 0; /* its area moments (shoelace) */
    for (int i = 0; i < 4; i++) {
        const double x0 = g[2 * i], y0 = g[2 * i + 1], x1 = g[(2 * i + 2) % 8], y1 = g[(2 * i + 3) % 8], cr = x0 * y1 - x1 * y0;
        A += cr, mx += (x0 + x1) * cr, my += (y0 + y1) * cr;
        ixx += (x0 * x0 + x0 * x1 + x1 * x1) * cr, iyy += (y0 * y0 + y0 * y1 + y1 * y1) * cr;
        ixy += (x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0) * cr;
    }
    if (!(fabs(A) > 0)) return false;
    A *= 0.5, mx /= 6 * A, my /= 6 * A, ixx /= 12 * A, iyy /= 12 * A, ixy /= 24 * A;
    const double S[3] = {4 * (ixx - mx * mx), 4 * (ixy - mx * my), 4 * (iyy - my * my)}; /* 4 x its covariance */
    double D[9] = {S[0] - mx * mx, S[1] - mx * my, -mx, S[1] - mx * my, S[2] - my * my, -my, -mx, -my, -1};
    return jm_dual_to_ellipse(D, &out->equiv) == 0;
}

bool jm_segment_shape(const double Pm[12], const jm_segment *s, double spacing, jm_shape *out)
{
    sweep_t w;
    out->n = out->nq = 0;
    if (spacing <= 0) spacing = 0.5;
    if (jm_segment_is_panel(s)) return panel_shape(Pm, s, spacing, out);
    if (!sweep_init(Pm, s, &w)) return false;
    double Cs[9];
    jm_ellipse e0, e1;
    sweep_dual(&w, -1, Cs);
    if (!(Cs[8] < 0) || jm_dual_to_ellipse(Cs, &e0)) return false;
    int n = 1;
    if (!jm_segment_is_compact(s)) {
        sweep_dual(&w, 1, Cs);
        if (!(Cs[8] < 0) || jm_dual_to_ellipse(Cs, &e1)) return false;
        jm_ellipse em;
        sweep_dual(&w, 0, Cs);
        if (!(Cs[8] < 0) || jm_dual_to_ellipse(Cs, &em)) return false;
        double len = hypot(e1.cx - e0.cx, e1.cy - e0.cy), step = spacing * fmin(em.b, fmin(e0.b, e1.b));
        n = 2 + (int)fmin(JM_CHAIN_MAX - 2, ceil(len / fmax(step, 1e-9)));
    }
    /* moments of the union: each conic weighs the strip it adds along the chain (its width by
     * its spacing to its neighbours); their mean shape plus the spread of their centres */
    for (int k = 0; k < n; k++) {
        double t = n == 1 ? 0 : -1 + 2.0 * k / (n - 1);
        sweep_dual(&w, t, Cs);
        if (!(Cs[8] < 0) || jm_dual_to_ellipse(Cs, &out->e[k])) return false; /* the ends are, so this is rare */
    }
    double S[3] = {0, 0, 0}, mx = 0, my = 0, mxx = 0, mxy = 0, myy = 0, W = 0;
    for (int k = 0; k < n; k++) {
        const jm_ellipse *e = &out->e[k], *p = &out->e[k > 0 ? k - 1 : k], *q = &out->e[k < n - 1 ? k + 1 : k];
        double c = cos(e->theta), sn = sin(e->theta), a2 = e->a * e->a, b2 = e->b * e->b;
        double wk = n == 1 ? 1 : e->b * hypot(q->cx - p->cx, q->cy - p->cy), M[3] = {a2 * c * c + b2 * sn * sn, (a2 - b2) * c * sn, a2 * sn * sn + b2 * c * c};
        if (n > 1) { /* across the chain the union is a strip, not an ellipse: variance r^2/3, not r^2/4 */
            double ux = q->cx - p->cx, uy = q->cy - p->cy, ul = hypot(ux, uy);
            double px = ul > 0 ? -uy / ul : 0, py = ul > 0 ? ux / ul : 0, r2 = M[0] * px * px + 2 * M[1] * px * py + M[2] * py * py;
            M[0] += r2 / 3 * px * px, M[1] += r2 / 3 * px * py, M[2] += r2 / 3 * py * py;
        }
        S[0] += wk * M[0], S[1] += wk * M[1], S[2] += wk * M[2];
        mx += wk * e->cx, my += wk * e->cy, mxx += wk * e->cx * e->cx, mxy += wk * e->cx * e->cy, myy += wk * e->cy * e->cy, W += wk;
    }
    if (n > 1) { /* the end caps beyond the chain: half of each end conic */
        double dx = out->e[n - 1].cx - out->e[0].cx, dy = out->e[n - 1].cy - out->e[0].cy, dl = hypot(dx, dy);
        dx /= dl > 0 ? dl : 1, dy /= dl > 0 ? dl : 1;
        for (int end = 0; end < 2; end++) {
            const jm_ellipse *e = &out->e[end ? n - 1 : 0];
            double sg = end ? 1 : -1, c = cos(e->theta), sn = sin(e->theta), a2 = e->a * e->a, b2 = e->b * e->b;
            double M[3] = {a2 * c * c + b2 * sn * sn, (a2 - b2) * c * sn, a2 * sn * sn + b2 * c * c};
            double rax = sqrt(M[0] * dx * dx + 2 * M[1] * dx * dy + M[2] * dy * dy), rp = sqrt(M[0] * dy * dy - 2 * M[1] * dx * dy + M[2] * dx * dx);
            double wk = 0.5 * M_PI * rax * rp, off = 4 * rax / (3 * M_PI), x = e->cx + sg * off * dx, y = e->cy + sg * off * dy;
            S[0] += wk * M[0], S[1] += wk * M[1], S[2] += wk * M[2];
            mx += wk * x, my += wk * y, mxx += wk * x * x, mxy += wk * x * y, myy += wk * y * y, W += wk;
        }
    }
    if (!(W > 0)) return false;
    for (int i = 0; i < 3; i++) S[i] /= W;
    mx /= W, my /= W;
    out->n = n;
    double cov[3] = {4 * (mxx / W - mx * mx), 4 * (mxy / W - mx * my), 4 * (myy / W - my * my)};
    double D[9] = {S[0] + cov[0] - mx * mx, S[1] + cov[1] - mx * my, -mx, S[1] + cov[1] - mx * my, S[2] + cov[2] - my * my, -my, -mx, -my, -1};
    if (n == 1) out->equiv = out->e[0];
    else if (jm_dual_to_ellipse(D, &out->equiv)) return false;
    return true;
}

/* The sweep parameter where (x, y) is nearest the outline: a scan, then golden section. */
static double sweep_nearest(const sweep_t *w, double x, double y, double *t_out)
{
    enum { SCAN = 17 };
    double best = INFINITY, bt = 0;
    for (int k = 0; k < SCAN; k++) {
        double t = -1 + 2.0 * k / (SCAN - 1), d = sweep_sampson(w, t, x, y);
        if (isnan(d)) return NAN;
        if (d < best) best = d, bt = t;
    }
    const double g = 0.5 * (sqrt(5.0) - 1);
    double lo = fmax(-1, bt - 2.0 / (SCAN - 1)), hi = fmin(1, bt + 2.0 / (SCAN - 1));
    double t1 = hi - g * (hi - lo), t2 = lo + g * (hi - lo);
    double f1 = sweep_sampson(w, t1, x, y), f2 = sweep_sampson(w, t2, x, y);
    for (int it = 0; it < 40 && hi - lo > 1e-12; it++) {
        if (f1 < f2) hi = t2, t2 = t1, f2 = f1, t1 = hi - g * (hi - lo), f1 = sweep_sampson(w, t1, x, y);
        else lo = t1, t1 = t2, f1 = f2, t2 = lo + g * (hi - lo), f2 = sweep_sampson(w, t2, x, y);
    }
    double t = 0.5 * (lo + hi), d = sweep_sampson(w, t, x, y);
    if (d < best) best = d, bt = t;
    if (t_out) *t_out = bt;
    return best;
}

/* The distance of (x, y) to the shape of ws; *k and *t where it is reached (the edge, the sweep
 * parameter), *in whether inside a panel's quadrilateral (then measured across the edge). */
static double sweeps_nearest(const sweeps_t *ws, double x, double y, int *k, double *t, int *in)
{
    *k = 0, *in = 0;
    if (ws->n == PANEL_EDGES) return panel_nearest(ws, x, y, k, t, in);
    if (ws->compact) {
        *t = 0;
        return sweep_sampson(&ws->w[0], 0, x, y);
    }
    return sweep_nearest(&ws->w[0], x, y, t);
}

/* The same at a given edge, t and side (the jacobian's: the nearest point held). */
static double sweeps_value(const sweeps_t *ws, int k, double t, int in, double x, double y)
{
    return ws->n == PANEL_EDGES ? panel_edge_value(ws, k, t, in, x, y) : sweep_sampson(&ws->w[0], t, x, y);
}

double jm_segment_distance(const double Pm[12], const jm_segment *s, double x, double y, double *t)
{
    sweeps_t ws;
    double tt;
    int k, in;
    if (!sweeps_init(Pm, s, &ws)) return NAN;
    const double d = sweeps_nearest(&ws, x, y, &k, &tt, &in);
    if (t) *t = tt;
    return d;
}

void jm_segment_ss(const double Pm[12], const jm_segment *s, const double *xy, int n, double *ss, long *cnt)
{
    sweeps_t ws;
    double t;
    int k, in;
    if (!sweeps_init(Pm, s, &ws)) return; /* the shape is seen once per view, not once per point */
    for (int j = 0; j < n; j++) {
        const double d = sweeps_nearest(&ws, xy[2 * j], xy[2 * j + 1], &k, &t, &in);
        if (isfinite(d)) *ss += d * d, (*cnt)++;
    }
}

double jm_segment_rms(const double *const *Pm, const double *const *samples, const int *ns, int n, const jm_segment *s)
{
    double ss = 0;
    long cnt = 0;
    for (int i = 0; i < n; i++) jm_segment_ss(Pm[i], s, samples[i], ns[i], &ss, &cnt);
    return cnt ? sqrt(ss / (double)cnt) : NAN;
}

/* ---- the starting segment ---- */

/* The line where the planes pi (n x 4, each a view's axis back-projected) meet: a point p and a
 * unit direction d, from the two smallest right singular vectors. */
static int planes_line(const double *pi, int n, double p[3], double d[3])
{
    double *A = malloc(sizeof *A * 4 * (size_t)n), S[4], Vt[16], U[1], sup[3];
    if (!A) return jm_nomem("segment");
    memcpy(A, pi, sizeof *A * 4 * (size_t)n);
    int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'A', n, 4, A, 4, S, U, 1, Vt, 4, sup);
    free(A);
    if (info) return jm_fail(JM_ERR_GEOMETRY, "segment: SVD of the axis planes failed");
    /* a line needs two planes that differ: the third singular value well above the fourth's zero */
    if (!(S[1] > 1e-3 * S[0])) return jm_fail(JM_ERR_GEOMETRY, "segment: the views' axis planes are all alike");
    const double *v3 = Vt + 8, *v4 = Vt + 12;
    const double *pt = fabs(v3[3]) > fabs(v4[3]) ? v3 : v4;
    if (!(fabs(pt[3]) > 1e-12)) return jm_fail(JM_ERR_GEOMETRY, "segment: the axis line is at infinity");
    double len = 0;
    for (int i = 0; i < 3; i++) p[i] = pt[i] / pt[3], d[i] = v4[3] * v3[i] - v3[3] * v4[i], len += d[i] * d[i];
    len = sqrt(len);
    if (!(len > 1e-12)) return jm_fail(JM_ERR_GEOMETRY, "segment: no axis direction");
    for (int i = 0; i < 3; i++) d[i] /= len;
    return JM_OK;
}

/* How far (pixels) view i's highlight axis (the ends of e's a axis) lies from the image of the
 * line p + s d; INFINITY where the line does not pass in front of the camera. */
static double axis_residual(const double Pm[12], const jm_ellipse *e, const double p[3], const double d[3])
{
    double x[2][3], L[3];
    for (int k = 0; k < 2; k++) {
        double X[4] = {p[0] + k * d[0], p[1] + k * d[1], p[2] + k * d[2], 1};
        for (int r = 0; r < 3; r++) x[k][r] = Pm[4 * r] * X[0] + Pm[4 * r + 1] * X[1] + Pm[4 * r + 2] * X[2] + Pm[4 * r + 3];
        if (!(x[k][2] > 0)) return INFINITY;
    }
    jm_vec3_cross(x[0], x[1], L);
    double nn = hypot(L[0], L[1]), c = cos(e->theta), s = sin(e->theta), r = 0;
    if (!(nn > 0)) return INFINITY;
    for (int k = -1; k <= 1; k += 2)
        r = fmax(r, fabs(L[0] * (e->cx + k * e->a * c) + L[1] * (e->cy + k * e->a * s) + L[2]) / nn);
    return r;
}

/* Median over the n views of axis_residual (r: n values of scratch). */
static double median_residual(const double *const *Pm, const jm_ellipse *e, int n, const double p[3], const double d[3], double *r)
{
    for (int k = 0; k < n; k++) r[k] = axis_residual(Pm[k], &e[k], p, d);
    return jm_median(r, (size_t)n);
}

/* The line p + s d where the views' axis planes pi (n x 4, unit normals) meet, robustly: the line
 * through two views' planes (pairs among at most 40 views) that leaves the smallest median axis residual (pixels) over all views
 * (least median of squares), against the least-squares line of the planes (planes_line), the one
 * with the smaller median kept. A fragment of a split highlight, or one merged with a neighbour,
 * tilts its axis, and over views a few degrees apart one such plane swings the least-squares line
 * (by 60 degrees on a generator tube, 40 photos over 40 degrees), while the planes' algebraic
 * distances weigh near and far views unequally. */
static int axes_line(const double *const *Pm, const jm_ellipse *e, const double *pi, int n, double p[3], double d[3])
{
    enum { PAIR_VIEWS = 40 }; /* pairs among at most this many views, evenly spread (a long video's
                                 tube has one view a frame) */
    double *r = malloc(sizeof *r * (size_t)n), best = INFINITY;
    if (!r) return jm_nomem("segment");
    int rc = planes_line(pi, n, p, d), m = n < PAIR_VIEWS ? n : PAIR_VIEWS;
    if (!rc) best = median_residual(Pm, e, n, p, d, r);
    for (int ii = 0; ii < m; ii++)
        for (int jj = ii + 1; jj < m; jj++) {
            const int i = (int)((long)ii * n / m), j = (int)((long)jj * n / m);
            const double *a = pi + 4 * i, *b = pi + 4 * j;
            double dj[3], pj[3], ab = jm_vec3_dot(a, b);
            jm_vec3_cross(a, b, dj);
            double dn = sqrt(jm_vec3_dot(dj, dj)), det = 1 - ab * ab;
            if (!(dn > 1e-6) || !(det > 1e-12)) continue;
            /* the point of both planes nearest the origin: u a + v b */
            double u = (-a[3] + ab * b[3]) / det, v = (-b[3] + ab * a[3]) / det;
            for (int k = 0; k < 3; k++) pj[k] = u * a[k] + v * b[k], dj[k] /= dn;
            double med = median_residual(Pm, e, n, pj, dj, r);
            if (med < best) best = med, memcpy(p, pj, sizeof pj), memcpy(d, dj, sizeof dj), rc = JM_OK;
        }
    free(r);
    return rc;
}

/* Where the ray of pixel (x, y) of Pm passes nearest the line p + s d: s. The ray's points are
 * the X with Pm X ~ (x, y, 1): the line's points that project there satisfy two linear equations
 * in s; least squares. */
static double ray_line_param(const double Pm[12], double x, double y, const double p[3], const double d[3])
{
    double r[2][2]; /* (value at p, slope along d) of x*P3 - P1 and y*P3 - P2 */
    for (int k = 0; k < 2; k++) {
        const double *Pk = Pm + 4 * k, *P3 = Pm + 8, u = k ? y : x;
        double v0 = u * P3[3] - Pk[3], v1 = 0;
        for (int i = 0; i < 3; i++) v0 += (u * P3[i] - Pk[i]) * p[i], v1 += (u * P3[i] - Pk[i]) * d[i];
        r[k][0] = v0, r[k][1] = v1;
    }
    double den = r[0][1] * r[0][1] + r[1][1] * r[1][1];
    return den > 0 ? -(r[0][0] * r[0][1] + r[1][0] * r[1][1]) / den : NAN;
}

int jm_segment_init(const double *const *Pm, const jm_ellipse *e, const double *const *samples, const int *ns, const unsigned char *ends_ok,
                    int n, double focal, jm_segment *out)
{
    if (n < 2) return jm_fail(JM_ERR_GEOMETRY, "segment: %d views, need at least 2", n);
    double *pi = malloc(sizeof *pi * 4 * (size_t)n), *lo = malloc(sizeof *lo * 3 * (size_t)n), *hi = lo + n, *wid = lo + 2 * (size_t)n;
    if (!pi || !lo) { free(pi); free(lo); return jm_nomem("segment"); }
    for (int i = 0; i < n; i++) {
        double c = cos(e[i].theta), s = sin(e[i].theta);
        double l[3] = {-s, c, s * e[i].cx - c * e[i].cy}, nn = 0; /* the axis line */
        for (int k = 0; k < 4; k++) {
            pi[4 * i + k] = l[0] * Pm[i][k] + l[1] * Pm[i][4 + k] + l[2] * Pm[i][8 + k];
            if (k < 3) nn += pi[4 * i + k] * pi[4 * i + k];
        }
        for (int k = 0; k < 4; k++) pi[4 * i + k] /= sqrt(nn);
    }
    double p[3], d[3];
    int rc = axes_line(Pm, e, pi, n, p, d), nends = 0, nw = 0;
    for (int i = 0; i < n && !rc; i++) {
        /* the end caps' centres: the samples' extremes along the axis, a half-width inside */
        double c = cos(e[i].theta), s = sin(e[i].theta), lo_i = 0, hi_i = 0;
        for (int k = 0; k < ns[i]; k++) {
            double u = (samples[i][2 * k] - e[i].cx) * c + (samples[i][2 * k + 1] - e[i].cy) * s;
            lo_i = fmin(lo_i, u), hi_i = fmax(hi_i, u);
        }
        lo_i = fmin(0, lo_i + e[i].b), hi_i = fmax(0, hi_i - e[i].b);
        double s0 = ray_line_param(Pm[i], e[i].cx + lo_i * c, e[i].cy + lo_i * s, p, d);
        double s1 = ray_line_param(Pm[i], e[i].cx + hi_i * c, e[i].cy + hi_i * s, p, d);
        double X[3] = {p[0] + 0.5 * (s0 + s1) * d[0], p[1] + 0.5 * (s0 + s1) * d[1], p[2] + 0.5 * (s0 + s1) * d[2]};
        double depth = jm_camera_depth(Pm[i], X);
        if (depth > 0 && isfinite(depth)) wid[nw++] = e[i].b * depth / focal;
        if ((ends_ok && !ends_ok[i]) || !isfinite(s0) || !isfinite(s1)) continue;
        lo[nends] = fmin(s0, s1), hi[nends] = fmax(s0, s1), nends++;
    }
    if (!rc && (nends < 1 || nw < 1)) rc = jm_fail(JM_ERR_GEOMETRY, "segment: no view shows both ends of the highlight");
    if (!rc) {
        double a = jm_median(lo, (size_t)nends), b = jm_median(hi, (size_t)nends), r = jm_median(wid, (size_t)nw);
        jm_ellipsoid bead = {{0}, {r, r, r}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
        for (int i = 0; i < 3; i++) bead.center[i] = p[i] + 0.5 * (a + b) * d[i], out->h[i] = 0.5 * (b - a) * d[i];
        jm_ellipsoid_to_dual(&bead, out->Q);
        out->bulge = 0, memset(out->g, 0, sizeof out->g);
    }
    free(pi), free(lo);
    return rc;
}

static void spheroid_frame(const double nrm[3], double R[9]);

/* ---- the starting panel ---- */

int jm_panel_init(const double *const *Pm, const double *const *samples, const int *ns, int n, const double c[3], const double normal[3],
                  jm_segment *out)
{
    double R[9], *ext = malloc(sizeof *ext * 4 * (size_t)(n > 0 ? n : 1)), S[3] = {0, 0, 0};
    double **uv = calloc((size_t)(n > 0 ? n : 1), sizeof *uv);
    int nv = 0, rc = ext && uv ? JM_OK : jm_nomem("segment");
    spheroid_frame(normal, R); /* columns: two directions in the plane, then its normal */
    for (int i = 0; i < n && !rc; i++) { /* each view's samples on the plane through c */
        double H[9], Hi[9], mx = 0, my = 0;
        for (int r = 0; r < 3; r++) {
            H[3 * r] = Pm[i][4 * r] * R[0] + Pm[i][4 * r + 1] * R[3] + Pm[i][4 * r + 2] * R[6];
            H[3 * r + 1] = Pm[i][4 * r] * R[1] + Pm[i][4 * r + 1] * R[4] + Pm[i][4 * r + 2] * R[7];
            H[3 * r + 2] = Pm[i][4 * r] * c[0] + Pm[i][4 * r + 1] * c[1] + Pm[i][4 * r + 2] * c[2] + Pm[i][4 * r + 3];
        }
        if (ns[i] < 3 || jm_mat3_inverse(H, Hi) || !(uv[nv] = malloc(sizeof **uv * 2 * (size_t)ns[i]))) continue;
        int m = 0;
        for (int k = 0; k < ns[i]; k++) {
            const double x = samples[i][2 * k], y = samples[i][2 * k + 1], w = Hi[6] * x + Hi[7] * y + Hi[8];
            if (!(fabs(w) > 1e-12)) continue;
            uv[nv][2 * m] = (Hi[0] * x + Hi[1] * y + Hi[2]) / w, uv[nv][2 * m + 1] = (Hi[3] * x + Hi[4] * y + Hi[5]) / w;
            mx += uv[nv][2 * m], my += uv[nv][2 * m + 1], m++;
        }
        if (m < 3) { free(uv[nv]), uv[nv] = NULL; continue; }
        mx /= m, my /= m;
        for (int k = 0; k < m; k++) {
            const double dx = uv[nv][2 * k] - mx, dy = uv[nv][2 * k + 1] - my;
            S[0] += dx * dx / m, S[1] += dx * dy / m, S[2] += dy * dy / m;
        }
        ext[4 * nv] = m; /* kept for the extents below */
        nv++;
    }
    if (!rc && nv < 1) rc = jm_fail(JM_ERR_GEOMETRY, "panel: no view's outline back-projects onto the plane");
    if (!rc) {
        /* the pooled principal directions, then per view the extents along them */
        const double th = 0.5 * atan2(2 * S[1], S[0] - S[2]), d[2][2] = {{cos(th), sin(th)}, {-sin(th), cos(th)}};
        double *half0 = malloc(sizeof *half0 * 4 * (size_t)nv), *half1 = half0 + nv, *mid0 = half0 + 2 * (size_t)nv, *mid1 = half0 + 3 * (size_t)nv;
        if (!half0) rc = jm_nomem("segment");
        for (int v = 0; v < nv && !rc; v++) {
            const int m = (int)ext[4 * v];
            double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
            for (int k = 0; k < m; k++)
                for (int a = 0; a < 2; a++) {
                    const double p = d[a][0] * uv[v][2 * k] + d[a][1] * uv[v][2 * k + 1];
                    lo[a] = fmin(lo[a], p), hi[a] = fmax(hi[a], p);
                }
            half0[v] = 0.5 * (hi[0] - lo[0]), half1[v] = 0.5 * (hi[1] - lo[1]), mid0[v] = 0.5 * (hi[0] + lo[0]), mid1[v] = 0.5 * (hi[1] + lo[1]);
        }
        if (!rc) {
            double E[2] = {jm_median(half0, (size_t)nv), jm_median(half1, (size_t)nv)}, M[2] = {jm_median(mid0, (size_t)nv), jm_median(mid1, (size_t)nv)};
            const double r = 0.1 * fmin(E[0], E[1]);
            double ctr[3];
            for (int i = 0; i < 3; i++) {
                const double u0 = d[0][0] * R[3 * i] + d[0][1] * R[3 * i + 1], u1 = d[1][0] * R[3 * i] + d[1][1] * R[3 * i + 1];
                ctr[i] = c[i] + M[0] * u0 + M[1] * u1;
                out->h[i] = (E[0] - r) * u0, out->g[i] = (E[1] - r) * u1;
            }
            if (!(r > 0) || !(E[0] - r > 0) || !(E[1] - r > 0)) rc = jm_fail(JM_ERR_GEOMETRY, "panel: its outline has no extent on the plane");
            jm_ellipsoid bead = {{ctr[0], ctr[1], ctr[2]}, {r, r, r}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
            jm_ellipsoid_to_dual(&bead, out->Q);
            out->bulge = 0;
        }
        free(half0);
    }
    for (int v = 0; v < nv; v++) free(uv[v]);
    free(uv), free(ext);
    return rc;
}

/* ---- refinement ---- */

/* Parameters: the first stage keeps the bead a sphere (centre, log radius, h); the spheroid stage (centre, h,
 * log radius in the plane, log half-thickness along its normal, log(1 + bulge)) keeps the bead
 * round in the plane, as long along a tube parallel to it as across: the length is the
 * segment's, not the bead's (with a free bead it took 0.13-0.29 m of a tube's length on the dev
 * captures). A panel's stages: (centre, log radius, h, g), then (centre, h, g, log radius in the
 * plane, log half-thickness), no bulge. */
enum { NP_SPHERE = 7, NP_SPHEROID = 9, NP_PANEL_SPHERE = 10, NP_PANEL_SPHEROID = 11, NP_MAX = 11 };

/* The spheroid's frame: two directions in the plane (normal nrm), then the normal. */
static void spheroid_frame(const double nrm[3], double R[9])
{
    int ref = 0;
    for (int i = 1; i < 3; i++)
        if (fabs(nrm[i]) < fabs(nrm[ref])) ref = i;
    double e[3] = {0, 0, 0}, u[3], v[3], n[3], nn = sqrt(jm_vec3_dot(nrm, nrm));
    for (int i = 0; i < 3; i++) n[i] = nrm[i] / nn;
    e[ref] = 1;
    jm_vec3_cross(n, e, u);
    double un = sqrt(jm_vec3_dot(u, u));
    for (int i = 0; i < 3; i++) u[i] /= un;
    jm_vec3_cross(n, u, v);
    for (int i = 0; i < 3; i++) R[3 * i] = u[i], R[3 * i + 1] = v[i], R[3 * i + 2] = n[i];
}

static void params_to_segment(const double *th, int np, const double *nrm, jm_segment *s)
{
    memset(s->g, 0, sizeof s->g);
    if (np == NP_PANEL_SPHEROID) {
        jm_ellipsoid e = {{th[0], th[1], th[2]}, {exp(th[9]), exp(th[9]), exp(th[10])}, {0}};
        spheroid_frame(nrm, e.R);
        jm_ellipsoid_to_dual(&e, s->Q);
        memcpy(s->h, th + 3, sizeof s->h), memcpy(s->g, th + 6, sizeof s->g);
        s->bulge = 0;
        return;
    }
    if (np == NP_SPHEROID) {
        jm_ellipsoid e = {{th[0], th[1], th[2]}, {exp(th[6]), exp(th[6]), exp(th[7])}, {0}};
        spheroid_frame(nrm, e.R);
        jm_ellipsoid_to_dual(&e, s->Q);
        memcpy(s->h, th + 3, sizeof s->h);
        s->bulge = expm1(th[8]); /* th[8]: log of the middle bead's squared scale */
        return;
    }
    double full[9] = {th[0], th[1], th[2], 0, 0, 0, th[3], th[3], th[3]};
    jm_refine_params_to_dual(full, s->Q);
    memcpy(s->h, th + 4, sizeof s->h);
    if (np == NP_PANEL_SPHERE) memcpy(s->g, th + 7, sizeof s->g);
    s->bulge = 0;
}

typedef struct {
    const double *P, *pts;
    int n, np;
    const double *nrm; /* the plane's normal (the spheroid stage) */
    double *t; /* per sample: where it is nearest the sweep, kept for the jacobian */
    int *k;    /* and a panel's edge there, + PANEL_EDGES when inside its quadrilateral */
} view_t;

static int cost(void *user, const double *th, double *res, double *jac)
{
    view_t *v = user;
    jm_segment s;
    sweeps_t w;
    params_to_segment(th, v->np, v->nrm, &s);
    if (!sweeps_init(v->P, &s, &w)) return 0;
    for (int k = 0; k < v->n; k++) {
        int e, in;
        res[k] = sweeps_nearest(&w, v->pts[2 * k], v->pts[2 * k + 1], &e, &v->t[k], &in);
        v->k[k] = e + (in ? PANEL_EDGES : 0);
        if (!isfinite(res[k])) return 0;
    }
    if (!jac) return 1;
    /* at the nearest sweep parameter the distance is stationary in t (or t is at an end), so the
     * derivative is the one at fixed t (and a panel's fixed edge and side): a central difference,
     * or a one-sided one where the shape leaves the view on one side (a bead whose image is no
     * longer an ellipse: the cost is defined here, so its slope is too) */
    for (int j = 0; j < v->np; j++) {
        double tp[NP_MAX], h = 1e-6 * fmax(1, fabs(th[j]));
        sweeps_t ws[2];
        int ok[2];
        memcpy(tp, th, sizeof *tp * (size_t)v->np);
        for (int side = 0; side < 2; side++) {
            tp[j] = th[j] + (side ? -h : h);
            params_to_segment(tp, v->np, v->nrm, &s);
            ok[side] = sweeps_init(v->P, &s, &ws[side]);
        }
        if (!ok[0] && !ok[1]) return 0;
        for (int k = 0; k < v->n; k++) {
            const double x = v->pts[2 * k], y = v->pts[2 * k + 1];
            const int e = v->k[k] % PANEL_EDGES, in = v->k[k] >= PANEL_EDGES;
            double d[2];
            for (int side = 0; side < 2; side++) d[side] = ok[side] ? sweeps_value(&ws[side], e, v->t[k], in, x, y) : NAN;
            if (isfinite(d[0]) && isfinite(d[1])) jac[v->np * k + j] = (d[0] - d[1]) / (2 * h);
            else { /* the side that is defined, against the point itself (res[k]: its distance at the same t) */
                const int side = !isfinite(d[0]);
                if (!isfinite(d[side])) return 0;
                jac[v->np * k + j] = side ? (res[k] - d[1]) / h : (d[0] - res[k]) / h;
            }
        }
    }
    return 1;
}

/* Mean Cauchy cost (scale 2 px) of the samples' outline distances: robust to cut and merged parts,
 * yet sensitive to the few samples at the ends (a median is not). */
static double robust_cost(const double *const *Pm, const double *const *samples, const int *ns, int n, const jm_segment *s)
{
    double sum = 0, t;
    long m = 0;
    int e, in;
    for (int i = 0; i < n; i++) {
        sweeps_t ws;
        const int seen = sweeps_init(Pm[i], s, &ws);
        for (int k = 0; k < ns[i]; k += 2) { /* every other sample is plenty for a start */
            const double d = seen ? sweeps_nearest(&ws, samples[i][2 * k], samples[i][2 * k + 1], &e, &t, &in) : NAN;
            sum += isfinite(d) ? log1p(0.25 * d * d) : 100, m++;
        }
    }
    return m ? sum / (double)m : INFINITY;
}

/* The start's length and bead size scaled to the samples: a coarse search over both factors,
 * then a finer one around the best (the start's ends come from fitted ellipses, which overshoot a
 * capsule's). */
static void scale_start(const double *const *Pm, const double *const *samples, const int *ns, int n, jm_segment *s)
{
    jm_segment base = *s, best = *s, t;
    double bestd = robust_cost(Pm, samples, ns, n, s), kl0 = 1, kr0 = 1;
    for (int round = 0; round < 2; round++) {
        double step = round ? 0.04 : 0.15, kl1 = kl0, kr1 = kr0;
        for (int a = -3; a <= 3; a++)
            for (int b = -3; b <= 3; b++) {
                double kl = kl0 + a * step, kr = kr0 * exp(b * 2 * step);
                if (kl <= 0.05) continue;
                t = base;
                for (int i = 0; i < 3; i++) t.h[i] *= kl, t.g[i] *= kl;
                double c[3];
                jm_segment_ends(&base, c, NULL, NULL);
                for (int i = 0; i < 3; i++)
                    for (int j = 0; j < 3; j++) t.Q[4 * i + j] = (base.Q[4 * i + j] + c[i] * c[j]) * kr * kr - c[i] * c[j];
                double d = robust_cost(Pm, samples, ns, n, &t);
                if (d < bestd) bestd = d, best = t, kl1 = kl, kr1 = kr;
            }
        kl0 = kl1, kr0 = kr1;
    }
    *s = best;
}

static int solve_stage(const double *const *Pm, const double *const *samples, const int *ns, int n, double *th, int np, const double *nrm,
                       int max_iterations, int loss, double loss_scale, double *ts, int *ks, jm_lsq_summary *sum)
{
    view_t *v = calloc((size_t)n, sizeof *v);
    jm_lsq *p = jm_lsq_create(th, np);
    int rc = v && p ? JM_OK : jm_nomem("segment"), blocks = 0;
    size_t off = 0;
    for (int i = 0; i < n && !rc; i++) {
        if (ns[i] < 1) continue;
        v[i] = (view_t){Pm[i], samples[i], ns[i], np, nrm, ts + off, ks + off};
        off += (size_t)ns[i];
        rc = jm_lsq_add(p, cost, &v[i], ns[i], loss, loss_scale);
        blocks++;
    }
    if (!rc && blocks < 3) rc = jm_fail(JM_ERR_GEOMETRY, "segment: %d views with samples, need 3", blocks);
    if (!rc) {
        jm_lsq_opts lo;
        jm_lsq_opts_init(&lo);
        lo.max_iterations = max_iterations;
        rc = jm_lsq_solve(p, &lo, sum);
    }
    jm_lsq_destroy(p);
    free(v);
    return rc;
}

int jm_segment_refine(const double *const *Pm, const double *const *samples, const int *ns, int n, const jm_segment *s0, const double normal[3],
                      int max_iterations, int loss, double loss_scale, jm_segment *s, jm_lsq_summary *sum)
{
    jm_lsq_summary tmp;
    if (!sum) sum = &tmp;
    memset(sum, 0, sizeof *sum);
    if (n < 1) return jm_fail(JM_ERR_GEOMETRY, "segment: no views");
    size_t total = 0;
    for (int i = 0; i < n; i++) total += ns[i] > 0 ? (size_t)ns[i] : 0;
    double *ts = malloc(sizeof *ts * (total ? total : 1)), sph[NP_PANEL_SPHERE];
    int *ks = malloc(sizeof *ks * (total ? total : 1));
    if (!ts || !ks) { free(ts), free(ks); return jm_nomem("segment"); }
    const int panel = jm_segment_is_panel(s0), np1 = panel ? NP_PANEL_SPHERE : NP_SPHERE, np2 = panel ? NP_PANEL_SPHEROID : NP_SPHEROID;
    jm_segment start = *s0;
    scale_start(Pm, samples, ns, n, &start);
    jm_ellipsoid e;
    int rc = jm_dual_to_ellipsoid(start.Q, &e);
    if (!rc) { /* first a sphere of the bead's mean size */
        memcpy(sph, e.center, sizeof e.center);
        sph[3] = log(e.axes[0] * e.axes[1] * e.axes[2]) / 3;
        memcpy(sph + 4, start.h, sizeof start.h);
        if (panel) memcpy(sph + 7, start.g, sizeof start.g);
        rc = solve_stage(Pm, samples, ns, n, sph, np1, normal, max_iterations, loss, loss_scale, ts, ks, sum);
    }
    if (!rc && !normal) params_to_segment(sph, np1, normal, s);
    if (!rc && normal) { /* then round in the plane, its own thickness along the normal */
        double sd[NP_MAX] = {sph[0], sph[1], sph[2], sph[4], sph[5], sph[6], sph[3], sph[3], log1p(start.bulge)};
        if (panel) memcpy(sd + 6, sph + 7, 3 * sizeof *sd), sd[9] = sd[10] = sph[3];
        rc = solve_stage(Pm, samples, ns, n, sd, np2, normal, max_iterations, loss, loss_scale, ts, ks, sum);
        double *lr = sd + (panel ? 9 : 6);
        lr[1] = fmax(lr[1], lr[0] - log(1000.0)); /* as jm_refine_quadric: no degenerate bead */
        if (!rc) params_to_segment(sd, np2, normal, s);
    }
    free(ts), free(ks);
    return rc;
}
