#include "conic.h"

#include "../core/numeric.h"
#include "../core/status.h"

#include <lapacke.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define JM_PI 3.14159265358979323846

/* Eigen-decomposition of a symmetric 2x2 [[p, q], [q, r]]: l1 >= l2, (vx, vy) unit vector of l1. */
static void eig2(double p, double q, double r, double *l1, double *l2, double *vx, double *vy)
{
    double m = 0.5 * (p + r), d = sqrt(0.25 * (p - r) * (p - r) + q * q);
    *l1 = m + d;
    *l2 = m - d;
    double ang = 0.5 * atan2(2 * q, p - r);
    *vx = cos(ang);
    *vy = sin(ang);
}

static double wrap_angle(double t)
{
    while (t > JM_PI / 2) t -= JM_PI;
    while (t <= -JM_PI / 2) t += JM_PI;
    return t;
}

void jm_ellipse_to_dual(const jm_ellipse *e, double Cs[9])
{
    double c = cos(e->theta), s = sin(e->theta), a2 = e->a * e->a, b2 = e->b * e->b;
    double xx = a2 * c * c + b2 * s * s, xy = (a2 - b2) * c * s, yy = a2 * s * s + b2 * c * c;
    Cs[0] = xx - e->cx * e->cx;
    Cs[1] = Cs[3] = xy - e->cx * e->cy;
    Cs[4] = yy - e->cy * e->cy;
    Cs[2] = Cs[6] = -e->cx;
    Cs[5] = Cs[7] = -e->cy;
    Cs[8] = -1;
}

void jm_ellipse_to_point(const jm_ellipse *e, double C[9])
{
    /* C = T^-T diag(1/a^2, 1/b^2, -1) T^-1 with T = [R c; 0 1], written out */
    double c = cos(e->theta), s = sin(e->theta), ia = 1 / (e->a * e->a), ib = 1 / (e->b * e->b);
    double A = c * c * ia + s * s * ib, B = c * s * (ia - ib), Cc = s * s * ia + c * c * ib;
    double x = e->cx, y = e->cy;
    C[0] = A;
    C[1] = C[3] = B;
    C[4] = Cc;
    C[2] = C[6] = -(A * x + B * y);
    C[5] = C[7] = -(B * x + Cc * y);
    C[8] = A * x * x + 2 * B * x * y + Cc * y * y - 1;
}

int jm_dual_normalize(double Cs[9])
{
    double scale = 0;
    for (int i = 0; i < 9; i++) scale = fmax(scale, fabs(Cs[i]));
    if (!(fabs(Cs[8]) > 1e-12 * scale)) return JM_ERR_GEOMETRY;
    double k = -1 / Cs[8];
    for (int i = 0; i < 9; i++) Cs[i] *= k;
    return JM_OK;
}

int jm_dual_to_ellipse(const double Csin[9], jm_ellipse *e)
{
    double Cs[9];
    memcpy(Cs, Csin, sizeof Cs);
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++) Cs[3 * i + j] = Cs[3 * j + i] = 0.5 * (Cs[3 * i + j] + Cs[3 * j + i]);
    if (jm_dual_normalize(Cs)) return JM_ERR_GEOMETRY;
    double cx = -Cs[2], cy = -Cs[5];
    double p = Cs[0] + cx * cx, q = Cs[1] + cx * cy, r = Cs[4] + cy * cy;
    double l1, l2, vx, vy;
    eig2(p, q, r, &l1, &l2, &vx, &vy);
    if (!(l2 > 0) || !isfinite(l1)) return JM_ERR_GEOMETRY;
    e->cx = cx, e->cy = cy;
    e->a = sqrt(l1), e->b = sqrt(l2);
    e->theta = wrap_angle(atan2(vy, vx));
    return JM_OK;
}

int jm_point_to_ellipse(const double C[9], jm_ellipse *e)
{
    double A = C[0], B = 0.5 * (C[1] + C[3]), Cc = C[4], D = 0.5 * (C[2] + C[6]), E = 0.5 * (C[5] + C[7]), F = C[8];
    double det = A * Cc - B * B;
    if (!(det > 0) || !isfinite(det)) return JM_ERR_GEOMETRY;
    double cx = (B * E - Cc * D) / det, cy = (B * D - A * E) / det;
    double k = F + D * cx + E * cy; /* value at the centre */
    if (A < 0) A = -A, B = -B, Cc = -Cc, k = -k;
    if (!(k < 0)) return JM_ERR_GEOMETRY;
    double l1, l2, vx, vy;
    eig2(A / -k, B / -k, Cc / -k, &l1, &l2, &vx, &vy);
    if (!(l2 > 0)) return JM_ERR_GEOMETRY;
    /* the a (major) axis belongs to the smaller eigenvalue: perpendicular to (vx, vy) */
    e->cx = cx, e->cy = cy;
    e->a = 1 / sqrt(l2), e->b = 1 / sqrt(l1);
    e->theta = wrap_angle(atan2(vx, -vy));
    return JM_OK;
}

