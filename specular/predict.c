#include "predict.h"

#include "quadric.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

bool jm_predict_has_conic(const double Pm[12], const double Q[16], jm_ellipse *e, double C[9])
{
    double Cs[9];
    jm_quadric_project(Pm, Q, Cs);
    if (!(Cs[8] < 0)) return 0; /* the principal plane meets the quadric */
    double c[3] = {-Q[3] / -Q[15], -Q[7] / -Q[15], -Q[11] / -Q[15]};
    if (!(jm_camera_depth(Pm, c) > 0)) return 0;
    if (jm_dual_to_ellipse(Cs, e)) return 0;
    if (C) jm_ellipse_to_point(e, C);
    return 1;
}

bool jm_predict_is_in_view(const jm_ellipse *e, int w, int h)
{
    double x0, y0, x1, y1;
    jm_ellipse_bbox(e, &x0, &y0, &x1, &y1);
    return x1 > 0 && y1 > 0 && x0 < w && y0 < h;
}

/* x^T C x at (u, v): < 0 inside the point conic C. */
static double conic_at(const double C[9], double u, double v) { return C[0] * u * u + 2 * C[1] * u * v + C[4] * v * v + 2 * C[2] * u + 2 * C[5] * v + C[8]; }

/* Box of the ellipse in the distorted image (boundary samples distorted, plus a margin). */
static void distorted_box(const jm_camera *cam, const jm_ellipse *e, int w, int h, int *i0, int *j0, int *i1, int *j1)
{
    double pts[2 * 72], x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    if (!cam || jm_camera_is_pinhole(cam)) { /* the exact box */
        jm_ellipse_bbox(e, &x0, &y0, &x1, &y1);
        *i0 = (int)fmax(0, floor(x0)), *j0 = (int)fmax(0, floor(y0)), *i1 = (int)fmin(w - 1, ceil(x1)), *j1 = (int)fmin(h - 1, ceil(y1));
        return;
    }
    jm_ellipse_sample(e, 72, pts);
    for (int k = 0; k < 72; k++) {
        double x, y;
        jm_camera_distort_pixel(cam, pts[2 * k], pts[2 * k + 1], &x, &y);
        x0 = fmin(x0, x), y0 = fmin(y0, y), x1 = fmax(x1, x), y1 = fmax(y1, y);
    }
    double m = 2 + 0.05 * e->a;
    *i0 = (int)fmax(0, floor(x0 - m)), *j0 = (int)fmax(0, floor(y0 - m));
    *i1 = (int)fmin(w - 1, ceil(x1 + m)), *j1 = (int)fmin(h - 1, ceil(y1 + m));
}

size_t jm_predict_raster(const jm_camera *cam, const jm_ellipse *e, unsigned char *mask, int w, int h, unsigned char value)
{
    if (!cam || jm_camera_is_pinhole(cam)) return jm_ellipse_raster(e, mask, w, h, (size_t)w, value);
    double C[9];
    jm_ellipse_to_point(e, C);
    int i0, j0, i1, j1;
    distorted_box(cam, e, w, h, &i0, &j0, &i1, &j1);
    size_t n = 0;
    for (int j = j0; j <= j1; j++)
        for (int i = i0; i <= i1; i++) {
            double u, v;
            jm_camera_undistort_pixel(cam, i + 0.5, j + 0.5, &u, &v);
            double val = conic_at(C, u, v);
            if (val < 0) mask[(size_t)j * w + i] = value, n++;
        }
    return n;
}

/* The ellipse where jm_predict_soft's ramp around e reaches zero. */
static jm_ellipse soft_reach(const jm_ellipse *e, double falloff)
{
    jm_ellipse big = *e;
    big.a *= 1 + falloff, big.b *= 1 + falloff;
    return big;
}

