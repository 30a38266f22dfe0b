#include "detect.h"

#include "../core/log.h"
#include "../core/numeric.h"
#include "glow.h"
#include "split.h"

#include "../io/srgb.h"
#include "../core/status.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define STREAK_RATIO 3 /* a blob this elongated is a streak (issue 17: compact highlights are within 3) */
#define GLOW_PASSES 3  /* detect, raise by the others' tails, detect again: three times */

/* The smaller and larger eigenvalues of the second moments of n points with these sums. */
static void moment_axes(double n, double sx, double sy, double sxx, double syy, double sxy, double *lmin, double *lmax)
{
    double mx = sx / n, my = sy / n, cxx = sxx / n - mx * mx, cyy = syy / n - my * my, cxy = sxy / n - mx * my;
    double h = sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy);
    *lmin = 0.5 * (cxx + cyy) - h, *lmax = 0.5 * (cxx + cyy) + h;
}

void jm_detection_free(jm_detection *d)
{
    if (!d) return;
    for (int i = 0; i < d->nblobs; i++) free(d->blobs[i].samples);
    free(d->blobs);
    free(d->mask);
    free(d->sharp);
    memset(d, 0, sizeof *d);
}

/* Resamples a closed polygon to n points evenly spaced along its perimeter, skipping the
 * parts that run along the image border (they are not highlight edges). */
static int resample(const double *poly, int np, int n, int W, int H, double *out)
{
    double per = 0;
    for (int i = 0; i < np; i++) {
        int j = (i + 1) % np;
        per += hypot(poly[2 * j] - poly[2 * i], poly[2 * j + 1] - poly[2 * i + 1]);
    }
    if (!(per > 0)) return 0;
    int k = 0;
    double step = per / n, pos = 0, next = 0;
    for (int i = 0; i < np && k < n; i++) {
        int j = (i + 1) % np;
        double x0 = poly[2 * i], y0 = poly[2 * i + 1], x1 = poly[2 * j], y1 = poly[2 * j + 1];
        double len = hypot(x1 - x0, y1 - y0);
        while (next <= pos + len && k < n) {
            double t = len > 0 ? (next - pos) / len : 0, x = x0 + t * (x1 - x0), y = y0 + t * (y1 - y0);
            if (x > 1.0 && y > 1.0 && x < W - 1.0 && y < H - 1.0) {
                out[2 * k] = x, out[2 * k + 1] = y;
                k++;
            } else {
                n--; /* a border sample: drop it */
            }
            next += step;
        }
        pos += len;
    }
    return k;
}

/* The measured edge of blob l whose threshold is capped in places: the crossings of the
 * threshold between two uncapped neighbours (a candidate and a non-candidate pixel) in and around
 * the blob's box, veins of darker diffuse inside a clipped highlight among them. One per angular
 * bin around (cx, cy), the one at the bin's median radius; *empty receives the bins without one.
 * Returns the count written to out (2 per point, COLMAP pixel convention). */
static int crossing_samples(const int *labels, const unsigned char *white, const float *Tp, const unsigned char *capped, int W, int H, int l,
                            int bx0, int by0, int bx1, int by1, double cx, double cy, int nbins, double *out, int *empty)
{
    int m = 2, x0 = bx0 - m < 0 ? 0 : bx0 - m, y0 = by0 - m < 0 ? 0 : by0 - m, x1 = bx1 + m >= W ? W - 1 : bx1 + m, y1 = by1 + m >= H ? H - 1 : by1 + m;
    size_t cap = 0, n = 0;
    double *pts = NULL;
    for (int pass = 0; pass < 2; pass++) {
        for (int y = y0; y <= y1; y++)
            for (int x = x0; x <= x1; x++) {
                size_t q = (size_t)y * W + x;
                if (labels[q] != l || capped[q] || white[q] < ceil(Tp[q])) continue;
                const int nx[4] = {x + 1, x - 1, x, x}, ny[4] = {y, y, y + 1, y - 1};
                for (int k = 0; k < 4; k++) {
                    if (nx[k] < 0 || ny[k] < 0 || nx[k] >= W || ny[k] >= H) continue;
                    size_t r = (size_t)ny[k] * W + nx[k];
                    if (capped[r] || white[r] >= ceil(Tp[r]) || (labels[r] && labels[r] != l)) continue;
                    if (pass) pts[2 * n] = 0.5 * (x + nx[k]) + 0.5, pts[2 * n + 1] = 0.5 * (y + ny[k]) + 0.5;
                    n++;
                }
            }
        if (pass || !n) break;
        cap = n, n = 0;
        if (!(pts = malloc(sizeof *pts * 2 * cap))) return 0;
    }
    int got = 0;
    *empty = nbins;
    double *r = malloc(sizeof *r * (n ? n : 1));
    size_t *idx = malloc(sizeof *idx * (n ? n : 1));
    for (int bin = 0; r && idx && bin < nbins; bin++) {
        size_t k = 0;
        for (size_t i = 0; i < n; i++) {
            double a = atan2(pts[2 * i + 1] - cy, pts[2 * i] - cx);
            int bi = (int)floor((a + M_PI) / (2 * M_PI) * nbins);
            if (bi >= nbins) bi = nbins - 1;
            if (bi == bin) r[k] = hypot(pts[2 * i] - cx, pts[2 * i + 1] - cy), idx[k++] = i;
        }
        if (!k) continue;
        /* the median radius's point */
        for (size_t i = 1; i < k; i++)
            for (size_t j = i; j > 0 && r[j - 1] > r[j]; j--) {
                double t = r[j]; r[j] = r[j - 1], r[j - 1] = t;
                size_t u = idx[j]; idx[j] = idx[j - 1], idx[j - 1] = u;
            }
        out[2 * got] = pts[2 * idx[k / 2]], out[2 * got + 1] = pts[2 * idx[k / 2] + 1];
        got++, (*empty)--;
    }
    free(r), free(idx), free(pts);
    return got;
}

/* Blob l's pixels in the w x h box at (x0, y0) into mask, less its clipped pixels (capped 1, and
 * blind 3) outside ellipse e, and less what that leaves unconnected to the part inside e; and the
 * blind pixels inside e connected to it, which the frame cannot tell from the highlight around
 * them. */
static int trimmed_mask(unsigned char *mask, const int *labels, const unsigned char *capped, int W, int l, int x0, int y0, int w, int h,
                        const jm_ellipse *e)
{
    const size_t n = (size_t)w * h;
    unsigned char *keep = calloc(n, 1);
    int *stack = malloc(sizeof *stack * n);
    if (!keep || !stack) {
        free(keep), free(stack);
        return jm_nomem("detect");
    }
    size_t top = 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            size_t q = (size_t)(y0 + y) * W + x0 + x;
            int in_e = jm_ellipse_has_point(e, x0 + x + 0.5, y0 + y + 0.5);
            if (labels[q] != l && !(capped[q] == 3 && in_e)) continue;
            if ((capped[q] & 1) && !in_e) continue;
            keep[(size_t)y * w + x] = 1;
            if (in_e && labels[q] == l) keep[(size_t)y * w + x] = 2, stack[top++] = y * w + x;
        }
    while (top) { /* reach from the blob's part inside the ellipse (blind pixels only where they touch it) */
        int p = stack[--top], x = p % w, y = p / w;
        const int nx[4] = {x + 1, x - 1, x, x}, ny[4] = {y, y, y + 1, y - 1};
        for (int k = 0; k < 4; k++)
            if (nx[k] >= 0 && ny[k] >= 0 && nx[k] < w && ny[k] < h && keep[(size_t)ny[k] * w + nx[k]] == 1)
                keep[(size_t)ny[k] * w + nx[k]] = 2, stack[top++] = ny[k] * w + nx[k];
    }
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            if (keep[(size_t)y * w + x] == 2) mask[(size_t)(y0 + y) * W + x0 + x] = 255;
    free(keep), free(stack);
    return JM_OK;
}

