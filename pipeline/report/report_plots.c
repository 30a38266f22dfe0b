#include "report_plots.h"

#include "../../core/numeric.h"
#include "../../specular/quadric.h"

#include <math.h>
#include <stdio.h>

const char *const jm_report_colours[6] = {"#2a2", "#28f", "#d2d", "#cc0", "#0cc", "#f80"};

#define dot3 jm_vec3_dot

/* One view: its horizontal and vertical axes (unit vectors) from the plane's origin, the box of
 * everything drawn (in those axes), and the pixels per unit. */
typedef struct {
    const double *a, *b;
    double min[2], max[2], scale;
} view;

static void to_view(const jm_scene *s, const view *v, const double X[3], double o[2])
{
    double d[3] = {X[0] - s->plane.origin[0], X[1] - s->plane.origin[1], X[2] - s->plane.origin[2]};
    o[0] = dot3(d, v->a), o[1] = dot3(d, v->b);
}

static void grow(view *v, const double p[2], double r)
{
    for (int k = 0; k < 2; k++) v->min[k] = fmin(v->min[k], p[k] - r), v->max[k] = fmax(v->max[k], p[k] + r);
}

/* The outline of ellipsoid e seen along the view's normal (orthographic): semi-axes and the angle
 * of the first from the view's horizontal axis, counter-clockwise. */
static void outline(const jm_ellipsoid *e, const view *v, double *rx, double *ry, double *ang)
{
    double m00 = 0, m01 = 0, m11 = 0;
    for (int i = 0; i < 3; i++) {
        double r[3] = {e->R[i], e->R[3 + i], e->R[6 + i]}, pa = dot3(v->a, r), pb = dot3(v->b, r), s2 = e->axes[i] * e->axes[i];
        m00 += pa * pa * s2, m01 += pa * pb * s2, m11 += pb * pb * s2;
    }
    double tr = m00 + m11, disc = sqrt(fmax(0, 0.25 * tr * tr - (m00 * m11 - m01 * m01)));
    *rx = sqrt(0.5 * tr + disc), *ry = sqrt(fmax(0, 0.5 * tr - disc)), *ang = 0.5 * atan2(2 * m01, m00 - m11);
}

/* Light l's bead and its segment's ends (both the centre for a compact light); false: no ellipsoid. */
static int light_geometry(const jm_lights *L, int l, jm_ellipsoid *e, double a[3], double b[3])
{
    if (L->seen[l] || jm_dual_to_ellipsoid(L->Q + 16 * l, e)) return 0; /* a detected light has no place in space */
    jm_segment sg;
    jm_lights_segment(L, l, &sg);
    jm_segment_ends(&sg, NULL, a, b);
    return 1;
}

static void view_bounds(const jm_scene *s, const jm_lights *L, view *v, int side)
{
    v->min[0] = v->min[1] = 1e300, v->max[0] = v->max[1] = -1e300;
    double p[2];
    for (size_t i = 0; i < s->n; i++)
        if (s->frames[i].registered) to_view(s, v, s->frames[i].C, p), grow(v, p, 0);
    for (int l = 0; l < L->n; l++) {
        jm_ellipsoid e;
        double a[3], b[3];
        if (!light_geometry(L, l, &e, a, b)) continue;
        to_view(s, v, a, p), grow(v, p, e.axes[0]);
        to_view(s, v, b, p), grow(v, p, e.axes[0]);
    }
    if (side) v->min[1] = fmin(v->min[1], 0), v->max[1] = fmax(v->max[1], 0); /* the plane */
    if (v->min[0] > v->max[0]) v->min[0] = v->min[1] = -1, v->max[0] = v->max[1] = 1; /* nothing registered */
}

/* A scale bar of a round length (1, 2 or 5 x 10^k) near a quarter of the span. */
static void scale_bar(jm_sbuf *h, double scale, double span, double y)
{
    double q = span / 4, p10 = pow(10, floor(log10(q))), len = q / p10 >= 5 ? 5 * p10 : q / p10 >= 2 ? 2 * p10 : p10;
    jm_put(h, "<line x1=\"20\" x2=\"%.1f\" y1=\"%.1f\" y2=\"%.1f\" stroke=\"#000\" stroke-width=\"2\"/><text x=\"24\" y=\"%.1f\" font-size=\"11\">%g</text>",
           20 + len * scale, y, y, y - 4, len);
}

