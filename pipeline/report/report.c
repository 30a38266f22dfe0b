/* report.json and a self-contained report.html (thumbnails as data: URIs, inline SVG plots). */
#include "report.h"

#include "../../core/numeric.h"
#include "../../core/status.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../specular/quadric.h"
#include "html.h"
#include "report_plots.h"
#include "../workspace/detections_file.h"
#include "../workspace/diffuse_file.h"
#include "../workspace/plane_file.h"
#include "../workspace/workspace.h"
#include "../workspace/guard.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define REPORT_JSON "report.json"

#define TAIL_MARK "<!--jolimas:tail-->"

int jm_report_data_alloc(jm_report_data *d, size_t n, int nl)
{
    size_t k = n ? n : 1;
    d->agree = calloc(k, sizeof *d->agree);
    d->light_iou = malloc(k * (size_t)(nl > 0 ? nl : 1) * sizeof *d->light_iou);
    d->sheet = calloc(k, 1);
    d->thumb = calloc(k, sizeof *d->thumb);
    d->thumb_n = calloc(k, sizeof *d->thumb_n);
    d->overlay = calloc(k, 1);
    if (!d->agree || !d->light_iou || !d->sheet || !d->thumb || !d->thumb_n || !d->overlay) {
        jm_report_data_free(d, 0);
        return jm_nomem("report");
    }
    for (size_t i = 0; i < n * (size_t)nl; i++) d->light_iou[i] = NAN;
    return JM_OK;
}

void jm_report_data_free(jm_report_data *d, size_t n)
{
    for (size_t i = 0; d->thumb && i < n; i++) free(d->thumb[i]);
    free(d->agree), free(d->light_iou), free(d->sheet), free(d->thumb), free(d->thumb_n), free(d->overlay);
    memset(d, 0, sizeof *d);
}

int jm_report_thumb_factor(int width) { return width > 240 ? (width + 239) / 240 : 1; }

void jm_report_pick_sheet(const jm_scene *s, int every_frame, jm_report_data *d)
{
    size_t cand = 0, c = 0;
    for (size_t i = 0; i < s->n; i++) cand += every_frame || s->frames[i].key;
    size_t k = (cand + 119) / 120;
    for (size_t i = 0; i < s->n; i++)
        if (every_frame || s->frames[i].key) d->sheet[i] = c++ % k == 0;
}

static int predicted_only(const jm_lights *L, const jm_report_data *d, int l, size_t i)
{
    double v = d->light_iou[i * (size_t)L->n + (size_t)l];
    return L->state[l][i] == JM_LIGHT_ON && !isnan(v) && v < JM_REPORT_MISS_IOU;
}

/* Per light: frames fitted and their median IoU; every lit frame, and the lit frames not fitted
 * (held out by quadrics.fit_frames, or left out by the fit), with the median IoU of prediction and
 * detection there; and the frames predicted but not detected. */
typedef struct {
    int fit, held, lit, missed;
    double fit_iou, held_iou, lit_iou;
} light_stats;

static light_stats stats_of(const jm_scene *s, const jm_lights *L, const jm_report_data *d, int l)
{
    light_stats st = {0};
    double *a = malloc((s->n ? s->n : 1) * sizeof *a), *b = malloc((s->n ? s->n : 1) * sizeof *b), *c = malloc((s->n ? s->n : 1) * sizeof *c);
    if (!a || !b || !c) {
        free(a), free(b), free(c);
        st.fit_iou = st.held_iou = st.lit_iou = NAN;
        return st;
    }
    for (size_t i = 0; i < s->n; i++) {
        double v = d->light_iou[i * (size_t)L->n + (size_t)l];
        if (L->state[l][i] == JM_LIGHT_ON && !isnan(v)) c[st.lit++] = v;
        if (!isnan(L->fit_iou[l][i])) a[st.fit++] = L->fit_iou[l][i];
        else if (L->state[l][i] == JM_LIGHT_ON && !isnan(v)) b[st.held++] = v;
        st.missed += predicted_only(L, d, l, i);
    }
    st.fit_iou = st.fit ? jm_median(a, (size_t)st.fit) : NAN;
    st.held_iou = st.held ? jm_median(b, (size_t)st.held) : NAN;
    st.lit_iou = st.lit ? jm_median(c, (size_t)st.lit) : NAN;
    free(a), free(b), free(c);
    return st;
}