/* Blob l's pixels (its box x0, y0, w, h) into mask, less its parts thinner than 2 radius + 1 (an
 * opening, over the box grown by the radius so that only the frame's edge does not erode): clipped
 * bright texture that runs out of a highlight along veins. */
static int opened_mask(unsigned char *mask, const int *labels, int W, int H, int l, int x0, int y0, int w, int h, int radius)
{
    int ax = x0 - radius - 1 < 0 ? 0 : x0 - radius - 1, ay = y0 - radius - 1 < 0 ? 0 : y0 - radius - 1;
    int bx = x0 + w + radius + 1 > W ? W : x0 + w + radius + 1, by = y0 + h + radius + 1 > H ? H : y0 + h + radius + 1;
    jm_image sub;
    int rc = jm_image_alloc(&sub, bx - ax, by - ay, 1);
    if (rc) return rc;
    for (int y = ay; y < by; y++)
        for (int x = ax; x < bx; x++) sub.data[(size_t)(y - ay) * sub.stride + x - ax] = labels[(size_t)y * W + x] == l ? 255 : 0;
    if (!(rc = jm_cv_open(&sub, radius)))
        for (int y = ay; y < by; y++)
            for (int x = ax; x < bx; x++)
                if (sub.data[(size_t)(y - ay) * sub.stride + x - ax] && labels[(size_t)y * W + x] == l) mask[(size_t)y * W + x] = 255;
    jm_image_free(&sub);
    return rc;
}

/* Drops blob l's contour samples that lie within 2 px of another label (on a cut between split
 * parts: not highlight edges); flags the blob as cut if it had any. */
static void drop_cut_samples(jm_blob *b, const int *labels, int W, int H, int l)
{
    int kept = 0;
    for (int k = 0; k < b->nsamples; k++) {
        int px = (int)b->samples[2 * k], py = (int)b->samples[2 * k + 1], cut = 0;
        for (int dy = -2; dy <= 2 && !cut; dy++)
            for (int dx = -2; dx <= 2 && !cut; dx++) {
                int x = px + dx, y = py + dy;
                if (x < 0 || y < 0 || x >= W || y >= H) continue;
                int lab = labels[(size_t)y * W + x];
                cut = lab != 0 && lab != l;
            }
        if (!cut) b->samples[2 * kept] = b->samples[2 * k], b->samples[2 * kept + 1] = b->samples[2 * k + 1], kept++;
        else b->cut = 1;
    }
    b->nsamples = kept;
}

/* IoU of blob l (less its clipped pixels outside e when trimmed) and ellipse e, within the blob's
 * box grown by the ellipse's. */
static double ellipse_iou(const jm_blob *b, const jm_ellipse *e, const int *labels, const unsigned char *capped, int W, int H, int l, int trim)
{
    double ex0, ey0, ex1, ey1;
    jm_ellipse_bbox(e, &ex0, &ey0, &ex1, &ey1);
    int qx0 = (int)fmax(0, fmin(b->x0, floor(ex0))), qy0 = (int)fmax(0, fmin(b->y0, floor(ey0)));
    int qx1 = (int)fmin(W - 1, fmax(b->x0 + b->w - 1, ceil(ex1))), qy1 = (int)fmin(H - 1, fmax(b->y0 + b->h - 1, ceil(ey1)));
    long inter = 0, uni = 0;
    for (int y = qy0; y <= qy1; y++)
        for (int x = qx0; x <= qx1; x++) {
            size_t q = (size_t)y * W + x;
            int in_e = jm_ellipse_has_point(e, x + 0.5, y + 0.5), in_b = labels[q] == l && !(trim && (capped[q] & 1) && !in_e);
            in_b |= trim && capped[q] == 3 && in_e; /* blind: could be either, so not against the fit */
            inter += in_b & in_e, uni += in_b | in_e;
        }
    return uni ? (double)inter / uni : 0;
}

