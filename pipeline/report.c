/* report.json and a self-contained report.html (inline SVG plots). */
#include "../io/fs.h"
#include "../io/json.h"
#include "../specular/quadric.h"
#include "report.h"
#include "context.h"
#include "scene.h"
#include "../core/status.h"
#include "lightsfile.h"
#include "workspace.h"
#include "wsguard.h"

#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    char *s;
    size_t n, cap;
} sbuf;

static void put(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(sbuf *b, const char *fmt, ...)
{
    va_list ap;
    for (;;) {
        va_start(ap, fmt);
        int w = vsnprintf(b->s ? b->s + b->n : NULL, b->s ? b->cap - b->n : 0, fmt, ap);
        va_end(ap);
        if (w < 0) return;
        if (b->s && (size_t)w < b->cap - b->n) {
            b->n += (size_t)w;
            return;
        }
        size_t nc = (b->cap + (size_t)w + 1) * 2;
        char *ns = realloc(b->s, nc);
        if (!ns) return;
        b->s = ns, b->cap = nc;
    }
}

/* Text for HTML (element content and quoted attributes): & < > " ' escaped; cut to fit n. */
static const char *html(char *out, size_t n, const char *in)
{
    size_t k = 0;
    for (; *in && k + 7 < n; in++) {
        const char *r = *in == '&' ? "&amp;" : *in == '<' ? "&lt;" : *in == '>' ? "&gt;" : *in == '"' ? "&quot;" : *in == '\'' ? "&#39;" : NULL;
        if (r) {
            memcpy(out + k, r, strlen(r));
            k += strlen(r);
        } else {
            out[k++] = *in;
        }
    }
    out[k] = '\0';
    return out;
}

static void plane_uv(const jm_scene *s, const double X[3], double *u, double *v)
{
    double d[3] = {X[0] - s->plane.origin[0], X[1] - s->plane.origin[1], X[2] - s->plane.origin[2]};
    *u = d[0] * s->plane.u[0] + d[1] * s->plane.u[1] + d[2] * s->plane.u[2];
    *v = d[0] * s->plane.v[0] + d[1] * s->plane.v[1] + d[2] * s->plane.v[2];
}

static const char *const COLOURS[6] = {"#2a2", "#28f", "#d2d", "#cc0", "#0cc", "#f80"};

/* Seconds of every stage recorded in the manifest. */
static json_t *stage_seconds(const char *ws)
{
    json_t *man = NULL, *timing = json_object();
    if (jm_ws_manifest_load(ws, &man) == JM_OK) {
        const char *k;
        json_t *v;
        json_object_foreach(json_object_get(man, "stages"), k, v) {
            json_t *sec = json_object_get(v, "seconds");
            if (sec) json_object_set(timing, k, sec);
        }
    }
    json_decref(man);
    return timing;
}

static size_t detections_in(const json_t *dets, size_t i)
{
    return json_array_size(json_object_get(json_array_get(json_object_get(dets, "frames"), i), "blobs"));
}

static json_t *report_frames(const jm_scene *s, const jm_lights *L, const json_t *dets, const double *agree)
{
    json_t *frames = json_array();
    for (size_t i = 0; i < s->n; i++) {
        json_t *f = json_object(), *st = json_array(), *ev = json_array();
        json_object_set_new(f, "name", json_string(s->frames[i].name));
        json_object_set_new(f, "registered", json_boolean(s->frames[i].registered));
        json_object_set_new(f, "detections", json_integer((json_int_t)detections_in(dets, i)));
        json_object_set_new(f, "detect_predict_iou", agree[i] >= 0 ? json_real(agree[i]) : json_null());
        for (int l = 0; l < L->n; l++) {
            json_array_append_new(st, json_string(jm_light_state_names[L->state[l][i]]));
            json_array_append_new(ev, isnan(L->evidence[l][i]) ? json_null() : json_real(L->evidence[l][i]));
        }
        json_object_set_new(f, "states", st);
        json_object_set_new(f, "evidence", ev);
        json_array_append_new(frames, f);
    }
    return frames;
}

static json_t *report_lights(const jm_scene *s, const jm_lights *L)
{
    json_t *lights = json_array();
    for (int l = 0; l < L->n; l++) {
        jm_ellipsoid e;
        json_t *o = json_object();
        json_object_set_new(o, "id", json_integer(l));
        jm_segment sg;
        jm_lights_segment(L, l, &sg);
        json_object_set_new(o, "kind", json_string(jm_segment_is_compact(&sg) ? "quadric" : "segment"));
        if (!jm_segment_is_compact(&sg))
            json_object_set_new(o, "length", json_real(2 * sqrt(sg.h[0] * sg.h[0] + sg.h[1] * sg.h[1] + sg.h[2] * sg.h[2])));
        if (jm_dual_to_ellipsoid(L->Q + 16 * l, &e) == JM_OK) {
            json_object_set_new(o, "center", jm_json_darray(e.center, 3));
            json_object_set_new(o, "axes", jm_json_darray(e.axes, 3));
            json_object_set_new(o, "height_above_plane", json_real(jm_plane_distance(&s->plane, e.center)));
        }
        int count[3] = {0};
        for (size_t i = 0; i < s->n; i++) count[L->state[l][i]]++;
        json_object_set_new(o, "frames_on", json_integer(count[JM_LIGHT_ON]));
        json_object_set_new(o, "frames_off", json_integer(count[JM_LIGHT_OFF]));
        json_object_set_new(o, "frames_out", json_integer(count[JM_LIGHT_OUT]));
        json_array_append_new(lights, o);
    }
    return lights;
}

/* Camera and light centres in the plane's own axes, and the square that holds them all. */
typedef struct {
    double (*cam)[2], (*light)[2], (*ends)[4]; /* ends: a segment light's two ends (u, v, u, v) */
    double umin, vmin, pad, scale;
} topview;

static int topview_init(const jm_scene *s, const jm_lights *L, topview *t)
{
    double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
    t->cam = calloc(s->n ? s->n : 1, sizeof *t->cam);
    t->light = calloc((size_t)(L->n ? L->n : 1), sizeof *t->light);
    t->ends = calloc((size_t)(L->n ? L->n : 1), sizeof *t->ends);
    if (!t->cam || !t->light || !t->ends) return jm_nomem("report");
    for (size_t i = 0; i < s->n; i++) {
        if (!s->frames[i].registered) continue;
        plane_uv(s, s->frames[i].C, &t->cam[i][0], &t->cam[i][1]);
        umin = fmin(umin, t->cam[i][0]), umax = fmax(umax, t->cam[i][0]), vmin = fmin(vmin, t->cam[i][1]), vmax = fmax(vmax, t->cam[i][1]);
    }
    for (int l = 0; l < L->n; l++) {
        jm_ellipsoid e;
        if (jm_dual_to_ellipsoid(L->Q + 16 * l, &e)) continue;
        plane_uv(s, e.center, &t->light[l][0], &t->light[l][1]);
        umin = fmin(umin, t->light[l][0]), umax = fmax(umax, t->light[l][0]), vmin = fmin(vmin, t->light[l][1]), vmax = fmax(vmax, t->light[l][1]);
        jm_segment sg;
        double a[3], b[3];
        jm_lights_segment(L, l, &sg);
        jm_segment_ends(&sg, NULL, a, b);
        plane_uv(s, a, &t->ends[l][0], &t->ends[l][1]);
        plane_uv(s, b, &t->ends[l][2], &t->ends[l][3]);
        for (int k = 0; k < 4; k += 2)
            umin = fmin(umin, t->ends[l][k]), umax = fmax(umax, t->ends[l][k]), vmin = fmin(vmin, t->ends[l][k + 1]), vmax = fmax(vmax, t->ends[l][k + 1]);
    }
    double span = fmax(umax - umin, vmax - vmin);
    t->umin = umin, t->vmin = vmin, t->pad = 0.1 * span + 1e-9, t->scale = 380 / (span + 2 * t->pad);
    return JM_OK;
}

static void html_topview(sbuf *h, const jm_scene *s, const jm_lights *L, const topview *t)
{
    char eb[8192];
    double sc = t->scale, pad = t->pad;
    put(h, "<h2>Lights and cameras seen from above the plane</h2><svg id=\"topview\" width=\"400\" height=\"400\">");
    for (size_t i = 0; i < s->n; i++)
        if (s->frames[i].registered)
            put(h, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3\" fill=\"#888\"><title>%s</title></circle>", 10 + (t->cam[i][0] - t->umin + pad) * sc,
                390 - (t->cam[i][1] - t->vmin + pad) * sc, html(eb, sizeof eb, s->frames[i].name));
    for (int l = 0; l < L->n; l++) {
        double x = (t->light[l][0] - t->umin + pad) * sc, y = (t->light[l][1] - t->vmin + pad) * sc;
        if (t->ends[l][0] != t->ends[l][2] || t->ends[l][1] != t->ends[l][3]) /* a segment, to scale */
            put(h, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"6\" stroke-linecap=\"round\"/>",
                10 + (t->ends[l][0] - t->umin + pad) * sc, 390 - (t->ends[l][1] - t->vmin + pad) * sc, 10 + (t->ends[l][2] - t->umin + pad) * sc,
                390 - (t->ends[l][3] - t->vmin + pad) * sc, COLOURS[l % 6]);
        put(h, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"8\" fill=\"%s\"><title>light %d</title></circle><text x=\"%.1f\" y=\"%.1f\">light %d</text>",
            10 + x, 390 - y, COLOURS[l % 6], l, 22 + x, 394 - y, l);
    }
    put(h, "</svg><p>grey: camera centres; coloured: light centres (quadric centres), a segment light as its segment, in the plane's own axes.</p>");
}

static void html_timeline(sbuf *h, const jm_scene *s, const jm_lights *L, const json_t *dets, double cw)
{
    char eb[8192];
    put(h, "<h2>On/off timeline</h2><svg id=\"timeline\" width=\"%.0f\" height=\"%d\">", 100 + cw * (double)s->n, 30 + 24 * (L->n + 1));
    for (int l = 0; l < L->n; l++) {
        put(h, "<text x=\"2\" y=\"%d\">light %d</text>", 22 + 24 * l, l);
        for (size_t i = 0; i < s->n; i++) {
            const char *c = L->state[l][i] == JM_LIGHT_ON ? COLOURS[l % 6] : L->state[l][i] == JM_LIGHT_OFF ? "#333" : "#ddd";
            char evs[64] = "";
            if (!isnan(L->evidence[l][i])) snprintf(evs, sizeof evs, ", evidence %.2f (threshold %.2f)", L->evidence[l][i], L->evidence_threshold[l]);
            put(h, "<rect x=\"%.1f\" y=\"%d\" width=\"%.1f\" height=\"18\" fill=\"%s\"><title>%s: %s%s</title></rect>", 90 + cw * (double)i,
                8 + 24 * l, cw - 1, c, html(eb, sizeof eb, s->frames[i].name), jm_light_state_names[L->state[l][i]], evs);
        }
        /* the evidence, 0 at the row's foot and 1 at its head, and the light's threshold dashed */
        put(h, "<polyline fill=\"none\" stroke=\"#fff\" stroke-width=\"1.5\" points=\"");
        for (size_t i = 0; i < s->n; i++)
            if (!isnan(L->evidence[l][i]))
                put(h, "%.1f,%.1f ", 90 + cw * ((double)i + 0.5), 26 + 24 * l - 18 * fmax(0, fmin(1, L->evidence[l][i])));
        put(h, "\"/>");
        if (!isnan(L->evidence_threshold[l]))
            put(h, "<line x1=\"90\" x2=\"%.1f\" y1=\"%.1f\" y2=\"%.1f\" stroke=\"#fff\" stroke-dasharray=\"3 3\"/>", 90 + cw * (double)s->n,
                26 + 24 * l - 18 * L->evidence_threshold[l], 26 + 24 * l - 18 * L->evidence_threshold[l]);
    }
    put(h, "<text x=\"2\" y=\"%d\">detections</text>", 22 + 24 * L->n);
    for (size_t i = 0; i < s->n; i++) {
        long nd = (long)detections_in(dets, i), bar = 6 * (nd > 3 ? 3 : nd);
        put(h, "<rect x=\"%.1f\" y=\"%d\" width=\"%.1f\" height=\"%ld\" fill=\"#c44\"><title>%s: %ld</title></rect>", 90 + cw * (double)i,
            26 + 24 * L->n - (int)bar, cw - 1, bar, html(eb, sizeof eb, s->frames[i].name), nd);
    }
    put(h, "</svg><p>colour: on; black: off; light grey: out of view or unregistered. White line: how well the frame shows the light's highlight in and around its predicted outline (0 at the foot of the row, 1 at its head; dashed: the light's threshold); the state weighs it over the whole sequence. Red bars: detected highlights per frame.</p>");
}

static void html_agreement(sbuf *h, const jm_scene *s, const double *agree, double cw)
{
    char eb[8192];
    put(h, "<h2>Detection and prediction agreement</h2><svg id=\"agreement\" width=\"%.0f\" height=\"130\">", 100 + cw * (double)s->n);
    for (int k = 0; k <= 4; k++)
        put(h, "<line x1=\"88\" x2=\"%.0f\" y1=\"%d\" y2=\"%d\" stroke=\"#ddd\"/><text x=\"2\" y=\"%d\">%.2f</text>", 90 + cw * (double)s->n,
            110 - 25 * k, 110 - 25 * k, 114 - 25 * k, 0.25 * k);
    for (size_t i = 0; i < s->n; i++) {
        if (agree[i] < 0) continue;
        put(h, "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"#557\"><title>%s: IoU %.3f</title></rect>", 90 + cw * (double)i,
            110 - 100 * agree[i], cw - 1, 100 * agree[i], html(eb, sizeof eb, s->frames[i].name), agree[i]);
    }
    put(h, "</svg><p>per frame: IoU of the detected highlights and the predicted masks (all lights); no bar where both are empty.</p>");
}

/* The reconstruction check of plane.json (issue: poses on tiled floors). */
static void html_check(sbuf *h, const json_t *chk)
{
    if (!chk) return;
    put(h, "<h2>Reconstruction check</h2><table>");
    const json_t *ag = json_object_get(chk, "agreement");
    if (json_is_number(ag))
        put(h, "<tr><td>verified matches that agree with the plane's homographies (within %.0f px): median pair / all</td><td>%.1f%% / %.1f%% (need %.0f%%)</td></tr>",
            jm_json_num(chk, "tolerance_px"), 100 * jm_json_num(chk, "agreement_pair_median"), 100 * json_number_value(ag),
            100 * jm_json_num(chk, "min_agreement"));
    else
        put(h, "<tr><td>verified matches against the plane's homographies</td><td>not measured (no COLMAP database)</td></tr>");
    put(h, "<tr><td>focal length: model / implied by the plane's homographies</td><td>%.1f px / ", jm_json_num(chk, "focal_px"));
    if (json_is_number(json_object_get(chk, "focal_from_homographies_px"))) put(h, "%.1f px", jm_json_num(chk, "focal_from_homographies_px"));
    else put(h, "not measured");
    put(h, "</td></tr><tr><td>largest distortion displacement</td><td>%.1f px</td></tr>"
           "<tr><td>plane inlier RMS / median camera-to-point distance</td><td>%.4f</td></tr></table>",
        jm_json_num(chk, "distortion_max_px"), jm_json_num(chk, "plane_rms_relative"));
}

static void html_timings(sbuf *h, const json_t *timing)
{
    put(h, "<h2>Stage timings</h2><table><tr><th>stage</th><th>seconds</th></tr>");
    static const char *const order[] = {"frames", "sfm", "plane", "detect", "tracks", "quadrics", "predict", NULL};
    for (const char *const *k = order; *k; k++) {
        json_t *v = json_object_get(timing, *k);
        if (v) put(h, "<tr><td>%s</td><td>%.2f</td></tr>", *k, json_number_value(v));
    }
    put(h, "<tr><td>export</td><td>(running while this was written)</td></tr>");
    put(h, "</table>");
}

/* The plane's diffuse map, when the detect stage built one (detect.diffuse_map). */
static void html_diffuse(sbuf *h, const char *ws)
{
    char path[4096];
    jm_ws_path(path, sizeof path, ws, "plane_diffuse.png");
    if (!jm_is_file(path)) return;
    put(h, "<h2>The plane's diffuse map</h2><img src=\"plane_diffuse.png\" alt=\"diffuse map\" style=\"max-width:100%%;image-rendering:pixelated\">"
           "<p>Every registered frame warped onto the plane, the median of each plane point's views (linear whiteness, shown in "
           "sRGB; black: seen by too few views). Highlights are measured against it. The map, its view counts and spreads, and "
           "each frame's gain are in plane_diffuse.exr.</p>");
}

int jm_export_report(jm_ctx *ctx, const jm_scene *s, const jm_lights *L, const double *agree)
{
    char path[4096], eb[8192], eb2[8192];
    json_t *rep = json_object(), *timing = stage_seconds(ctx->ws), *dets = NULL, *plane = NULL;
    jm_ws_path(path, sizeof path, ctx->ws, "detections.json");
    jm_json_load(path, &dets);
    jm_ws_path(path, sizeof path, ctx->ws, "plane.json");
    jm_json_load(path, &plane);
    jm_clear_error();
    json_t *chk = json_object_get(plane, "check");
    if (chk) json_object_set(rep, "reconstruction_check", chk);
    json_object_set_new(rep, "lights", report_lights(s, L));
    json_object_set_new(rep, "frames", report_frames(s, L, dets, agree));
    json_object_set(rep, "stage_seconds", timing);
    jm_ws_path(path, sizeof path, ctx->ws, "report.json");
    int rc = jm_json_save(rep, path);

    topview tv = {0};
    if (!rc) rc = topview_init(s, L, &tv);
    sbuf h = {0};
    put(&h, "<!doctype html><html><head><meta charset=\"utf-8\"><title>jolimas report</title><style>"
            "body{font-family:sans-serif;margin:2em;max-width:70em}svg{background:#fafafa;border:1px solid #ccc}"
            "td,th{padding:2px 8px;text-align:right}</style></head><body><h1>jolimas report</h1>");
    put(&h, "<p>%zu frames, %d light(s). Input: %s. Workspace: %s</p>", s->n, L->n, html(eb, sizeof eb, ctx->input),
        html(eb2, sizeof eb2, ctx->ws));
    double cw = s->n ? fmin(20, 760.0 / (double)s->n) : 1;
    if (!rc) {
        html_topview(&h, s, L, &tv);
        html_timeline(&h, s, L, dets, cw);
        html_agreement(&h, s, agree, cw);
        html_check(&h, chk);
        html_diffuse(&h, ctx->ws);
        html_timings(&h, timing);
    }
    put(&h, "</body></html>\n");
    jm_ws_path(path, sizeof path, ctx->ws, "report.html");
    if (!rc) rc = h.s ? jm_write_file_atomic(path, h.s, h.n) : jm_nomem("report");
    free(h.s);
    free(tv.cam);
    free(tv.light);
    free(tv.ends);
    json_decref(dets);
    json_decref(plane);
    json_decref(timing);
    json_decref(rep);
    return rc;
}