void jm_predict_soft(const jm_camera *cam, const jm_ellipse *e, double falloff, float *img, int w, int h)
{
    const jm_ellipse big = soft_reach(e, falloff);
    double C[9];
    jm_ellipse_to_point(e, C);
    int i0, j0, i1, j1;
    distorted_box(cam, &big, w, h, &i0, &j0, &i1, &j1);
    for (int j = j0; j <= j1; j++)
        for (int i = i0; i <= i1; i++) {
            double u = i + 0.5, v = j + 0.5;
            if (cam) jm_camera_undistort_pixel(cam, i + 0.5, j + 0.5, &u, &v);
            double rho2 = conic_at(C, u, v) + 1;
            double rho = sqrt(fmax(0, rho2));
            double val = rho <= 1 ? 1 : 1 - (rho - 1) / falloff;
            if (val > 0 && val > img[(size_t)j * w + i]) img[(size_t)j * w + i] = (float)val;
        }
}

/* A panel's quadrilateral (undistorted pixels) filled in the box i0..i1, j0..j1 of an image of row
 * stride `stride` whose pixel (i0, j0) is at buf (set to `value`) or at fbuf (set to 1); the box
 * of its edges' conics holds it. */
static void fill_quad(const jm_camera *cam, const jm_shape *sh, int i0, int j0, int i1, int j1, unsigned char *buf, float *fbuf, size_t stride,
                      unsigned char value)
{
    if (sh->nq != 4) return;
    for (int j = j0; j <= j1; j++)
        for (int i = i0; i <= i1; i++) {
            double u = i + 0.5, v = j + 0.5;
            if (cam && !jm_camera_is_pinhole(cam)) jm_camera_undistort_pixel(cam, i + 0.5, j + 0.5, &u, &v);
            if (!jm_shape_in_quad(sh, u, v)) continue;
            const size_t p = (size_t)(j - j0) * stride + (size_t)(i - i0);
            if (buf) buf[p] = value;
            else fbuf[p] = 1;
        }
}

void jm_predict_quad_raster(const double q[8], unsigned char *mask, int w, int h, size_t stride, unsigned char value)
{
    jm_shape sh;
    double x0 = q[0], x1 = q[0], y0 = q[1], y1 = q[1];
    for (int k = 1; k < 4; k++) x0 = fmin(x0, q[2 * k]), x1 = fmax(x1, q[2 * k]), y0 = fmin(y0, q[2 * k + 1]), y1 = fmax(y1, q[2 * k + 1]);
    const int i0 = (int)fmax(0, floor(x0)), j0 = (int)fmax(0, floor(y0)), i1 = (int)fmin(w - 1, ceil(x1)), j1 = (int)fmin(h - 1, ceil(y1));
    sh.n = 0, sh.nq = 4;
    memcpy(sh.quad, q, sizeof sh.quad);
    if (i1 >= i0 && j1 >= j0) fill_quad(NULL, &sh, i0, j0, i1, j1, mask + (size_t)j0 * stride + i0, NULL, stride, value);
}

/* The box in the distorted image of all the shape's conics (i1 < i0 when none is in view). */
static void shape_box(const jm_camera *cam, const jm_shape *sh, int w, int h, int *i0, int *j0, int *i1, int *j1)
{
    *i0 = w, *j0 = h, *i1 = -1, *j1 = -1;
    for (int k = 0; k < sh->n; k++) {
        int a0, b0, a1, b1;
        distorted_box(cam, &sh->e[k], w, h, &a0, &b0, &a1, &b1);
        if (a0 < *i0) *i0 = a0;
        if (b0 < *j0) *j0 = b0;
        if (a1 > *i1) *i1 = a1;
        if (b1 > *j1) *j1 = b1;
    }
}