/* Measures, fits and records one blob (the pixels labelled `l` inside the box), and adds it to the mask. */
static int build_blob(jm_detection *out, const int *labels, const unsigned char *white, const float *Tp, const unsigned char *capped, int W,
                      int H, int l, int bx0, int by0, int bx1, int by1, int clip, double drop, const jm_camera *cam, const jm_detect_opts *o)
{
    long area = 0, sx = 0, sy = 0, sv = 0, nsat = 0, ncapped = 0;
    double sxx = 0, syy = 0, sxy = 0;
    int x0 = W, y0 = H, x1 = -1, y1 = -1, maxv = 0;
    for (int y = by0; y <= by1; y++)
        for (int x = bx0; x <= bx1; x++) {
            if (labels[(size_t)y * W + x] != l) continue;
            int v = white[(size_t)y * W + x];
            area++, sx += x, sy += y, sv += v, ncapped += capped[(size_t)y * W + x] != 0;
            sxx += (double)x * x, syy += (double)y * y, sxy += (double)x * y;
            if (v > maxv) maxv = v;
            if (v >= clip - 1) nsat++;
            if (x < x0) x0 = x;
            if (y < y0) y0 = y;
            if (x > x1) x1 = x;
            if (y > y1) y1 = y;
        }
    if (!area) return JM_OK;
    jm_blob *b = &out->blobs[out->nblobs];
    b->area = (int)area;
    b->cx = (double)sx / area + 0.5, b->cy = (double)sy / area + 0.5;
    b->x0 = x0, b->y0 = y0, b->w = x1 - x0 + 1, b->h = y1 - y0 + 1;
    b->mean_v = (double)sv / area, b->max_v = maxv;
    b->saturated_frac = (double)nsat / area;
    b->edge_drop = drop;
    b->border = x0 == 0 || y0 == 0 || x1 == W - 1 || y1 == H - 1;
    /* samples along the blob's free edge, in the original image: a compact highlight is convex,
     * and its hull steps over the notches noise leaves in its edge; a streak may be curved, and a
     * hull would bridge its bend and ride over its ragged sides (1.5 px too wide on
     * dev_tube_laminate): its pixel sides instead */
    double lmin, lmax, *edge = NULL;
    moment_axes((double)area, (double)sx, (double)sy, sxx, syy, sxy, &lmin, &lmax);
    const int streak = !(lmin > 0) || lmax >= STREAK_RATIO * STREAK_RATIO * lmin;
    int nedge = 0;
    int rc = jm_cv_outer_contour(labels, W, H, l, b->x0, b->y0, b->w, b->h, streak ? JM_OUTLINE_SIDES : JM_OUTLINE_HULL, &edge, &nedge);
    if (rc) return rc;
    b->samples = malloc(2 * sizeof(double) * (size_t)(o->samples > 6 ? o->samples : 6));
    b->nsamples = (edge && b->samples) ? resample(edge, nedge, o->samples, W, H, b->samples) : 0;
    free(edge);
    int nclip = 0;
    if (ncapped && b->samples) { /* its measured edge instead: the outline runs through clipped parts */
        b->nsamples = crossing_samples(labels, white, Tp, capped, W, H, l, b->x0, b->y0, b->x0 + b->w - 1, b->y0 + b->h - 1, b->cx, b->cy,
                                       o->samples, b->samples, &nclip);
        if (b->nsamples < 3) { /* no measured edge: clipped texture in a glow, not a highlight's outline */
            jm_debug("detect: blob of %ld px at (%.0f, %.0f): rejected, clipped with no measured edge", area, b->cx, b->cy);
            free(b->samples);
            memset(b, 0, sizeof *b);
            out->rejected++;
            return JM_OK;
        }
    }
    drop_cut_samples(b, labels, W, H, l);
    b->free_frac = (double)b->nsamples / o->samples;
    b->clip_frac = (double)nclip / o->samples;
    jm_ellipse ed;
    /* a blob whose edge is partly clipped is fitted to its measured part when enough of it is */
    b->fit_ok = b->nsamples >= 6 && b->free_frac >= (nclip ? 0.2 : 0.5) && jm_ellipse_fit(b->samples, b->nsamples, &ed, NULL) == JM_OK;
    const int trim = b->fit_ok && ncapped; /* then its clipped pixels outside that ellipse are not specular */
    if (b->fit_ok) {
        b->fit_iou = ellipse_iou(b, &ed, labels, capped, W, H, l, trim);
        /* the model's geometry: undistorted samples and their ellipse */
        if (cam)
            for (int k = 0; k < b->nsamples; k++)
                jm_camera_undistort_pixel(cam, b->samples[2 * k], b->samples[2 * k + 1], &b->samples[2 * k], &b->samples[2 * k + 1]);
        b->fit_ok = jm_ellipse_fit(b->samples, b->nsamples, &b->ellipse, NULL) == JM_OK && b->fit_iou >= o->min_fit_iou &&
                    b->ellipse.a <= o->max_axis_ratio * b->ellipse.b;
    }
    /* the mask; a trimmed blob loses its clipped pixels outside the ellipse (unless clipped far
     * above the specular level: another highlight merged into it), and what that cuts off it */
    if (trim && b->fit_ok) {
        int rc2 = trimmed_mask(out->mask, labels, capped, W, l, b->x0, b->y0, b->w, b->h, &ed);
        if (rc2) return rc2;
    } else if (ncapped) {
        /* clipped, and too little of its edge measured to fit: its runs thinner than its minor
         * semi-axis (of its moments, 2 sqrt(lmin)) go; an opening by a disc of half that keeps an
         * ellipse whole */
        double lmin, lmax;
        moment_axes((double)area, (double)sx, (double)sy, sxx, syy, sxy, &lmin, &lmax);
        int rc2 = opened_mask(out->mask, labels, W, H, l, b->x0, b->y0, b->w, b->h, (int)lround(sqrt(fmax(0, lmin))));
        if (rc2) return rc2;
    } else {
        for (int y = b->y0; y < b->y0 + b->h; y++)
            for (int x = b->x0; x < b->x0 + b->w; x++)
                if (labels[(size_t)y * W + x] == l) out->mask[(size_t)y * W + x] = 255;
    }
    out->nblobs++;
    return JM_OK;
}

static int cmp_blob(const void *a, const void *b)
{
    const jm_blob *x = a, *y = b;
    if (x->area != y->area) return (y->area > x->area) - (y->area < x->area);
    if (x->y0 != y->y0) return (x->y0 > y->y0) - (x->y0 < y->y0);
    return (x->x0 > y->x0) - (x->x0 < y->x0);
}

void jm_whiteness_box(const jm_image *bgr, const int box[4], unsigned char *white)
{
    for (int y = box[1]; y <= box[3]; y++) {
        const unsigned char *p = bgr->data + (size_t)y * bgr->stride + 3 * (size_t)box[0];
        unsigned char *wr = white + (size_t)y * bgr->width;
        for (int x = box[0]; x <= box[2]; x++, p += 3) {
            unsigned char mn = p[0] < p[1] ? p[0] : p[1];
            wr[x] = p[2] < mn ? p[2] : mn;
        }
    }
}

void jm_whiteness(const jm_image *bgr, unsigned char *white)
{
    const int all[4] = {0, 0, bgr->width - 1, bgr->height - 1};
    jm_whiteness_box(bgr, all, white);
}

/* A frame's per-pixel threshold: a pixel with a diffuse level d (linear) has threshold
 * max(min(srgb(d + add), cap), floor), every other pixel T. */
typedef struct {
    const float *diffuse_lin;
    double T, cap, floor, add;
} thresholds_t;

static float threshold_at(const thresholds_t *th, size_t q)
{
    double t = th->T;
    if (th->diffuse_lin && isfinite(th->diffuse_lin[q])) {
        t = jm_linear_to_srgb(th->diffuse_lin[q] + th->add);
        if (t > th->cap) t = th->cap;
        t = fmax(t, th->floor);
    }
    return (float)t;
}

/* Whether jm_linear_to_srgb(x) > y, for ylin = jm_srgb_to_linear(y): compared in linear radiance
 * (no power function) unless x is within 1e-9 of ylin, where the exact comparison decides (the
 * round trip of the two conversions is within 1e-13 of a code). */
static int srgb_above(double x, double y, double ylin)
{
    if (y >= 255) return 0;
    if (y <= 0) return y < 0 || x > 0;
    const double d = x - ylin, tol = 1e-9 * ylin;
    return d > tol ? 1 : d < -tol ? 0 : jm_linear_to_srgb(x) > y;
}

/* Whiteness min(B, G, R) of every pixel into white, the frame's threshold parameters into th (each
 * pixel's threshold: threshold_at), and the candidates (whiteness at or above the threshold where
 * the HSV saturation is low enough: 255 (max - min) <= saturation_max max, in integers) into cand;
 * the frame's threshold and diffuse level into out, the clip level into *clip. With diffuse_lin
 * (NAN where unknown) a pixel's threshold is its diffuse level plus gain x specular_radiance,
 * capped like the frame's; capped[p] says the cap applied (1; 2 where even the lower bound nearly
 * reaches the level; 3, blind, where it is less than half the level: not a candidate, see
 * add_enclosed_blind). The comparisons are made in linear radiance (srgb_above): the same
 * candidates as comparing each pixel's threshold, without a power function per pixel. */