void jm_dual_transform(const double H[9], const double Cs[9], double out[9])
{
    double Ht[9];
    jm_mat3_transpose(H, Ht);
    jm_mat3_mul(H, Cs, out);
    jm_mat3_mul(out, Ht, out);
}

int jm_point_transform(const double H[9], const double C[9], double out[9])
{
    double Hi[9], Hit[9];
    if (jm_mat3_inverse(H, Hi)) return JM_ERR_GEOMETRY;
    jm_mat3_transpose(Hi, Hit);
    jm_mat3_mul(Hit, C, out);
    jm_mat3_mul(out, Hi, out);
    return JM_OK;
}

double jm_conic_sampson(const double C[9], double x, double y)
{
    double g0 = C[0] * x + C[1] * y + C[2], g1 = C[3] * x + C[4] * y + C[5], g2 = C[6] * x + C[7] * y + C[8];
    double v = x * g0 + y * g1 + g2;
    double gn = 2 * sqrt(g0 * g0 + g1 * g1);
    return gn > 0 ? v / gn : (v < 0 ? -INFINITY : INFINITY);
}

bool jm_ellipse_has_point(const jm_ellipse *e, double x, double y)
{
    double c = cos(e->theta), s = sin(e->theta), dx = x - e->cx, dy = y - e->cy;
    double u = (c * dx + s * dy) / e->a, v = (-s * dx + c * dy) / e->b;
    return u * u + v * v < 1;
}

void jm_ellipse_bbox(const jm_ellipse *e, double *x0, double *y0, double *x1, double *y1)
{
    double c = cos(e->theta), s = sin(e->theta);
    double hx = sqrt(e->a * e->a * c * c + e->b * e->b * s * s), hy = sqrt(e->a * e->a * s * s + e->b * e->b * c * c);
    *x0 = e->cx - hx, *x1 = e->cx + hx, *y0 = e->cy - hy, *y1 = e->cy + hy;
}

size_t jm_ellipse_raster(const jm_ellipse *e, unsigned char *mask, int w, int h, size_t stride, unsigned char value)
{
    double x0, y0, x1, y1, C[9];
    jm_ellipse_bbox(e, &x0, &y0, &x1, &y1);
    jm_ellipse_to_point(e, C);
    int j0 = (int)fmax(0, floor(y0 - 0.5)), j1 = (int)fmin(h - 1, ceil(y1 - 0.5));
    size_t count = 0;
    for (int j = j0; j <= j1; j++) {
        double y = j + 0.5;
        /* A x^2 + bx x + cc < 0 on this row */
        double A = C[0], bx = 2 * (C[1] * y + C[2]), cc = C[4] * y * y + 2 * C[5] * y + C[8];
        double disc = bx * bx - 4 * A * cc;
        if (!(disc > 0)) continue;
        double sq = sqrt(disc), r1 = (-bx - sq) / (2 * A), r2 = (-bx + sq) / (2 * A);
        int i0 = (int)floor(r1 - 0.5) + 1, i1 = (int)ceil(r2 - 0.5) - 1;
        if (i0 < 0) i0 = 0;
        if (i1 > w - 1) i1 = w - 1;
        for (int i = i0; i <= i1; i++) mask[(size_t)j * stride + (size_t)i] = value;
        if (i1 >= i0) count += (size_t)(i1 - i0 + 1);
    }
    return count;
}


void jm_ellipse_sample(const jm_ellipse *e, int n, double *pts)
{
    double c = cos(e->theta), s = sin(e->theta);
    for (int k = 0; k < n; k++) {
        double t = 2 * JM_PI * k / n, u = e->a * cos(t), v = e->b * sin(t);
        pts[2 * k] = e->cx + c * u - s * v;
        pts[2 * k + 1] = e->cy + s * u + c * v;
    }
}

double jm_mask_iou(const unsigned char *a, const unsigned char *b, size_t n, size_t *union_px)
{
    size_t inter = 0, uni = 0;
    for (size_t i = 0; i < n; i += 8) { /* eight pixels at a time where both are empty, as masks mostly are */
        uint64_t wa = 0, wb = 0;
        if (i + 8 <= n && (memcpy(&wa, a + i, 8), memcpy(&wb, b + i, 8), !(wa | wb))) continue;
        for (size_t j = i; j < i + 8 && j < n; j++) {
            int x = a[j] != 0, y = b[j] != 0;
            inter += (size_t)(x & y);
            uni += (size_t)(x | y);
        }
    }
    if (union_px) *union_px = uni;
    return uni ? (double)inter / (double)uni : 1.0;
}