static void draw_light(jm_sbuf *h, const jm_scene *s, const jm_lights *L, int l, const view *v, double H)
{
    jm_ellipsoid e;
    double a[3], b[3], pa[2], pb[2], rx, ry, ang;
    if (!light_geometry(L, l, &e, a, b)) return;
    const char *c = jm_report_colours[l % 6];
    to_view(s, v, a, pa), to_view(s, v, b, pb), outline(&e, v, &rx, &ry, &ang);
#define VX(u) (20 + ((u) - v->min[0]) * v->scale)
#define VY(w) (H - 20 - ((w) - v->min[1]) * v->scale)
    jm_segment sg;
    jm_lights_segment(L, l, &sg);
    if (jm_segment_is_panel(&sg)) { /* a panel: its corners' parallelogram, grown by the bead */
        double mid[3], q[4][2];
        jm_segment_ends(&sg, mid, NULL, NULL);
        for (int k = 0; k < 4; k++) {
            double X[3];
            for (int i = 0; i < 3; i++) X[i] = mid[i] + (k == 1 || k == 2 ? 1 : -1) * sg.h[i] + (k >= 2 ? 1 : -1) * sg.g[i];
            to_view(s, v, X, q[k]);
        }
        jm_put(h, "<polygon points=\"%.1f,%.1f %.1f,%.1f %.1f,%.1f %.1f,%.1f\" fill=\"%s\" fill-opacity=\"0.4\" stroke=\"%s\" stroke-width=\"%.1f\" "
                  "stroke-linejoin=\"round\"/>",
               VX(q[0][0]), VY(q[0][1]), VX(q[1][0]), VY(q[1][1]), VX(q[2][0]), VY(q[2][1]), VX(q[3][0]), VY(q[3][1]), c, c,
               fmax(1, 2 * ry * v->scale));
    } else if (pa[0] != pb[0] || pa[1] != pb[1]) /* a segment: its bead swept from end to end */
        jm_put(h, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-opacity=\"0.4\" stroke-width=\"%.1f\" stroke-linecap=\"round\"/>",
               VX(pa[0]), VY(pa[1]), VX(pb[0]), VY(pb[1]), c, fmax(2, 2 * ry * v->scale));
    for (int k = 0; k < 1 + (pa[0] != pb[0] || pa[1] != pb[1]); k++) {
        const double *p = k ? pb : pa;
        jm_put(h, "<ellipse cx=\"%.1f\" cy=\"%.1f\" rx=\"%.2f\" ry=\"%.2f\" transform=\"rotate(%.2f %.1f %.1f)\" fill=\"%s\" fill-opacity=\"0.4\" stroke=\"%s\"/>",
               VX(p[0]), VY(p[1]), fmax(1, rx * v->scale), fmax(1, ry * v->scale), -ang * 57.29577951308232, VX(p[0]), VY(p[1]), c, c);
    }
    double m[2] = {0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])};
    jm_put(h, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"2.5\" fill=\"%s\"><title>light %d</title></circle><text x=\"%.1f\" y=\"%.1f\" fill=\"%s\">light %d</text>",
           VX(m[0]), VY(m[1]), c, l, VX(m[0]) + 8, VY(m[1]) - 6, c, l);
}

static void draw_view(jm_sbuf *h, const jm_scene *s, const jm_lights *L, const view *v, int side)
{
    char eb[1024];
    double W = 40 + (v->max[0] - v->min[0]) * v->scale, H = 40 + (v->max[1] - v->min[1]) * v->scale;
    jm_put(h, "<figure><svg id=\"%s\" width=\"%.0f\" height=\"%.0f\">", side ? "sideview" : "topview", W, H);
    if (side)
        jm_put(h, "<line x1=\"0\" x2=\"%.0f\" y1=\"%.1f\" y2=\"%.1f\" stroke=\"#963\" stroke-width=\"3\"/><text x=\"%.0f\" y=\"%.1f\" fill=\"#963\" text-anchor=\"end\">plane</text>", W,
               VY(0), VY(0), W - 4, VY(0) + 14);
    double p[2];
    for (size_t i = 0; i < s->n; i++)
        if (s->frames[i].registered) {
            to_view(s, v, s->frames[i].C, p);
            jm_put(h, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"2.5\" fill=\"#888\"><title>%s</title></circle>", VX(p[0]), VY(p[1]),
                   jm_html(eb, sizeof eb, s->frames[i].name));
        }
    for (int l = 0; l < L->n; l++) draw_light(h, s, L, l, v, H);
    scale_bar(h, v->scale, fmax(v->max[0] - v->min[0], v->max[1] - v->min[1]), H - 6);
    jm_put(h, "</svg><figcaption>%s</figcaption></figure>", side ? "from the side: along the plane's u axis, height above the plane up" : "from above the plane: its u and v axes");
#undef VX
#undef VY
}

void jm_report_views(jm_sbuf *h, const jm_scene *s, const jm_lights *L)
{
    view top = {s->plane.u, s->plane.v, {0}, {0}, 0}, side = {s->plane.u, s->plane.n, {0}, {0}, 0};
    view_bounds(s, L, &top, 0);
    view_bounds(s, L, &side, 1);
    double span = fmax(top.max[0] - top.min[0], fmax(top.max[1] - top.min[1], side.max[1] - side.min[1]));
    top.scale = side.scale = 360 / (span > 0 ? span : 1);
    jm_put(h, "<div class=\"views\">");
    draw_view(h, s, L, &top, 0);
    draw_view(h, s, L, &side, 1);
    jm_put(h, "</div><p>To scale, in the model's units (metres when the poses are metric): grey dots are camera centres, each "
              "light's quadric is drawn as its outline in its colour (a segment light as its bead swept along the segment, a panel "
              "as its rectangle), the "
              "bar gives the scale.</p>");
}