static void threshold_frame(const jm_image *bgr, const jm_detect_opts *o, const float *diffuse_lin, double gain, unsigned char *white,
                            unsigned char *gated, jm_image *cand, thresholds_t *th, unsigned char *capped, jm_detection *out, int *clip)
{
    const int W = bgr->width, H = bgr->height;
    const size_t N = (size_t)W * H;
    long hist[256] = {0};
    const int smax = (int)o->saturation_max;
    for (int y = 0; y < H; y++) { /* the whiteness computed in the same pass */
        const unsigned char *p = bgr->data + (size_t)y * bgr->stride;
        unsigned char *wr = white + (size_t)y * W;
        unsigned char *gr = gated + (size_t)y * W;
        for (int x = 0; x < W; x++, p += 3) {
            int mn = p[0] < p[1] ? p[0] : p[1], mx = p[0] > p[1] ? p[0] : p[1];
            if (p[2] < mn) mn = p[2];
            if (p[2] > mx) mx = p[2];
            wr[x] = (unsigned char)mn;
            gr[x] = 255 * (mx - mn) <= smax * mx ? (unsigned char)mn : 0;
            hist[mn]++;
        }
    }
    int c;
    for (c = 255; c > 0 && !hist[c]; c--) {}
    *clip = c;
    long acc = 0;
    int diffuse = 0; /* whiteness at diffuse_percentile */
    while (diffuse < 255 && (acc += hist[diffuse]) < (long)((double)N * o->diffuse_percentile / 100)) diffuse++;
    double T = jm_linear_to_srgb(jm_srgb_to_linear(diffuse) + o->specular_radiance);
    T = fmin(T, c - o->value_margin); /* contrast adaptation for globally bright frames */
    T = fmax(T, o->value_floor);
    out->threshold = T, out->diffuse_w = diffuse;
    const double cap = c - o->value_margin, vf = o->value_floor, add = gain * o->specular_radiance, cap_lin = jm_srgb_to_linear(cap);
    *th = (thresholds_t){diffuse_lin, T, cap, vf, add};
    double lin[256];
    jm_srgb_to_linear_table(lin);
    const double Tc = ceil(T), capt = fmax(cap, vf);
    for (size_t q = 0; q < N; q++) {
        capped[q] = 0;
        const int g = gated[q];
        if (!diffuse_lin || !isfinite(diffuse_lin[q])) {
            cand->data[q] = g >= Tc ? 255 : 0;
            continue;
        }
        const double x = diffuse_lin[q] + add;
        if (srgb_above(x, cap, cap_lin)) { /* the threshold is the cap */
            capped[q] = white[q] >= cap && lin[white[q]] - diffuse_lin[q] >= 0.9 * gain * o->specular_radiance ? 2 : 1;
            cand->data[q] = g >= capt ? 255 : 0;
        } else {
            cand->data[q] = g >= vf && !srgb_above(x, g, lin[g]) ? 255 : 0;
        }
        /* blind: clipped where the map leaves less than half the specular level of headroom (a
         * white square clipped in most views, diffuse light alone): the pixel's residual, a lower
         * bound, tells little of a highlight, so it joins only the highlights around it
         * (add_enclosed_blind) */
        if (capped[q] == 1 && lin[white[q]] - diffuse_lin[q] < 0.5 * gain * o->specular_radiance) capped[q] = 3, cand->data[q] = 0;
    }
}

/* Which OCC_CELL x OCC_CELL cells of m hold a set pixel (row-major, ceil(W / cell) per row),
 * among the cells that meet region r (x0, y0, x1, y1 inclusive); the others read as empty. */
#define OCC_CELL 16
static unsigned char *occupancy(const jm_image *m, int cell, const int r[4])
{
    const int cw = (m->width + cell - 1) / cell, ch = (m->height + cell - 1) / cell;
    const int x0 = r[0] / cell * cell, x1 = (r[2] / cell + 1) * cell < m->width ? (r[2] / cell + 1) * cell : m->width;
    const int y1 = (r[3] / cell + 1) * cell < m->height ? (r[3] / cell + 1) * cell : m->height;
    unsigned char *occ = calloc((size_t)cw * ch + 1, 1);
    for (int y = r[1] / cell * cell; occ && y < y1; y++) {
        const unsigned char *row = m->data + (size_t)y * m->stride;
        for (int x = x0; x < x1; x++)
            if (row[x]) occ[(size_t)(y / cell) * cw + x / cell] = 1;
    }
    return occ;
}

/* Whether a cell of occ (occupancy) meets box b (x0, y0, x1, y1 inclusive) grown by g. */
static int occupied(const unsigned char *occ, int W, int H, int cell, const int b[4], int g)
{
    const int cw = (W + cell - 1) / cell;
    const int a0 = (b[0] - g > 0 ? b[0] - g : 0) / cell, a1 = (b[2] + g < W - 1 ? b[2] + g : W - 1) / cell;
    const int c0 = (b[1] - g > 0 ? b[1] - g : 0) / cell, c1 = (b[3] + g < H - 1 ? b[3] + g : H - 1) / cell;
    for (int c = c0; c <= c1; c++)
        for (int a = a0; a <= a1; a++)
            if (occ[(size_t)c * cw + a]) return 1;
    return 0;
}

/* Box b (x0, y0, x1, y1 inclusive) grown by g, clipped to the W x H frame, and its area. */
static void grow_box(int b[4], int g, int W, int H)
{
    b[0] = b[0] - g > 0 ? b[0] - g : 0, b[1] = b[1] - g > 0 ? b[1] - g : 0;
    b[2] = b[2] + g < W - 1 ? b[2] + g : W - 1, b[3] = b[3] + g < H - 1 ? b[3] + g : H - 1;
}

static double box_area(const int b[4]) { return (double)(b[2] - b[0] + 1) * (b[3] - b[1] + 1); }

/* The closing of cand by R, evaluated at the blind pixels (capped 3, all within the box bb: x0,
 * y0, x1, y1 inclusive) and set there. A pixel's closing depends only on the pixels within 2R of
 * it, so it is computed on crops: each group of blind pixels' box grown by 2R (the frame's edge,
 * where a crop meets it, is the frame's), or the box of all blind pixels when those crops would
 * cover more; the same pixels as one closing of the frame (a few white squares of a 1920 x 1080
 * frame: 60 ms a frame before). The groups are labelled in bb, and the frame is read only within
 * 2R of it. */