int jm_ellipse_fit(const double *pts, int n, jm_ellipse *e, double *rms)
{
    if (n < 6) return jm_fail(JM_ERR_GEOMETRY, "ellipse fit: %d points, need at least 6", n);
    double mx = 0, my = 0;
    for (int i = 0; i < n; i++) mx += pts[2 * i], my += pts[2 * i + 1];
    mx /= n, my /= n;
    double sc = 0;
    for (int i = 0; i < n; i++) sc += (pts[2 * i] - mx) * (pts[2 * i] - mx) + (pts[2 * i + 1] - my) * (pts[2 * i + 1] - my);
    sc = sqrt(sc / n);
    if (!(sc > 0)) return jm_fail(JM_ERR_GEOMETRY, "ellipse fit: all points coincide");
    /* scatter matrices of D1 = [x^2 xy y^2], D2 = [x y 1] */
    double S1[9] = {0}, S2[9] = {0}, S3[9] = {0};
    for (int i = 0; i < n; i++) {
        double x = (pts[2 * i] - mx) / sc, y = (pts[2 * i + 1] - my) / sc;
        double d1[3] = {x * x, x * y, y * y}, d2[3] = {x, y, 1};
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) {
                S1[3 * r + c] += d1[r] * d1[c];
                S2[3 * r + c] += d1[r] * d2[c];
                S3[3 * r + c] += d2[r] * d2[c];
            }
    }
    double S3i[9], T[9], S2t[9], M[9];
    if (jm_mat3_inverse(S3, S3i)) return jm_fail(JM_ERR_GEOMETRY, "ellipse fit: degenerate (collinear) points");
    jm_mat3_transpose(S2, S2t);
    jm_mat3_mul(S3i, S2t, T);
    for (int i = 0; i < 9; i++) T[i] = -T[i];
    double S2T[9];
    jm_mat3_mul(S2, T, S2T);
    for (int i = 0; i < 9; i++) M[i] = S1[i] + S2T[i];
    /* premultiply by C1^-1, C1 = [[0,0,2],[0,-1,0],[2,0,0]] */
    double Mp[9];
    for (int c = 0; c < 3; c++) {
        Mp[c] = M[6 + c] / 2;
        Mp[3 + c] = -M[3 + c];
        Mp[6 + c] = M[c] / 2;
    }
    double wr[3], wi[3], vr[9];
    if (LAPACKE_dgeev(LAPACK_ROW_MAJOR, 'N', 'V', 3, Mp, 3, wr, wi, NULL, 3, vr, 3) != 0)
        return jm_fail(JM_ERR_GEOMETRY, "ellipse fit: eigen-decomposition failed");
    int best = -1;
    double bestc = 0;
    for (int k = 0; k < 3; k++) {
        double a = vr[k], b = vr[3 + k], c = vr[6 + k];
        double cond = 4 * a * c - b * b;
        if (fabs(wi[k]) < 1e-12 && cond > bestc) bestc = cond, best = k;
    }
    if (best < 0) return jm_fail(JM_ERR_GEOMETRY, "ellipse fit: the points fit no ellipse");
    double a1[3] = {vr[best], vr[3 + best], vr[6 + best]}, a2[3];
    for (int r = 0; r < 3; r++) a2[r] = T[3 * r] * a1[0] + T[3 * r + 1] * a1[1] + T[3 * r + 2] * a1[2];
    /* normalised point conic, then back to pixels: C = N^T Cn N */
    double Cn[9] = {a1[0], a1[1] / 2, a2[0] / 2, a1[1] / 2, a1[2], a2[1] / 2, a2[0] / 2, a2[1] / 2, a2[2]};
    double N[9] = {1 / sc, 0, -mx / sc, 0, 1 / sc, -my / sc, 0, 0, 1}, Nt[9], C[9];
    jm_mat3_transpose(N, Nt);
    jm_mat3_mul(Nt, Cn, C);
    jm_mat3_mul(C, N, C);
    if (jm_point_to_ellipse(C, e)) return jm_fail(JM_ERR_GEOMETRY, "ellipse fit: the solution is not a real ellipse");
    if (rms) {
        double Cp[9], ss = 0;
        jm_ellipse_to_point(e, Cp);
        for (int i = 0; i < n; i++) {
            double d = jm_conic_sampson(Cp, pts[2 * i], pts[2 * i + 1]);
            ss += d * d;
        }
        *rms = sqrt(ss / n);
    }
    return JM_OK;
}

double jm_ellipse_iou(const jm_ellipse *p, const jm_ellipse *q)
{
    double ax0, ay0, ax1, ay1, bx0, by0, bx1, by1;
    jm_ellipse_bbox(p, &ax0, &ay0, &ax1, &ay1);
    jm_ellipse_bbox(q, &bx0, &by0, &bx1, &by1);
    double x0 = floor(fmin(ax0, bx0)), y0 = floor(fmin(ay0, by0)), x1 = ceil(fmax(ax1, bx1)), y1 = ceil(fmax(ay1, by1));
    /* sample on a grid of at most ~256 x 256 over the union box */
    double step = fmax(fmax(x1 - x0, y1 - y0) / 256.0, 0.25);
    long inter = 0, uni = 0;
    for (double y = y0 + step / 2; y < y1; y += step)
        for (double x = x0 + step / 2; x < x1; x += step) {
            int a = jm_ellipse_has_point(p, x, y), b = jm_ellipse_has_point(q, x, y);
            inter += a & b, uni += a | b;
        }
    return uni ? (double)inter / (double)uni : 0;
}