static json_t *num_or_null(double v) { return isfinite(v) ? json_real(v) : json_null(); }

static json_t *report_frames(const jm_scene *s, const jm_lights *L, const size_t *ndet, const jm_report_data *d)
{
    json_t *frames = json_array();
    for (size_t i = 0; i < s->n; i++) {
        json_t *f = json_object(), *st = json_array(), *ev = json_array(), *li = json_array(), *po = json_array();
        json_object_set_new(f, "name", json_string(s->frames[i].name));
        json_object_set_new(f, "registered", json_boolean(s->frames[i].registered));
        json_object_set_new(f, "detections", json_integer((json_int_t)ndet[i]));
        json_object_set_new(f, "detect_predict_iou", d->agree[i] >= 0 ? json_real(d->agree[i]) : json_null());
        for (int l = 0; l < L->n; l++) {
            json_array_append_new(st, json_string(jm_light_state_names[L->state[l][i]]));
            json_array_append_new(ev, num_or_null(L->evidence[l][i]));
            json_array_append_new(li, num_or_null(d->light_iou[i * (size_t)L->n + (size_t)l]));
            json_array_append_new(po, json_boolean(predicted_only(L, d, l, i)));
        }
        json_object_set_new(f, "states", st);
        json_object_set_new(f, "evidence", ev);
        json_object_set_new(f, "light_iou", li);
        json_object_set_new(f, "predicted_only", po);
        json_array_append_new(frames, f);
    }
    return frames;
}

static json_t *report_lights(const jm_scene *s, const jm_lights *L, const jm_report_data *d)
{
    json_t *lights = json_array();
    for (int l = 0; l < L->n; l++) {
        jm_ellipsoid e;
        jm_segment sg;
        json_t *o = json_object();
        json_object_set_new(o, "id", json_integer(l));
        jm_lights_segment(L, l, &sg);
        json_object_set_new(o, "kind", json_string(jm_lights_kind(L, l)));
        if (!jm_segment_is_compact(&sg)) json_object_set_new(o, "length", json_real(2 * sqrt(jm_vec3_dot(sg.h, sg.h))));
        if (jm_segment_is_panel(&sg)) json_object_set_new(o, "width", json_real(2 * sqrt(jm_vec3_dot(sg.g, sg.g))));
        if (!L->seen[l] && jm_dual_to_ellipsoid(L->Q + 16 * l, &e) == JM_OK) {
            json_object_set_new(o, "center", jm_json_darray(e.center, 3));
            json_object_set_new(o, "axes", jm_json_darray(e.axes, 3));
            json_object_set_new(o, "height_above_plane", json_real(jm_plane_distance(&s->plane, e.center)));
        }
        int count[3] = {0};
        for (size_t i = 0; i < s->n; i++) count[L->state[l][i]]++;
        json_object_set_new(o, "frames_on", json_integer(count[JM_LIGHT_ON]));
        json_object_set_new(o, "frames_off", json_integer(count[JM_LIGHT_OFF]));
        json_object_set_new(o, "frames_out", json_integer(count[JM_LIGHT_OUT]));
        light_stats st = stats_of(s, L, d, l);
        json_object_set_new(o, "fit_frames", json_integer(st.fit));
        json_object_set_new(o, "fit_iou_median", num_or_null(st.fit_iou));
        json_object_set_new(o, "lit_frames", json_integer(st.lit));
        json_object_set_new(o, "lit_iou_median", num_or_null(st.lit_iou));
        json_object_set_new(o, "unfitted_frames", json_integer(st.held));
        json_object_set_new(o, "unfitted_iou_median", num_or_null(st.held_iou));
        json_object_set_new(o, "predicted_only_frames", json_integer(st.missed));
        json_object_set_new(o, "rms_px", json_pack("{s:o, s:o}", "linear", num_or_null(L->rms_linear[l]), "refined", num_or_null(L->rms_refined[l])));
        if (L->kind_choice[l][0]) json_object_set_new(o, "kind_choice", json_string(L->kind_choice[l]));
        json_array_append_new(lights, o);
    }
    return lights;
}