static int close_at_blind(jm_image *cand, const unsigned char *capped, const int bb[4], int R)
{
    const int W = cand->width, H = cand->height, bw = bb[2] - bb[0] + 1, bh = bb[3] - bb[1] + 1;
    jm_image seen;
    int *labels = NULL, nl = 0, rc = jm_image_alloc(&seen, bw, bh, 1);
    for (int y = 0; y < bh && !rc; y++)
        for (int x = 0; x < bw; x++) seen.data[(size_t)y * bw + x] = capped[(size_t)(bb[1] + y) * W + bb[0] + x] == 3 ? 255 : 0;
    if (!rc) rc = jm_cv_components(&seen, 8, &labels, &nl);
    jm_image_free(&seen);
    int(*box)[5] = rc ? NULL : malloc(sizeof *box * (size_t)(nl + 1)); /* x0, y0, x1, y1 (inclusive), a crop; box[nl]: all */
    int U[4] = {bb[0], bb[1], bb[2], bb[3]}, reach[4] = {bb[0], bb[1], bb[2], bb[3]}; /* what the crops and the occupancy read */
    grow_box(U, 2 * R, W, H), grow_box(reach, R, W, H);
    const int uw = U[2] - U[0] + 1;
    unsigned char *orig = rc ? NULL : malloc((size_t)uw * (U[3] - U[1] + 1)), *occ = rc ? NULL : occupancy(cand, OCC_CELL, reach);
    if (!rc && (!box || !orig || !occ)) rc = jm_nomem("detect");
    for (int l = 0; l <= nl && !rc; l++) box[l][0] = W, box[l][1] = H, box[l][2] = box[l][3] = -1, box[l][4] = 1;
    for (int y = 0; y < bh && !rc; y++)
        for (int x = 0; x < bw; x++) {
            const int l = labels[(size_t)y * bw + x], X = bb[0] + x, Y = bb[1] + y;
            if (!l) continue;
            box[l][0] = X < box[l][0] ? X : box[l][0], box[l][1] = Y < box[l][1] ? Y : box[l][1];
            box[l][2] = X > box[l][2] ? X : box[l][2], box[l][3] = Y;
        }
    /* the crops: each group's box grown by 2R, clipped to the frame; a group without a candidate
     * within R of its box has none (a closing is within the dilation by R), and no crop */
    double each = 0;
    int used = 0;
    for (int l = 1; l < nl && !rc; l++) {
        if (!(box[l][4] = occupied(occ, W, H, OCC_CELL, box[l], R))) continue;
        for (int k = 0; k < 2; k++) box[nl][k] = used && box[nl][k] < box[l][k] ? box[nl][k] : box[l][k];
        for (int k = 2; k < 4; k++) box[nl][k] = used && box[nl][k] > box[l][k] ? box[nl][k] : box[l][k];
        used++;
        grow_box(box[l], 2 * R, W, H);
        each += box_area(box[l]);
    }
    free(occ);
    if (!rc && used) grow_box(box[nl], 2 * R, W, H);
    for (int y = U[1]; y <= U[3] && !rc && used; y++) memcpy(orig + (size_t)(y - U[1]) * uw, cand->data + (size_t)y * W + U[0], (size_t)uw);
    const int one = used && each >= box_area(box[nl]); /* one crop of every blind pixel */
    for (int l = one ? nl : 1; l < (one ? nl + 1 : nl) && !rc && used; l++) {
        if (!box[l][4]) continue;
        const int x0 = box[l][0], y0 = box[l][1], w = box[l][2] - x0 + 1, h = box[l][3] - y0 + 1;
        jm_image sub;
        if ((rc = jm_image_alloc(&sub, w, h, 1))) break;
        for (int y = 0; y < h; y++) memcpy(sub.data + (size_t)y * sub.stride, orig + (size_t)(y0 + y - U[1]) * uw + (x0 - U[0]), (size_t)w);
        if (!(rc = jm_cv_close(&sub, R)))
            for (int y = 0; y < h; y++)
                for (int x = 0; x < w; x++) {
                    const size_t q = (size_t)(y0 + y) * W + x0 + x;
                    if (capped[q] == 3 && (one || labels[(size_t)(y0 + y - bb[1]) * bw + (x0 + x - bb[0])] == l) && sub.data[(size_t)y * sub.stride + x])
                        cand->data[q] = 255;
                }
        jm_image_free(&sub);
    }
    free(labels), free(box), free(orig);
    return rc;
}

/* The blind pixels (threshold_frame) that lie inside highlights: where a closing of the other
 * candidates by the blind regions' own size covers them (the white squares of a checkerboard
 * under a highlight, between the dark squares the highlight lights measurably). The size is the
 * 90th percentile of the blind pixels' distance to the nearest pixel that is not blind (half a
 * square), at most a twentieth of the frame's width. Blind pixels so added at a highlight's rim
 * are trimmed to its fitted outline (trimmed_mask). (Each blind region judged by its own
 * surroundings instead merged dev_checker_floor's bulb and tube through the white squares
 * between them, and their rims' sharp edges rejected the blob in 20 of 30 frames.) The distances
 * are measured in the blind pixels' box grown by a pixel: every pixel outside it is not blind, so
 * each blind pixel's nearest one is in that box, its ring at the latest. */
static int add_enclosed_blind(jm_image *cand, const unsigned char *capped, int W, int H)
{
    size_t nb = 0;
    int bb[4] = {W, H, -1, -1};
    for (int y = 0; y < H; y++) { /* the blind pixels' count and box; most rows have none */
        const unsigned char *r = capped + (size_t)y * W, *p = memchr(r, 3, (size_t)W);
        for (int x = p ? (int)(p - r) : W; x < W; x++)
            if (r[x] == 3) {
                nb++;
                bb[0] = x < bb[0] ? x : bb[0], bb[2] = x > bb[2] ? x : bb[2];
                bb[1] = y < bb[1] ? y : bb[1], bb[3] = y;
            }
    }
    if (!nb) return JM_OK;
    int D[4] = {bb[0], bb[1], bb[2], bb[3]};
    grow_box(D, 1, W, H);
    const int dw = D[2] - D[0] + 1, dh = D[3] - D[1] + 1;
    jm_image seen;
    float *dist = malloc(sizeof *dist * (size_t)dw * dh);
    double *d = malloc(sizeof *d * nb);
    int rc = dist && d ? jm_image_alloc(&seen, dw, dh, 1) : jm_nomem("detect");
    if (rc) {
        free(dist), free(d);
        return rc;
    }
    for (int y = 0; y < dh; y++)
        for (int x = 0; x < dw; x++) seen.data[(size_t)y * dw + x] = capped[(size_t)(D[1] + y) * W + D[0] + x] == 3 ? 0 : 255;
    if (!(rc = jm_cv_distance_to(&seen, dist))) {
        size_t k = 0;
        for (size_t q = 0; q < (size_t)dw * dh; q++)
            if (!seen.data[q]) d[k++] = dist[q];
        int R = (int)ceil(fmin(jm_quantile(d, k, 0.9), W / 20.0));
        if (R >= 1) rc = close_at_blind(cand, capped, bb, R);
    }
    jm_image_free(&seen);
    free(dist), free(d);
    return rc;
}

/* Per-label area, box, whiteness sum and maximum (the latter two for labels of a usable size). */
typedef struct {
    long area, sv;
    int x0, y0, x1, y1, maxv;
    double rise; /* the most a pixel rises above its threshold */
    long ncapped, measured; /* pixels whose threshold is capped; uncapped ones at or above it */
    long mapped;            /* pixels measured against the plane's diffuse map */
} label_stats;

/* Each label's box, area and whiteness statistics into st; for the labels of a usable size, their
 * pixels' thresholds (threshold_at) into Tp in and around their boxes, the only pixels that the
 * tests of a label read (edge_drop's ring of 3 px, crossing_samples' 2 px and their neighbours). */