void jm_report_timeline(jm_sbuf *h, const jm_scene *s, const jm_lights *L, const size_t *ndet, double cw)
{
    char eb[1024];
    jm_put(h, "<h2 id=\"timeline-h\">On/off timeline</h2><svg id=\"timeline\" width=\"%.0f\" height=\"%d\">", 100 + cw * (double)s->n, 30 + 24 * (L->n + 1));
    for (int l = 0; l < L->n; l++) {
        jm_put(h, "<text x=\"2\" y=\"%d\">light %d</text>", 22 + 24 * l, l);
        for (size_t i = 0; i < s->n; i++) {
            const char *c = L->state[l][i] == JM_LIGHT_ON ? jm_report_colours[l % 6] : L->state[l][i] == JM_LIGHT_OFF ? "#333" : "#ddd";
            char evs[64] = "";
            if (!isnan(L->evidence[l][i])) snprintf(evs, sizeof evs, ", evidence %.2f (threshold %.2f)", L->evidence[l][i], L->evidence_threshold[l]);
            jm_put(h, "<rect x=\"%.1f\" y=\"%d\" width=\"%.1f\" height=\"18\" fill=\"%s\"><title>%s: %s%s</title></rect>", 90 + cw * (double)i,
                   8 + 24 * l, cw - 1, c, jm_html(eb, sizeof eb, s->frames[i].name), jm_light_state_names[L->state[l][i]], evs);
        }
        /* the evidence, 0 at the row's foot and 1 at its head, and the light's threshold dashed */
        jm_put(h, "<polyline fill=\"none\" stroke=\"#fff\" stroke-width=\"1.5\" points=\"");
        for (size_t i = 0; i < s->n; i++)
            if (!isnan(L->evidence[l][i]))
                jm_put(h, "%.1f,%.1f ", 90 + cw * ((double)i + 0.5), 26 + 24 * l - 18 * fmax(0, fmin(1, L->evidence[l][i])));
        jm_put(h, "\"/>");
        if (!isnan(L->evidence_threshold[l]))
            jm_put(h, "<line x1=\"90\" x2=\"%.1f\" y1=\"%.1f\" y2=\"%.1f\" stroke=\"#fff\" stroke-dasharray=\"3 3\"/>", 90 + cw * (double)s->n,
                   26 + 24 * l - 18 * L->evidence_threshold[l], 26 + 24 * l - 18 * L->evidence_threshold[l]);
    }
    jm_put(h, "<text x=\"2\" y=\"%d\">detections</text>", 22 + 24 * L->n);
    for (size_t i = 0; i < s->n; i++) {
        long nd = (long)ndet[i], bar = 6 * (nd > 3 ? 3 : nd);
        jm_put(h, "<rect x=\"%.1f\" y=\"%d\" width=\"%.1f\" height=\"%ld\" fill=\"#c44\"><title>%s: %ld</title></rect>", 90 + cw * (double)i,
               26 + 24 * L->n - (int)bar, cw - 1, bar, jm_html(eb, sizeof eb, s->frames[i].name), nd);
    }
    jm_put(h, "</svg><p>colour: on; black: off; light grey: out of view or unregistered. White line: how well the frame shows the light's "
              "highlight in and around its predicted outline (0 at the foot of the row, 1 at its head; dashed: the light's threshold); the "
              "state weighs it over the whole sequence. Red bars: detected highlights per frame.</p>");
}

void jm_report_agreement(jm_sbuf *h, const jm_scene *s, const double *agree, double cw)
{
    char eb[1024];
    jm_put(h, "<h2>Detection and prediction agreement</h2><svg id=\"agreement\" width=\"%.0f\" height=\"130\">", 100 + cw * (double)s->n);
    for (int k = 0; k <= 4; k++)
        jm_put(h, "<line x1=\"88\" x2=\"%.0f\" y1=\"%d\" y2=\"%d\" stroke=\"#ddd\"/><text x=\"2\" y=\"%d\">%.2f</text>", 90 + cw * (double)s->n,
               110 - 25 * k, 110 - 25 * k, 114 - 25 * k, 0.25 * k);
    for (size_t i = 0; i < s->n; i++) {
        if (agree[i] < 0) continue;
        jm_put(h, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"#557\"><title>%s: IoU %.3f</title></rect>", 90 + cw * (double)i,
               110 - 100 * agree[i], cw - 1, 100 * agree[i], jm_html(eb, sizeof eb, s->frames[i].name), agree[i]);
    }
    jm_put(h, "</svg><p>per frame: IoU of the detected highlights and the predicted masks (all lights); no bar where both are empty.</p>");
}