size_t jm_predict_shape_raster(const jm_camera *cam, const jm_shape *sh, unsigned char *mask, int w, int h, unsigned char value)
{
    if (sh->n == 1) return jm_predict_raster(cam, &sh->e[0], mask, w, h, value);
    /* the conics overlap: raster them into a scratch box, then count each pixel once */
    int i0, j0, i1, j1;
    shape_box(cam, sh, w, h, &i0, &j0, &i1, &j1);
    if (i1 < i0 || j1 < j0) return 0;
    const int bw = i1 - i0 + 1, bh = j1 - j0 + 1;
    unsigned char *box = calloc((size_t)bw * bh, 1);
    int *lo = malloc(sizeof *lo * 2 * (size_t)bh), *hi = lo ? lo + bh : NULL; /* per row: the columns any conic's box covers */
    if (!box || !lo) { /* no scratch: straight into the mask, the count may repeat pixels */
        free(box), free(lo);
        size_t n = 0;
        for (int k = 0; k < sh->n; k++) n += jm_predict_raster(cam, &sh->e[k], mask, w, h, value);
        fill_quad(cam, sh, i0, j0, i1, j1, mask + (size_t)j0 * w + i0, NULL, (size_t)w, value);
        return n;
    }
    for (int j = 0; j < bh; j++) lo[j] = bw, hi[j] = -1;
    for (int k = 0; k < sh->n; k++) {
        int a0, b0, a1, b1;
        distorted_box(cam, &sh->e[k], w, h, &a0, &b0, &a1, &b1);
        for (int j = b0; j <= b1; j++) {
            if (a0 - i0 < lo[j - j0]) lo[j - j0] = a0 - i0;
            if (a1 - i0 > hi[j - j0]) hi[j - j0] = a1 - i0;
        }
        if (!cam || jm_camera_is_pinhole(cam)) {
            jm_ellipse e = sh->e[k];
            e.cx -= i0, e.cy -= j0;
            jm_ellipse_raster(&e, box, bw, bh, (size_t)bw, 1);
            continue;
        }
        double C[9];
        jm_ellipse_to_point(&sh->e[k], C);
        for (int j = b0; j <= b1; j++)
            for (int i = a0; i <= a1; i++) {
                double u, v;
                jm_camera_undistort_pixel(cam, i + 0.5, j + 0.5, &u, &v);
                if (conic_at(C, u, v) < 0) box[(size_t)(j - j0) * bw + (i - i0)] = 1;
            }
    }
    if (sh->nq == 4) { /* a panel: its inside, the whole box's rows */
        fill_quad(cam, sh, i0, j0, i1, j1, box, NULL, (size_t)bw, 1);
        for (int j = 0; j < bh; j++) lo[j] = 0, hi[j] = bw - 1;
    }
    size_t n = 0;
    for (int j = 0; j < bh; j++)
        for (int i = lo[j]; i <= hi[j]; i++)
            if (box[(size_t)j * bw + i]) mask[(size_t)(j + j0) * w + i + i0] = value, n++;
    free(box), free(lo);
    return n;
}

void jm_predict_shape_soft_box(const jm_camera *cam, const jm_shape *sh, double falloff, int w, int h, int box[4])
{
    for (int k = 0; k <= sh->n; k++) {
        int b[4];
        if (k < sh->n) {
            const jm_ellipse big = soft_reach(&sh->e[k], falloff);
            distorted_box(cam, &big, w, h, &b[0], &b[1], &b[2], &b[3]);
        } else if (sh->nq == 4) shape_box(cam, sh, w, h, &b[0], &b[1], &b[2], &b[3]);
        else break;
        if (b[2] < b[0] || b[3] < b[1]) continue;
        for (int c = 0; c < 2; c++) box[c] = b[c] < box[c] ? b[c] : box[c], box[c + 2] = b[c + 2] > box[c + 2] ? b[c + 2] : box[c + 2];
    }
}

void jm_predict_shape_soft(const jm_camera *cam, const jm_shape *sh, double falloff, float *img, int w, int h)
{
    for (int k = 0; k < sh->n; k++) jm_predict_soft(cam, &sh->e[k], falloff, img, w, h);
    if (sh->nq != 4) return;
    int i0, j0, i1, j1;
    shape_box(cam, sh, w, h, &i0, &j0, &i1, &j1);
    if (i1 >= i0 && j1 >= j0) fill_quad(cam, sh, i0, j0, i1, j1, NULL, img + (size_t)j0 * w + i0, (size_t)w, 0);
}