#define TP_MARGIN 3
static void label_stats_compute(const int *labels, int nl, const unsigned char *white, const thresholds_t *th, float *Tp,
                                const unsigned char *capped, const float *diffuse, int W, int H, const jm_detect_opts *o, label_stats *st)
{
    const size_t N = (size_t)W * H;
    for (int l = 0; l < nl; l++) st[l].x0 = W, st[l].y0 = H, st[l].x1 = -1, st[l].y1 = -1, st[l].rise = -INFINITY;
    for (int y = 0; y < H; y++) {
        const int *lr = labels + (size_t)y * W;
        for (int x = 0; x < W; x++) {
            int l = lr[x];
            if (!l) continue;
            label_stats *s = &st[l];
            s->area++;
            if (x < s->x0) s->x0 = x;
            if (x > s->x1) s->x1 = x;
            if (y < s->y0) s->y0 = y;
            s->y1 = y;
        }
    }
    for (int l = 1; l < nl; l++) {
        label_stats *s = &st[l];
        if (s->area < o->min_area || s->area > o->max_area_frac * (double)N) continue;
        /* the thresholds that this label's tests read: its box and TP_MARGIN px around it */
        for (int y = s->y0 - TP_MARGIN < 0 ? 0 : s->y0 - TP_MARGIN; y <= s->y1 + TP_MARGIN && y < H; y++)
            for (int x = s->x0 - TP_MARGIN < 0 ? 0 : s->x0 - TP_MARGIN; x <= s->x1 + TP_MARGIN && x < W; x++)
                Tp[(size_t)y * W + x] = threshold_at(th, (size_t)y * W + x);
        for (int y = s->y0; y <= s->y1; y++)
            for (int x = s->x0; x <= s->x1; x++) {
                if (labels[(size_t)y * W + x] != l) continue;
                int v = white[(size_t)y * W + x];
                s->sv += v;
                if (v > s->maxv) s->maxv = v;
                if (v - Tp[(size_t)y * W + x] > s->rise) s->rise = v - Tp[(size_t)y * W + x];
                if (diffuse && isfinite(diffuse[(size_t)y * W + x])) s->mapped++;
                if (capped[(size_t)y * W + x]) s->ncapped++;
                else s->measured += v >= ceil(Tp[(size_t)y * W + x]);
            }
    }
}

/* Edge test: how far the whiteness in a 3-pixel ring outside label l lies below its threshold, on average. */
static int edge_drop(const int *labels, const unsigned char *white, int W, int H, int l, const label_stats *s, const float *Tp, double *drop)
{
    int m = 3, rx0 = s->x0 - m < 0 ? 0 : s->x0 - m, ry0 = s->y0 - m < 0 ? 0 : s->y0 - m;
    int rx1 = s->x1 + m >= W ? W - 1 : s->x1 + m, ry1 = s->y1 + m >= H ? H - 1 : s->y1 + m;
    jm_image sub;
    int rc = jm_image_alloc(&sub, rx1 - rx0 + 1, ry1 - ry0 + 1, 1);
    if (rc) return rc;
    for (int y = ry0; y <= ry1; y++)
        for (int x = rx0; x <= rx1; x++)
            sub.data[(size_t)(y - ry0) * sub.stride + (x - rx0)] = labels[(size_t)y * W + x] == l ? 255 : 0;
    if ((rc = jm_cv_dilate(&sub, m))) {
        jm_image_free(&sub);
        return rc;
    }
    double rs = 0;
    long rn = 0;
    for (int y = ry0; y <= ry1; y++)
        for (int x = rx0; x <= rx1; x++)
            if (sub.data[(size_t)(y - ry0) * sub.stride + (x - rx0)] && labels[(size_t)y * W + x] != l)
                rs += Tp[(size_t)y * W + x] - white[(size_t)y * W + x], rn++;
    jm_image_free(&sub);
    *drop = rn ? rs / (double)rn : 0;
    return JM_OK;
}

/* The pixel count and moment sums (n, x, y, xx, yy, xy) of label l's pixels in label s's box. */
static void label_sums(const int *labels, int W, int l, const label_stats *s, double m[6])
{
    memset(m, 0, 6 * sizeof *m);
    for (int y = s->y0; y <= s->y1; y++)
        for (int x = s->x0; x <= s->x1; x++)
            if (labels[(size_t)y * W + x] == l) m[0]++, m[1] += x, m[2] += y, m[3] += (double)x * x, m[4] += (double)y * y, m[5] += (double)x * y;
}

/* The axis ratio of label l's pixels (square root of its moments' eigenvalue ratio). */
static double axis_ratio(const int *labels, int W, int l, const label_stats *s)
{
    double m[6], lmin, lmax;
    label_sums(labels, W, l, s, m);
    if (m[0] < 2) return 1;
    moment_axes(m[0], m[1], m[2], m[3], m[4], m[5], &lmin, &lmax);
    return lmin > 0 ? sqrt(lmax / lmin) : INFINITY;
}

/* Label l of a usable size: rejected (flat top, or a sharp edge), or split at concavities into
 * parts that each become a blob. *next_label is the first label free for split parts. */