static void html_sheet(jm_sbuf *h, const jm_scene *s, const jm_lights *L, const jm_report_data *d)
{
    char eb[1024];
    size_t shown = 0;
    int k = jm_report_thumb_factor(s->width);
    for (size_t i = 0; i < s->n; i++) shown += d->thumb[i] != NULL;
    jm_put(h, "<h2 id=\"sheet-h\">Contact sheet</h2><p>%zu of %zu frames. Detected highlights are tinted red, each lit light's predicted "
              "outline is drawn in its colour; a frame where a light is predicted but not detected is framed in red and names the light. "
              "Click a thumbnail for its full overlay.</p><div class=\"sheet\" id=\"sheet\">",
           shown, s->n);
    for (size_t i = 0; i < s->n; i++) {
        if (!d->thumb[i]) continue;
        int miss = 0;
        for (int l = 0; l < L->n; l++) miss |= predicted_only(L, d, l, i);
        jm_put(h, "<figure%s>", miss ? " class=\"miss\"" : "");
        if (d->overlay[i]) {
            char rel[1200];
            jm_ws_stem_path(rel, sizeof rel, "overlays", s->frames[i].name, ".jpg");
            jm_put(h, "<a href=\"%s\">", jm_html(eb, sizeof eb, rel));
        }
        jm_put(h, "<img width=\"%d\" height=\"%d\" alt=\"%s\" src=\"data:image/jpeg;base64,", (s->width + k - 1) / k, (s->height + k - 1) / k,
               jm_html(eb, sizeof eb, s->frames[i].name));
        jm_put_base64(h, d->thumb[i], d->thumb_n[i]);
        jm_put(h, "\">%s<figcaption>%s%s", d->overlay[i] ? "</a>" : "", jm_html(eb, sizeof eb, s->frames[i].name),
               s->frames[i].registered ? "" : " (not registered)");
        for (int l = 0; l < L->n; l++) {
            if (L->state[l][i] != JM_LIGHT_ON) continue;
            int m = predicted_only(L, d, l, i);
            jm_put(h, " <span class=\"chip%s\" style=\"border-color:%s\">%d%s</span>", m ? " missed" : "", jm_report_colours[l % 6], l,
                   m ? " predicted, not detected" : "");
        }
        jm_put(h, "</figcaption></figure>");
    }
    jm_put(h, "</div>");
}

/* A number of a report.json light as text (fmt), or "-" when it has none. */
static const char *num_text(char *out, size_t n, const json_t *o, const char *key, const char *fmt)
{
    const json_t *v = json_object_get(o, key);
    if (json_is_number(v)) snprintf(out, n, fmt, json_number_value(v));
    else snprintf(out, n, "-");
    return out;
}

