#include "glow.h"

#include "../core/status.h"
#include "../io/srgb.h"

#include <lapacke.h>

#include <math.h>
#include <stdlib.h>

static const double edges[JM_GLOW_NRINGS + 1] = {1, 1.25, 1.5, 1.75, 2, 2.5, 3, 3.5, 4, 5, 6};

/* Normalised radius of pixel centre (x, y) for e. */
static double rho_of(const jm_ellipse *e, double x, double y)
{
    double dx = x - e->cx, dy = y - e->cy, c = cos(e->theta), s = sin(e->theta);
    double u = (dx * c + dy * s) / e->a, v = (-dx * s + dy * c) / e->b;
    return sqrt(u * u + v * v);
}

/* The pixel box of e grown to normalised radius r, clipped to the frame. */
static void box_of(const jm_ellipse *e, double r, int W, int H, int *x0, int *y0, int *x1, int *y1)
{
    double c = cos(e->theta), s = sin(e->theta);
    double hx = r * sqrt(e->a * e->a * c * c + e->b * e->b * s * s), hy = r * sqrt(e->a * e->a * s * s + e->b * e->b * c * c);
    *x0 = (int)fmax(0, floor(e->cx - hx)), *x1 = (int)fmin(W - 1, ceil(e->cx + hx));
    *y0 = (int)fmax(0, floor(e->cy - hy)), *y1 = (int)fmin(H - 1, ceil(e->cy + hy));
}

/* The box of every pixel within a tail of one of the n ellipses. */
static void tails_box(const jm_ellipse *blobs, int n, int W, int H, int *x0, int *y0, int *x1, int *y1)
{
    *x0 = W, *y0 = H, *x1 = -1, *y1 = -1;
    for (int l = 0; l < n; l++) {
        int a0, b0, a1, b1;
        box_of(&blobs[l], edges[JM_GLOW_NRINGS], W, H, &a0, &b0, &a1, &b1);
        *x0 = a0 < *x0 ? a0 : *x0, *y0 = b0 < *y0 ? b0 : *y0, *x1 = a1 > *x1 ? a1 : *x1, *y1 = b1 > *y1 ? b1 : *y1;
    }
}

/* The piecewise-linear hat weights of normalised radius rho over the nodes: node j gets w[0] and
 * node j + 1 gets w[1]; -1 when rho is outside [edges[0], edges[last]) (the last node is 0). */
static int hat(double rho, double w[2])
{
    if (!(rho >= edges[0] && rho < edges[JM_GLOW_NRINGS])) return -1;
    int j = 0;
    while (rho >= edges[j + 1]) j++;
    double f = (rho - edges[j]) / (edges[j + 1] - edges[j]);
    w[0] = 1 - f, w[1] = f;
    return j;
}