static int detect_label(jm_detection *out, int *labels, const unsigned char *white, const float *Tp, const unsigned char *capped, int W, int H,
                        int l, const label_stats *s, int clip, int *next_label, const jm_camera *cam, const jm_detect_opts *o)
{
    const int cx = (s->x0 + s->x1) / 2, cy = (s->y0 + s->y1) / 2;
    if (s->rise < o->min_core_rise) {
        jm_debug("detect: blob of %ld px at (%d, %d): rejected, its core rises %.1f above its level (flat)", s->area, cx, cy, s->rise);
        return out->rejected++, JM_OK;
    }
    /* clipped where the specular level is not measurable, and nowhere measured above it: only a
     * lower bound below the specular level (bright texture clipping in a highlight's glow) */
    if (s->ncapped && s->measured < 10 && s->measured < 0.02 * (double)s->area) {
        jm_debug("detect: blob of %ld px at (%d, %d): rejected, %ld px clipped and %ld measured above the level", s->area, cx, cy, s->ncapped,
                 s->measured);
        return out->rejected++, JM_OK;
    }
    double drop, vouched[2] = {NAN, NAN}; /* a sharp blob the views keep: its centroid */
    int rc = edge_drop(labels, white, W, H, l, s, Tp, &drop);
    if (rc) return rc;
    /* a sharp edge is a white object's, unless the blob is a streak measured against the plane's
     * diffuse map: what is painted on the plane is in the map (no residual), and a sharp tube's
     * highlight on a glossy surface is as sharp; a compact sharp blob is still taken for the top
     * of an object standing on the plane */
    if (drop > o->max_edge_drop && !(s->mapped >= 0.9 * (double)s->area && axis_ratio(labels, W, l, s) >= STREAK_RATIO)) {
        /* unless the other views have shown it to be a light's highlight (a sharp panel on a glossy
         * top): its centroid, to match it with theirs */
        double m[6], lmin, lmax;
        label_sums(labels, W, l, s, m);
        const double gx = m[1] / m[0] + 0.5, gy = m[2] / m[0] + 0.5;
        int keep = 0;
        for (int k = 0; k < o->nkeep_sharp && !keep; k++) keep = hypot(o->keep_sharp[2 * k] - gx, o->keep_sharp[2 * k + 1] - gy) < 0.5;
        const int border = s->x0 == 0 || s->y0 == 0 || s->x1 == W - 1 || s->y1 == H - 1;
        if (!keep) {
            jm_debug("detect: blob of %ld px at (%d, %d): rejected, its edge drops %.1f below its level (a white object's)", s->area, cx, cy, drop);
            if (border) return out->rejected++, JM_OK; /* cut by the border: its centroid is not its shape's, the views cannot judge it */
            double *g = realloc(out->sharp, sizeof *g * 5 * (size_t)(out->nsharp + 1));
            if (!g) return jm_nomem("detect");
            moment_axes(m[0], m[1], m[2], m[3], m[4], m[5], &lmin, &lmax);
            out->sharp = g, g += 5 * out->nsharp++;
            g[0] = gx, g[1] = gy, g[2] = gx, g[3] = gy, g[4] = 2 * sqrt(fmax(lmax, 0));
            if (cam) jm_camera_undistort_pixel(cam, gx, gy, &g[2], &g[3]);
            return out->rejected++, JM_OK;
        }
        jm_debug("detect: blob of %ld px at (%d, %d): its edge drops %.1f below its level, but the other views show a light's highlight: kept",
                 s->area, cx, cy, drop);
        vouched[0] = gx, vouched[1] = gy;
    }
    /* merged highlights (two lights, or a highlight and a reflection) are split at concavities */
    int nparts = 1;
    if ((rc = jm_split_concave(labels, W, l, s->x0, s->y0, s->x1 - s->x0 + 1, s->y1 - s->y0 + 1, fmax(8.0, 0.15 * sqrt((double)s->area)),
                                  o->min_area, 3, *next_label, &nparts)))
        return rc;
    int first = out->nblobs, only = -1;
    if (nparts > 1 && !isnan(vouched[0])) { /* the views vouch for one part: the one nearest its centroid (a white box merged into a sharp highlight is not it) */
        double best = INFINITY;
        for (int part = 0; part < nparts; part++) {
            double m[6];
            label_sums(labels, W, part == 0 ? l : *next_label + part - 1, s, m);
            const double d = m[0] > 0 ? hypot(m[1] / m[0] + 0.5 - vouched[0], m[2] / m[0] + 0.5 - vouched[1]) : INFINITY;
            if (d < best) best = d, only = part;
        }
    }
    for (int part = 0; part < nparts && !rc; part++) {
        int pl = part == 0 ? l : *next_label + part - 1;
        if (only >= 0 && part != only) {
            jm_debug("detect: part %d of a sharp-edged blob at (%d, %d): not the highlight the views show: rejected", part, cx, cy);
            out->rejected++;
            continue;
        }
        rc = build_blob(out, labels, white, Tp, capped, W, H, pl, s->x0, s->y0, s->x1, s->y1, clip, drop, cam, o);
    }
    /* a sliver cut off a merged blob is no highlight's outline */
    for (int k = first; nparts > 1 && k < out->nblobs; k++)
        if (out->blobs[k].area < o->min_part_frac * (double)s->area) out->blobs[k].fit_ok = 0;
    *next_label += nparts - 1;
    return rc;
}

int jm_detect_frame(const jm_image *bgr, const jm_camera *cam, const jm_detect_opts *o, jm_detection *out)
{
    return jm_detect_frame_diffuse(bgr, cam, o, NULL, 1, out);
}

static int detect_pass(const jm_image *bgr, const jm_camera *cam, const jm_detect_opts *o, const float *diffuse, double gain, jm_detection *out)
{
    memset(out, 0, sizeof *out);
    if (bgr->channels != 3) return jm_fail(JM_ERR_INTERNAL, "detect: need a BGR image");
    const int W = bgr->width, H = bgr->height;
    const size_t N = (size_t)W * H;
    out->width = W, out->height = H;
    unsigned char *white = malloc(N), *gated = malloc(N), *capped = malloc(N);
    float *Tp = malloc(sizeof *Tp * N);
    jm_image cand;
    int rc = jm_image_alloc(&cand, W, H, 1), *labels = NULL, nl = 0, clip;
    label_stats *st = NULL;
    out->mask = calloc(N, 1);
    if (!rc && (!white || !gated || !capped || !Tp || !out->mask)) rc = jm_nomem("detect");
    thresholds_t th;
    if (!rc) threshold_frame(bgr, o, diffuse, gain, white, gated, &cand, &th, capped, out, &clip);
    if (!rc && diffuse) rc = add_enclosed_blind(&cand, capped, W, H);
    if (!rc && !(rc = jm_cv_close(&cand, o->close_px)) && !(rc = jm_cv_components(&cand, 8, &labels, &nl))) {
        st = calloc((size_t)nl, sizeof *st);
        out->blobs = calloc((size_t)(nl > 1 ? 3 * nl : 1), sizeof(jm_blob));
        if (!st || !out->blobs) rc = jm_nomem("detect");
    }
    if (!rc) label_stats_compute(labels, nl, white, &th, Tp, capped, diffuse, W, H, o, st);
    int next_label = nl;
    for (int l = 1; l < nl && !rc; l++)
        if (st[l].area >= o->min_area && st[l].area <= o->max_area_frac * (double)N)
            rc = detect_label(out, labels, white, Tp, capped, W, H, l, &st[l], clip, &next_label, cam, o);
        else if (st[l].area > o->max_area_frac * (double)N)
            jm_debug("detect: blob of %ld px at (%d, %d): rejected, larger than detect.max_area_frac of the frame", st[l].area, (st[l].x0 + st[l].x1) / 2,
                     (st[l].y0 + st[l].y1) / 2);
    free(st);
    free(labels);
    free(white);
    free(capped);
    free(Tp);
    free(gated);
    jm_image_free(&cand);
    if (rc) jm_detection_free(out);
    else qsort(out->blobs, (size_t)out->nblobs, sizeof(jm_blob), cmp_blob); /* stable order: largest first */
    return rc;
}

/* Blob b's fitted ellipse in the frame's pixels (fitted in the undistorted image, centred back
 * through the distortion). */
static jm_ellipse frame_ellipse(const jm_blob *b, const jm_camera *cam)
{
    jm_ellipse e = b->ellipse;
    if (cam) jm_camera_distort_pixel(cam, e.cx, e.cy, &e.cx, &e.cy);
    return e;
}