/* The lights' table, from report.json's light entries (report_lights): nothing is computed twice. */
static void html_lights_table(jm_sbuf *h, const json_t *lights, int held_out)
{
    jm_put(h, "<table id=\"lights\"><tr><th>light</th><th>kind</th><th>centre (x, y, z)</th><th>height above plane</th><th>size</th>"
              "<th>on / off / out of view</th><th>fitted on (median IoU)</th><th>contour RMS linear / refined</th>"
              "<th>every lit frame: median IoU (frames)</th><th>%s: median IoU (frames)</th><th>predicted, not detected</th></tr>",
           held_out ? "held out of the fit" : "lit, not fitted");
    size_t k;
    const json_t *o;
    json_array_foreach((json_t *)lights, k, o) {
        char a[32], b[32], c[32];
        const char *kind = json_string_value(json_object_get(o, "kind"));
        double ctr[3], ax[3];
        int ok = !jm_json_get_darray(json_object_get(o, "center"), ctr, 3) && !jm_json_get_darray(json_object_get(o, "axes"), ax, 3);
        jm_put(h, "<tr><td style=\"color:%s\">&#9679; %zu</td><td>%s</td>", jm_report_colours[k % 6], k, kind);
        if (ok) jm_put(h, "<td>%.3f, %.3f, %.3f</td><td>%s</td>", ctr[0], ctr[1], ctr[2], num_text(a, sizeof a, o, "height_above_plane", "%.3f"));
        else jm_put(h, "<td>-</td><td>-</td>");
        if (!ok) jm_put(h, "<td>-</td>");
        else if (!strcmp(kind, "quadric")) jm_put(h, "<td>semi-axes %.3f, %.3f, %.3f</td>", ax[0], ax[1], ax[2]);
        else if (!strcmp(kind, "panel"))
            jm_put(h, "<td>%s x %s, bead %.3f</td>", num_text(a, sizeof a, o, "length", "%.3f"), num_text(b, sizeof b, o, "width", "%.3f"), ax[0]);
        else jm_put(h, "<td>length %s, bead %.3f</td>", num_text(a, sizeof a, o, "length", "%.3f"), ax[0]);
        jm_put(h, "<td>%lld / %lld / %lld</td>", (long long)json_integer_value(json_object_get(o, "frames_on")),
               (long long)json_integer_value(json_object_get(o, "frames_off")), (long long)json_integer_value(json_object_get(o, "frames_out")));
        jm_put(h, "<td>%lld (%s)</td>", (long long)json_integer_value(json_object_get(o, "fit_frames")), num_text(a, sizeof a, o, "fit_iou_median", "%.3f"));
        const json_t *rms = json_object_get(o, "rms_px");
        jm_put(h, "<td>%s / %s px</td>", num_text(b, sizeof b, rms, "linear", "%.2f"), num_text(c, sizeof c, rms, "refined", "%.2f"));
        jm_put(h, "<td>%s (%lld)</td>", num_text(a, sizeof a, o, "lit_iou_median", "%.3f"), (long long)json_integer_value(json_object_get(o, "lit_frames")));
        jm_put(h, "<td>%s (%lld)</td><td>%lld</td></tr>", num_text(a, sizeof a, o, "unfitted_iou_median", "%.3f"),
               (long long)json_integer_value(json_object_get(o, "unfitted_frames")), (long long)json_integer_value(json_object_get(o, "predicted_only_frames")));
    }
    jm_put(h, "</table><p>Centres and sizes in the model's units and axes (COLMAP's world). IoU: of the light's predicted mask and the "
              "detections near it. %s</p>",
           held_out ? "Held out: the lit frames quadrics.fit_frames kept out of the fit, a test of the prediction."
                    : "Lit, not fitted: the lit frames whose detection the fit left out (no match, a merged or cut blob, an outlier), "
                      "so their IoU is low by construction; every frame was offered to the fit (quadrics.fit_frames = all).");
    int any = 0;
    json_array_foreach((json_t *)lights, k, o) {
        const char *why = json_string_value(json_object_get(o, "kind_choice"));
        if (!why) continue;
        char eb[1100];
        jm_put(h, "%s<li>light %zu: %s</li>",
               any++ ? "" : "<p>Each light's kind, chosen by how each kind predicts its track's own highlights in views it was fitted without "
                            "(cross-validation):</p><ul id=\"kinds\">",
               k, jm_html(eb, sizeof eb, why));
    }
    if (any) jm_put(h, "</ul>");
}