int jm_glow_fit(const unsigned char *white, const float *diffuse, int W, int H, const jm_ellipse *blobs, int n, double *g)
{
    const int m = n * JM_GLOW_NRINGS;
    double *A = calloc((size_t)m * m, sizeof *A), *b = calloc((size_t)m, sizeof *b), lut[256];
    int *node = malloc(sizeof *node * (size_t)n);
    double *wt = malloc(sizeof *wt * 2 * (size_t)n);
    if (!A || !b || !node || !wt) {
        free(A), free(b), free(node), free(wt);
        return jm_nomem("glow");
    }
    jm_srgb_to_linear_table(lut);
    int x0, y0, x1, y1;
    tails_box(blobs, n, W, H, &x0, &y0, &x1, &y1);
    /* every other pixel (in both directions) outside all the highlights and within a tail, not
     * clipped: its residual is the sum of the tails there */
    for (int y = y0; y <= y1; y += 2)
        for (int x = x0; x <= x1; x += 2) {
            size_t q = (size_t)y * W + x;
            if (!isfinite(diffuse[q]) || white[q] >= 250) continue;
            int any = 0, inside = 0;
            for (int l = 0; l < n && !inside; l++) {
                double rho = rho_of(&blobs[l], x + 0.5, y + 0.5);
                inside = rho < edges[0];
                node[l] = hat(rho, wt + 2 * l);
                any |= node[l] >= 0;
            }
            if (inside || !any) continue;
            const double r = lut[white[q]] - diffuse[q];
            for (int l = 0; l < n; l++) {
                if (node[l] < 0) continue;
                for (int u = 0; u < 2; u++) {
                    int iu = l * JM_GLOW_NRINGS + node[l] + u;
                    if (node[l] + u >= JM_GLOW_NRINGS) continue; /* the last edge's node is 0 */
                    b[iu] += wt[2 * l + u] * r;
                    for (int k = 0; k < n; k++) {
                        if (node[k] < 0) continue;
                        for (int v = 0; v < 2; v++)
                            if (node[k] + v < JM_GLOW_NRINGS) A[(size_t)iu * m + k * JM_GLOW_NRINGS + node[k] + v] += wt[2 * l + u] * wt[2 * k + v];
                    }
                }
            }
        }
    /* a light ridge: nodes no pixel constrains come out 0 */
    double tr = 0;
    for (int i = 0; i < m; i++) tr += A[(size_t)i * m + i];
    const double ridge = 1e-3 * (tr > 0 ? tr / m : 1);
    for (int i = 0; i < m; i++) A[(size_t)i * m + i] += ridge;
    int rc = LAPACKE_dposv(LAPACK_ROW_MAJOR, 'U', m, 1, A, m, b, 1) == 0 ? JM_OK : jm_fail(JM_ERR_GEOMETRY, "glow: singular system");
    /* tails are non-negative and never rise outwards */
    for (int l = 0; l < n && !rc; l++)
        for (int r = 0; r < JM_GLOW_NRINGS; r++) {
            double v = fmax(0, b[l * JM_GLOW_NRINGS + r]);
            g[l * JM_GLOW_NRINGS + r] = r ? fmin(v, g[l * JM_GLOW_NRINGS + r - 1]) : v;
        }
    free(A), free(b), free(node), free(wt);
    return rc;
}

double jm_glow_at(const double g[JM_GLOW_NRINGS], double rho)
{
    double w[2];
    int j = hat(rho, w);
    if (j < 0) return rho < edges[0] ? g[0] : 0;
    return w[0] * g[j] + (j + 1 < JM_GLOW_NRINGS ? w[1] * g[j + 1] : 0);
}

long jm_glow_correct(const unsigned char *white, int W, int H, const jm_ellipse *blobs, int n, float *diffuse)
{
    if (n < 2) return 0;
    double *g = malloc(sizeof *g * JM_GLOW_NRINGS * (size_t)n);
    long raised = 0;
    if (!g || jm_glow_fit(white, diffuse, W, H, blobs, n, g)) { /* no fit: the detection stands */
        free(g);
        return 0;
    }
    int x0, y0, x1, y1;
    tails_box(blobs, n, W, H, &x0, &y0, &x1, &y1);
    for (int y = y0; y <= y1; y++)
        for (int x = x0; x <= x1; x++) {
            size_t q = (size_t)y * W + x;
            if (!isfinite(diffuse[q])) continue;
            double sum = 0, mx = 0;
            int inside = 0;
            for (int l = 0; l < n; l++) {
                double rho = rho_of(&blobs[l], x + 0.5, y + 0.5);
                if (rho < edges[0]) {
                    inside = 1;
                    continue;
                }
                double c = jm_glow_at(g + l * JM_GLOW_NRINGS, rho);
                sum += c, mx = fmax(mx, c);
            }
            double corr = inside ? sum : sum - mx;
            if (corr > 0) diffuse[q] += (float)corr, raised += corr >= 0.01;
        }
    free(g);
    return raised;
}