/* jm_detect_frame_diffuse before the other views' judgement. */
static int detect_glows(const jm_image *bgr, const jm_camera *cam, const jm_detect_opts *o, const float *diffuse, double gain, jm_detection *out)
{
    int rc = detect_pass(bgr, cam, o, diffuse, gain, out);
    int ne = 0;
    for (int k = 0; !rc && k < out->nblobs; k++) ne += out->blobs[k].fit_ok;
    if (rc || !diffuse || ne < 2) return rc;
    /* two or more fitted highlights against the map: every pixel's threshold raised by the glows
     * of the highlights it does not belong to, and detected again; the outlines then fitted give
     * the next pass its tails (a highlight that a pass loses keeps its last outline). Blobs that
     * are not fitted (slivers, clipped texture) are not taken as sources of glow. */
    const size_t N = (size_t)bgr->width * bgr->height;
    float *raised = malloc(sizeof *raised * N);
    unsigned char *white = malloc(N);
    jm_ellipse *e = malloc(sizeof *e * (size_t)ne);
    if (!raised || !white || !e) rc = jm_nomem("detect");
    if (!rc) {
        jm_whiteness(bgr, white);
        for (int k = 0, j = 0; k < out->nblobs; k++)
            if (out->blobs[k].fit_ok) e[j++] = frame_ellipse(&out->blobs[k], cam);
    }
    for (int pass = 0; pass < GLOW_PASSES && !rc; pass++) {
        memcpy(raised, diffuse, sizeof *raised * N);
        if (!jm_glow_correct(white, bgr->width, bgr->height, e, ne, raised)) break;
        jm_detection_free(out);
        if ((rc = detect_pass(bgr, cam, o, raised, gain, out))) break;
        for (int k = 0; k < ne; k++) {
            int best = -1;
            for (int j = 0; j < out->nblobs; j++)
                if (out->blobs[j].fit_ok && jm_ellipse_has_point(&e[k], out->blobs[j].cx, out->blobs[j].cy) &&
                    (best < 0 || out->blobs[j].area > out->blobs[best].area))
                    best = j;
            if (best >= 0) e[k] = frame_ellipse(&out->blobs[best], cam);
        }
    }
    free(raised), free(white), free(e);
    if (rc) jm_detection_free(out);
    return rc;
}

/* The 8-connected regions of d's mask within box (x0, y0, w, h), the union of its blobs' boxes
 * (the mask is nowhere else): *labels (box-sized; the caller frees), *count as jm_cv_components
 * gives them, and per region its pixel count and moment sums in frame pixels (n, x, y, xx, yy, xy). */
typedef struct {
    int x0, y0, w, h, count, *labels;
    double *sums;
} regions_t;

static int region_sums(const jm_detection *d, regions_t *r)
{
    int x1 = -1, y1 = -1;
    r->x0 = d->width, r->y0 = d->height, r->labels = NULL, r->sums = NULL, r->count = 0;
    for (int k = 0; k < d->nblobs; k++) {
        const jm_blob *b = &d->blobs[k];
        r->x0 = b->x0 < r->x0 ? b->x0 : r->x0, r->y0 = b->y0 < r->y0 ? b->y0 : r->y0;
        x1 = b->x0 + b->w > x1 ? b->x0 + b->w : x1, y1 = b->y0 + b->h > y1 ? b->y0 + b->h : y1;
    }
    r->w = x1 > r->x0 ? x1 - r->x0 : 0, r->h = y1 > r->y0 ? y1 - r->y0 : 0;
    if (!r->w || !r->h) return JM_OK;
    const jm_image m = {r->w, r->h, 1, (size_t)d->width, d->mask + (size_t)r->y0 * d->width + r->x0};
    int rc = jm_cv_components(&m, 8, &r->labels, &r->count);
    if (rc) return rc;
    if (!(r->sums = calloc((size_t)r->count, 6 * sizeof *r->sums))) return jm_nomem("detect");
    for (int y = 0; y < r->h; y++)
        for (int x = 0; x < r->w; x++) {
            const int l = r->labels[(size_t)y * r->w + x], X = x + r->x0, Y = y + r->y0;
            double *s = r->sums + 6 * l;
            if (l) s[0]++, s[1] += X, s[2] += Y, s[3] += (double)X * X, s[4] += (double)Y * Y, s[5] += (double)X * Y;
        }
    return JM_OK;
}

int jm_detection_regions(const jm_detection *d, const jm_camera *cam, double **regions, int *n)
{
    *regions = NULL, *n = 0;
    regions_t g;
    int rc = region_sums(d, &g);
    if (!rc && g.count > 1 && !(*regions = malloc(sizeof **regions * 5 * (size_t)(g.count - 1)))) rc = jm_nomem("detect");
    for (int l = 1; l < g.count && !rc; l++) {
        const double *s = g.sums + 6 * l;
        double lmin, lmax, *r = *regions + 5 * (*n)++;
        moment_axes(s[0], s[1], s[2], s[3], s[4], s[5], &lmin, &lmax);
        r[0] = r[2] = s[1] / s[0] + 0.5, r[1] = r[3] = s[2] / s[0] + 0.5, r[4] = 2 * sqrt(fmax(lmax, 0));
        if (cam) jm_camera_undistort_pixel(cam, r[0], r[1], &r[2], &r[3]);
    }
    free(g.labels), free(g.sums);
    return rc;
}

/* The mask's regions whose centroids o->drop_regions lists are cleared, and the blobs centred in
 * them removed. */
static int drop_regions(jm_detection *d, const jm_detect_opts *o)
{
    regions_t g;
    int rc = region_sums(d, &g);
    unsigned char *gone = rc ? NULL : calloc((size_t)g.count + 1, 1);
    if (!rc && !gone) rc = jm_nomem("detect");
    for (int l = 1; l < g.count && !rc; l++)
        for (int k = 0; k < o->ndrop_regions && !gone[l]; k++)
            gone[l] = hypot(g.sums[6 * l + 1] / g.sums[6 * l] + 0.5 - o->drop_regions[2 * k], g.sums[6 * l + 2] / g.sums[6 * l] + 0.5 - o->drop_regions[2 * k + 1]) < 0.5;
    for (int y = 0; y < g.h && !rc; y++)
        for (int x = 0; x < g.w; x++)
            if (gone[g.labels[(size_t)y * g.w + x]]) d->mask[(size_t)(y + g.y0) * d->width + x + g.x0] = 0;
    int kept = 0;
    for (int k = 0; k < d->nblobs && !rc; k++) {
        jm_blob *b = &d->blobs[k];
        const int x = (int)b->cx - g.x0, y = (int)b->cy - g.y0, l = x >= 0 && y >= 0 && x < g.w && y < g.h ? g.labels[(size_t)y * g.w + x] : 0;
        if (gone[l]) {
            jm_debug("detect: blob of %d px at (%.0f, %.0f): rejected, the other views show a lit surface there", b->area, b->cx, b->cy);
            free(b->samples), d->rejected++;
        } else
            d->blobs[kept++] = *b;
    }
    if (!rc) d->nblobs = kept;
    free(g.labels), free(g.sums), free(gone);
    return rc;
}

int jm_detect_frame_diffuse(const jm_image *bgr, const jm_camera *cam, const jm_detect_opts *o, const float *diffuse, double gain,
                            jm_detection *out)
{
    int rc = detect_glows(bgr, cam, o, diffuse, gain, out);
    if (!rc && o->ndrop_regions) rc = drop_regions(out, o);
    if (rc) jm_detection_free(out);
    return rc;
}