/* The reconstruction check of plane.json (issue: poses on tiled floors). */
static void html_check(jm_sbuf *h, const json_t *chk)
{
    if (!chk) return;
    jm_put(h, "<h2>Reconstruction check</h2><table>");
    const json_t *ag = json_object_get(chk, "agreement");
    if (json_is_number(ag))
        jm_put(h, "<tr><td>verified matches that agree with the plane's homographies (within %.0f px): median pair / all</td><td>%.1f%% / %.1f%% (need %.0f%%)</td></tr>",
               jm_json_num(chk, "tolerance_px"), 100 * jm_json_num(chk, "agreement_pair_median"), 100 * json_number_value(ag),
               100 * jm_json_num(chk, "min_agreement"));
    else
        jm_put(h, "<tr><td>verified matches against the plane's homographies</td><td>not measured (no COLMAP database)</td></tr>");
    jm_put(h, "<tr><td>focal length: model / implied by the plane's homographies</td><td>%.1f px / ", jm_json_num(chk, "focal_px"));
    if (json_is_number(json_object_get(chk, "focal_from_homographies_px"))) jm_put(h, "%.1f px", jm_json_num(chk, "focal_from_homographies_px"));
    else jm_put(h, "not measured");
    jm_put(h, "</td></tr>");
    const json_t *vc = json_object_get(chk, "view_check");
    if (json_is_object(vc)) {
        const json_t *w = json_object_get(vc, "worst");
        jm_put(h, "<tr><td>view check (each image against its nearest, blurred %.0f px, through the poses and the plane): pairs that line up "
                  "better away from the poses</td><td>%lld of %lld (%s matching)",
               jm_json_num(vc, "sigma_px"), (long long)json_integer_value(json_object_get(vc, "disagree")),
               (long long)json_integer_value(json_object_get(vc, "pairs")), json_string_value(json_object_get(vc, "matching")));
        if (json_is_object(w)) {
            char e1[600], e2[600];
            double o[2] = {0, 0};
            jm_json_get_darray(json_object_get(w, "offset_px"), o, 2);
            jm_put(h, "; the worst, %s and %s: %.0f px off, median difference %.2f against %.2f", jm_html(e1, sizeof e1, json_string_value(json_object_get(w, "a"))),
                   jm_html(e2, sizeof e2, json_string_value(json_object_get(w, "b"))), hypot(o[0], o[1]), jm_json_num(w, "mad"), jm_json_num(w, "mad_model"));
        }
        jm_put(h, "</td></tr>");
    }
    const json_t *pt = json_object_get(chk, "plane_tracking");
    if (json_is_object(pt))
        jm_put(h, "<tr><td>plane tracked from frame to frame: steps, fewest corners, steps where the motion most corners supported lined the "
                  "images up worse than another</td><td>%lld, %lld, %lld</td></tr>",
               (long long)json_integer_value(json_object_get(pt, "steps")), (long long)json_integer_value(json_object_get(pt, "weakest_inliers")),
               (long long)json_integer_value(json_object_get(pt, "chosen_against_most_corners")));
    jm_put(h, "<tr><td>largest distortion displacement</td><td>%.1f px</td></tr>"
              "<tr><td>plane inlier RMS / median camera-to-point distance</td><td>%.4f</td></tr></table>",
           jm_json_num(chk, "distortion_max_px"), jm_json_num(chk, "plane_rms_relative"));
}

/* The plane's diffuse map, when the detect stage built one (detect.diffuse_map). */
static void html_diffuse(jm_sbuf *h, const char *ws)
{
    char *png = NULL;
    size_t n = 0;
    if (jm_diffuse_file_preview(ws, &png, &n) || !png) {
        jm_clear_error();
        return;
    }
    jm_put(h, "<h2>The plane's diffuse map</h2><img id=\"diffuse\" alt=\"diffuse map\" style=\"max-width:36em;image-rendering:pixelated\" "
              "src=\"data:image/png;base64,");
    jm_put_base64(h, (const unsigned char *)png, n);
    free(png);
    jm_put(h, "\"><p>Every registered frame warped onto the plane, the median of each plane point's views (linear whiteness, shown in "
              "sRGB; black: seen by too few views). Highlights are measured against it. The map, its view counts and spreads, and "
              "each frame's gain are in plane_diffuse.exr.</p>");
}

/* Stage timings and the warnings each stage logged, from the manifest (the page's tail). */
static void html_tail(jm_sbuf *h, const json_t *man)
{
    char eb[4096];
    const char *k;
    json_t *r;
    json_int_t nw = 0;
    jm_put(h, TAIL_MARK "<h2 id=\"timings-h\">Stage timings</h2><table id=\"timings\"><tr><th>stage</th><th>status</th><th>seconds</th>"
              "<th>peak memory (MiB)</th><th>warnings</th></tr>");
    const json_t *recs = json_object_get(man, "stages");
    for (const char *const *sn = jm_stage_names; *sn; sn++) {
        if (!(r = json_object_get(recs, k = *sn))) continue;
        const char *st = json_string_value(json_object_get(r, "status"));
        char sec[32] = "-", rss[32] = "-";
        if (json_is_number(json_object_get(r, "seconds"))) snprintf(sec, sizeof sec, "%.2f", jm_json_num(r, "seconds"));
        if (json_is_number(json_object_get(r, "peak_rss_mib"))) snprintf(rss, sizeof rss, "%.0f", jm_json_num(r, "peak_rss_mib"));
        jm_put(h, "<tr><td>%s</td><td>%s</td><td>%s</td><td>%s</td><td>%lld</td></tr>", jm_html(eb, sizeof eb, k), st ? st : "?", sec, rss,
               (long long)json_integer_value(json_object_get(r, "warnings_total")));
        nw += json_integer_value(json_object_get(r, "warnings_total"));
    }
    jm_put(h, "</table><h2 id=\"warnings-h\">Warnings</h2>");
    if (!nw) jm_put(h, "<p id=\"warnings\">none</p>");
    else jm_put(h, "<ul id=\"warnings\">");
    for (const char *const *sn = jm_stage_names; *sn; sn++) {
        if (!(r = json_object_get(recs, k = *sn))) continue;
        json_t *ws = json_object_get(r, "warnings"), *w;
        size_t i;
        char sb[256];
        json_array_foreach(ws, i, w) jm_put(h, "<li><b>%s</b>: %s</li>", jm_html(sb, sizeof sb, k), jm_html(eb, sizeof eb, json_string_value(w)));
        json_int_t more = json_integer_value(json_object_get(r, "warnings_total")) - (json_int_t)json_array_size(ws);
        if (more > 0) jm_put(h, "<li><b>%s</b>: and %lld more (see the log)</li>", jm_html(sb, sizeof sb, k), (long long)more);
    }
    jm_put(h, "%s</body></html>\n", nw ? "</ul>" : "");
}

/* The manifest's stage seconds and warnings, as report.json keeps them. */
static void json_tail(json_t *rep, const json_t *man)
{
    json_t *sec = json_object(), *warn = json_array(), *r, *w;
    const char *k;
    size_t i;
    json_object_foreach(json_object_get(man, "stages"), k, r) {
        if (json_is_number(json_object_get(r, "seconds"))) json_object_set(sec, k, json_object_get(r, "seconds"));
        json_array_foreach(json_object_get(r, "warnings"), i, w) json_array_append_new(warn, json_pack("{s:s, s:O}", "stage", k, "text", w));
    }
    json_object_set_new(rep, "stage_seconds", sec);
    json_object_set_new(rep, "warnings", warn);
}

/* Detected highlights per frame (0 where detections.json cannot be read). */
static size_t *detection_counts(const char *ws, size_t n)
{
    size_t *c = calloc(n ? n : 1, sizeof *c);
    if (c && jm_detections_file_counts(ws, n, c)) jm_clear_error();
    return c;
}

static const char STYLE[] =
    "body{font-family:sans-serif;margin:2em;max-width:80em}svg{background:#fafafa;border:1px solid #ccc}"
    "td,th{padding:2px 8px;text-align:right}.sheet,.views{display:flex;flex-wrap:wrap;gap:6px;align-items:flex-start}"
    "figure{margin:0;border:2px solid #ddd;padding:2px}figure.miss{border-color:#d00}figcaption{font-size:11px;max-width:240px}"
    ".chip{border:2px solid;border-radius:3px;padding:0 3px;margin-left:2px;white-space:nowrap;display:inline-block}.chip.missed{background:#fdd;color:#900}";

static void html_page(jm_sbuf *h, const jm_ctx *ctx, const jm_scene *s, const jm_lights *L, const jm_report_data *d, const size_t *ndet,
                      const json_t *rep, const json_t *man)
{
    char eb[8192], eb2[8192];
    size_t keys = 0, reg = 0;
    for (size_t i = 0; i < s->n; i++) keys += s->frames[i].key != 0, reg += s->frames[i].registered != 0;
    jm_put(h, "<!doctype html><html><head><meta charset=\"utf-8\"><title>jolimas report</title><style>%s</style></head><body><h1>jolimas report</h1>",
           STYLE);
    jm_put(h, "<p>%zu frames (%zu keyframes), %zu registered, %d light(s). Input: %s. Workspace: %s</p>", s->n, keys, reg, L->n,
           jm_html(eb, sizeof eb, ctx->input), jm_html(eb2, sizeof eb2, ctx->ws));
    jm_put(h, "<p><a href=\"#sheet-h\">contact sheet</a> &middot; <a href=\"#lights-h\">lights</a> &middot; <a href=\"#timeline-h\">on/off "
              "timeline</a> &middot; <a href=\"#timings-h\">stage timings</a> &middot; <a href=\"#warnings-h\">warnings</a></p>");
    html_sheet(h, s, L, d);
    jm_put(h, "<h2 id=\"lights-h\">Lights</h2>");
    jm_report_views(h, s, L);
    html_lights_table(h, json_object_get(rep, "lights"), strcmp(ctx->cfg.quadrics.fit_frames, "all") != 0);
    double cw = s->n ? fmin(20, 760.0 / (double)s->n) : 1;
    jm_report_timeline(h, s, L, ndet, cw);
    jm_report_agreement(h, s, d->agree, cw);
    html_check(h, json_object_get(rep, "reconstruction_check"));
    html_diffuse(h, ctx->ws);
    html_tail(h, man);
}

int jm_export_report(jm_ctx *ctx, const jm_scene *s, const jm_lights *L, const jm_report_data *d)
{
    char path[4096];
    json_t *man = NULL;
    jm_plane_record pr = {0};
    size_t *ndet = detection_counts(ctx->ws, s->n);
    if (jm_plane_file_record(ctx->ws, &pr)) jm_clear_error();
    int rc = ndet ? jm_manifest_load(ctx->ws, &man) : jm_nomem("report");
    json_t *rep = json_object(), *chk = pr.check;
    if (!rc) {
        if (chk) json_object_set(rep, "reconstruction_check", chk);
        json_object_set_new(rep, "lights", report_lights(s, L, d));
        json_object_set_new(rep, "frames", report_frames(s, L, ndet, d));
        json_tail(rep, man);
        jm_ws_path(path, sizeof path, ctx->ws, REPORT_JSON);
        rc = jm_json_save(rep, path);
    }
    jm_sbuf h = {0};
    if (!rc) html_page(&h, ctx, s, L, d, ndet, rep, man);
    jm_ws_path(path, sizeof path, ctx->ws, "report.html");
    if (!rc) rc = h.nomem || !h.s ? jm_nomem("report") : jm_write_file_atomic(path, h.s, h.n);
    free(h.s);
    free(ndet);
    json_decref(man), json_decref(pr.check), json_decref(rep);
    return rc;
}

int jm_report_finish(const char *ws)
{
    char path[4096], *html = NULL;
    json_t *man = NULL, *rep = NULL;
    jm_ws_path(path, sizeof path, ws, "report.html");
    if (!jm_is_file(path)) return JM_OK;
    int rc = jm_manifest_load(ws, &man);
    if (!rc) rc = jm_read_file(path, &html, NULL);
    const char *mark = rc ? NULL : strstr(html, TAIL_MARK);
    if (mark) {
        jm_sbuf h = {0};
        jm_put(&h, "%.*s", (int)(mark - html), html);
        html_tail(&h, man);
        rc = h.nomem ? jm_nomem("report") : jm_write_file_atomic(path, h.s, h.n);
        free(h.s);
    }
    jm_ws_path(path, sizeof path, ws, REPORT_JSON);
    if (!rc && jm_is_file(path) && !(rc = jm_json_load(path, &rep))) {
        json_tail(rep, man);
        rc = jm_json_save(rep, path);
    }
    free(html);
    json_decref(man), json_decref(rep);
    return rc;
}

int jm_report_load(const char *ws, json_t **rep)
{
    char path[4096];
    *rep = NULL;
    int rc = jm_ws_path(path, sizeof path, ws, REPORT_JSON);
    if (!rc && jm_is_file(path)) rc = jm_json_load(path, rep);
    return rc;
}
