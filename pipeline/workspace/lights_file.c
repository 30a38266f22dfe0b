#include "lights_file.h"

#include "../../core/numeric.h"
#include "../../core/status.h"
#include "../../io/json.h"
#include "../../io/fs.h"
#include "../../specular/quadric.h"
#include "workspace.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LIGHTS_FILE "lights.json"

int jm_lights_file_present(const char *ws) { return jm_ws_has_file(ws, LIGHTS_FILE); }

int jm_lights_file_path(const char *ws, char *out, size_t n) { return jm_ws_path(out, n, ws, LIGHTS_FILE); }

const char *const jm_light_state_names[3] = {"out", "on", "off"};

void jm_lights_free(jm_lights *L)
{
    if (!L) return;
    for (int l = 0; l < L->n; l++) {
        if (L->state) free(L->state[l]);
        if (L->fit_iou) free(L->fit_iou[l]);
        if (L->evidence) free(L->evidence[l]);
        if (L->seen) free(L->seen[l]);
    }
    free(L->seen);
    free(L->state);
    free(L->fit_iou);
    free(L->evidence);
    free(L->Q);
    free(L->Q_linear);
    free(L->half);
    free(L->half2);
    free(L->bulge);
    free(L->profile);
    free(L->evidence_threshold);
    free(L->rms_linear);
    free(L->rms_refined);
    free(L->refinement);
    free(L->kind_choice);
    memset(L, 0, sizeof *L);
}

int jm_lights_alloc(jm_lights *L, int n, size_t nframes)
{
    memset(L, 0, sizeof *L);
    size_t k = (size_t)(n > 0 ? n : 1), f = nframes ? nframes : 1;
    L->n = n;
    L->nframes = nframes;
    L->Q = calloc(k, 16 * sizeof(double));
    L->Q_linear = calloc(k, 16 * sizeof(double));
    L->half = calloc(k, 3 * sizeof(double));
    L->half2 = calloc(k, 3 * sizeof(double));
    L->bulge = calloc(k, sizeof(double));
    L->state = calloc(k, sizeof *L->state);
    L->fit_iou = calloc(k, sizeof *L->fit_iou);
    L->evidence = calloc(k, sizeof *L->evidence);
    L->profile = calloc(k, sizeof *L->profile);
    L->evidence_threshold = calloc(k, sizeof(double));
    L->rms_linear = calloc(k, sizeof(double));
    L->rms_refined = calloc(k, sizeof(double));
    L->refinement = calloc(k, sizeof *L->refinement);
    L->kind_choice = calloc(k, sizeof *L->kind_choice);
    L->seen = calloc(k, sizeof *L->seen);
    int bad = !L->Q || !L->Q_linear || !L->half || !L->half2 || !L->bulge || !L->state || !L->fit_iou || !L->evidence || !L->profile || !L->evidence_threshold || !L->rms_linear ||
              !L->rms_refined || !L->refinement || !L->kind_choice || !L->seen;
    for (int l = 0; l < n && !bad; l++) L->evidence_threshold[l] = NAN;
    for (int l = 0; l < n && !bad; l++) {
        L->state[l] = calloc(f, 1);
        L->fit_iou[l] = malloc(f * sizeof(double));
        L->evidence[l] = malloc(f * sizeof(double));
        bad = !L->state[l] || !L->fit_iou[l] || !L->evidence[l];
        for (size_t i = 0; i < nframes && !bad; i++) L->fit_iou[l][i] = L->evidence[l][i] = NAN;
    }
    if (bad) {
        jm_lights_free(L);
        return jm_nomem(NULL);
    }
    return JM_OK;
}

void jm_lights_segment(const jm_lights *L, int l, jm_segment *s)
{
    memcpy(s->Q, L->Q + 16 * l, sizeof s->Q);
    memcpy(s->h, L->half + 3 * l, sizeof s->h), memcpy(s->g, L->half2 + 3 * l, sizeof s->g);
    s->bulge = L->bulge[l];
}

int jm_lights_make_detected(jm_lights *L, int l)
{
    if (!(L->seen[l] = calloc(L->nframes ? L->nframes : 1, sizeof **L->seen))) return jm_nomem(NULL);
    memset(L->Q + 16 * l, 0, 16 * sizeof *L->Q), memset(L->Q_linear + 16 * l, 0, 16 * sizeof *L->Q);
    memset(L->half + 3 * l, 0, 3 * sizeof *L->half), memset(L->half2 + 3 * l, 0, 3 * sizeof *L->half2);
    L->bulge[l] = 0, L->rms_linear[l] = L->rms_refined[l] = NAN;
    return JM_OK;
}

const char *jm_lights_kind(const jm_lights *L, int l)
{
    if (L->seen[l]) return "detected";
    jm_segment s;
    jm_lights_segment(L, l, &s);
    return jm_segment_is_panel(&s) ? "panel" : jm_segment_is_compact(&s) ? "quadric" : "segment";
}

bool jm_lights_shape(const jm_lights *L, int l, size_t i, const double Pm[12], jm_shape *sh)
{
    if (L->seen[l]) {
        if (!(i < L->nframes && L->seen[l][i].a > 0)) return false;
        sh->n = 1, sh->e[0] = sh->equiv = L->seen[l][i];
        return true;
    }
    jm_segment s;
    jm_lights_segment(L, l, &s);
    return jm_segment_shape(Pm, &s, 0, sh);
}

static int get_mat4(const json_t *m, double *out)
{
    for (int r = 0; r < 4; r++)
        if (jm_json_get_darray(json_array_get(m, (size_t)r), out + 4 * r, 4)) return -1;
    return 0;
}

/* One light of the file into slot l. */
static int load_light(const char *path, const json_t *o, const json_t *frames, jm_lights *L, int l)
{
    const json_t *st = json_object_get(o, "state"), *ff = json_object_get(o, "fit_frames"), *fi = json_object_get(o, "fit_iou");
    const json_t *ev = json_object_get(o, "evidence");
    const char *kind = json_string_value(json_object_get(o, "kind"));
    if (kind && !strcmp(kind, "detected")) {
        const json_t *dd = json_object_get(o, "detections");
        int rc = json_array_size(dd) == L->nframes ? jm_lights_make_detected(L, l)
                                                   : jm_fail(JM_ERR_INPUT, "%s: light %d: a detected light needs detections (%zu entries)", path, l, L->nframes);
        for (size_t i = 0; i < L->nframes && !rc; i++) {
            const json_t *x = json_array_get(dd, i);
            double e[5];
            if (json_is_null(x)) continue;
            if (jm_json_get_darray(x, e, 5) || !(e[2] > 0) || !(e[3] > 0))
                return jm_fail(JM_ERR_INPUT, "%s: light %d: detection %zu is not null or an ellipse [cx, cy, a, b, theta]", path, l, i + 1);
            L->seen[l][i] = (jm_ellipse){e[0], e[1], e[2], e[3], e[4]};
        }
        if (rc) return rc;
    } else if (get_mat4(json_object_get(o, "dual_quadric"), L->Q + 16 * l)) {
        return jm_fail(JM_ERR_INPUT, "%s: light %d: bad dual_quadric", path, l);
    }
    if (!L->seen[l] && get_mat4(json_object_get(o, "dual_quadric_linear"), L->Q_linear + 16 * l))
        memcpy(L->Q_linear + 16 * l, L->Q + 16 * l, 16 * sizeof(double));
    if (!L->seen[l] && kind && !strcmp(kind, "panel")) {
        const json_t *ha = json_object_get(o, "half_axes");
        if (json_array_size(ha) != 2 || jm_json_get_darray(json_array_get(ha, 0), L->half + 3 * l, 3) ||
            jm_json_get_darray(json_array_get(ha, 1), L->half2 + 3 * l, 3) || !jm_vec3_dot(L->half + 3 * l, L->half + 3 * l) ||
            !jm_vec3_dot(L->half2 + 3 * l, L->half2 + 3 * l))
            return jm_fail(JM_ERR_INPUT, "%s: light %d: a panel needs half_axes (two non-zero vectors of 3 numbers)", path, l);
    } else if (!L->seen[l] && kind && !strcmp(kind, "segment")) {
        if (jm_json_get_darray(json_object_get(o, "half_segment"), L->half + 3 * l, 3))
            return jm_fail(JM_ERR_INPUT, "%s: light %d: a segment needs half_segment (3 numbers)", path, l);
        const json_t *bu = json_object_get(o, "bulge"); /* absent: 0 (files before it) */
        if (bu && !(json_is_number(bu) && json_number_value(bu) > -1))
            return jm_fail(JM_ERR_INPUT, "%s: light %d: bulge must be a number above -1", path, l);
        L->bulge[l] = bu ? json_number_value(bu) : 0;
    } else if (!L->seen[l] && kind && strcmp(kind, "quadric")) {
        return jm_fail(JM_ERR_INPUT, "%s: light %d: unknown kind \"%s\" (quadric, segment, panel or detected)", path, l, kind);
    }
    if (json_array_size(st) != L->nframes) return jm_fail(JM_ERR_INPUT, "%s: light %d: state needs %zu entries", path, l, L->nframes);
    for (size_t i = 0; i < L->nframes; i++) {
        const char *v = json_string_value(json_array_get(st, i));
        L->state[l][i] = v && !strcmp(v, "on") ? JM_LIGHT_ON : v && !strcmp(v, "off") ? JM_LIGHT_OFF : JM_LIGHT_OUT;
        const json_t *x = json_array_get(ev, i);
        L->evidence[l][i] = json_is_number(x) ? json_number_value(x) : NAN;
    }
    for (size_t k = 0; k < json_array_size(ff); k++) {
        const char *name = json_string_value(json_array_get(ff, k));
        for (size_t i = 0; name && i < L->nframes; i++)
            if (!strcmp(name, json_string_value(json_array_get(frames, i)) ? json_string_value(json_array_get(frames, i)) : ""))
                L->fit_iou[l][i] = json_number_value(json_array_get(fi, k));
    }
    if (jm_json_get_darray(json_object_get(o, "state_profile"), L->profile[l], JM_STATE_RINGS)) L->evidence_threshold[l] = NAN;
    else L->evidence_threshold[l] = jm_json_num(o, "evidence_threshold");
    L->rms_linear[l] = jm_json_num(o, "rms_px.linear");
    L->rms_refined[l] = jm_json_num(o, "rms_px.refined");
    const char *ref = json_string_value(json_object_get(o, "refinement"));
    snprintf(L->refinement[l], sizeof L->refinement[l], "%s", ref ? ref : "");
    const char *why = json_string_value(json_object_get(o, "kind_choice"));
    snprintf(L->kind_choice[l], sizeof L->kind_choice[l], "%s", why ? why : "");
    return JM_OK;
}

int jm_lights_load(const char *ws, size_t nframes, jm_lights *L)
{
    memset(L, 0, sizeof *L);
    char path[4096];
    json_t *j;
    int rc = jm_ws_path(path, sizeof path, ws, LIGHTS_FILE);
    if (rc || (rc = jm_json_load(path, &j))) return rc;
    const json_t *jl = json_object_get(j, "lights"), *frames = json_object_get(j, "frames");
    size_t nf = json_array_size(frames), nl = json_array_size(jl);
    if (nframes && nf != nframes) rc = jm_fail(JM_ERR_INPUT, "%s: %zu frames, the workspace has %zu", path, nf, nframes);
    else if (nl > JM_MAX_LIGHTS) rc = jm_fail(JM_ERR_INPUT, "%s: %zu lights, more than %d", path, nl, JM_MAX_LIGHTS);
    else rc = jm_lights_alloc(L, (int)nl, nf);
    for (int l = 0; l < L->n && !rc; l++) rc = load_light(path, json_array_get(jl, (size_t)l), frames, L, l);
    json_decref(j);
    if (rc) jm_lights_free(L);
    return rc;
}

static json_t *mat_json(const double *m, int rows, int cols)
{
    json_t *a = json_array();
    for (int r = 0; r < rows; r++) json_array_append_new(a, jm_json_darray(m + cols * r, cols));
    return a;
}

/* A detected light's detections: per frame null or its ellipse [cx, cy, a, b, theta]. */
static json_t *detections_json(const jm_lights *L, int l)
{
    json_t *a = json_array();
    for (size_t i = 0; i < L->nframes; i++) {
        const jm_ellipse *e = &L->seen[l][i];
        double v[5] = {e->cx, e->cy, e->a, e->b, e->theta};
        json_array_append_new(a, e->a > 0 ? jm_json_darray(v, 5) : json_null());
    }
    return a;
}

/* Light l's entry (e: its ellipsoid; NULL for a detected light). */
static json_t *light_json(const jm_lights *L, int l, char *const *frame_names, const jm_ellipsoid *e)
{
    json_t *o = json_object(), *st = json_array(), *ev = json_array(), *ff = json_array(), *fi = json_array(), *rms = json_object();
    json_object_set_new(o, "id", json_integer(l));
    if (e) {
        json_object_set_new(o, "center", jm_json_darray(e->center, 3));
        json_object_set_new(o, "axes", jm_json_darray(e->axes, 3));
        json_object_set_new(o, "rotation", mat_json(e->R, 3, 3));
    }
    jm_segment sg;
    jm_lights_segment(L, l, &sg);
    json_object_set_new(o, "kind", json_string(jm_lights_kind(L, l)));
    if (L->seen[l]) json_object_set_new(o, "detections", detections_json(L, l));
    if (jm_segment_is_panel(&sg)) {
        double c[3], corners[12], ha[6];
        jm_segment_ends(&sg, c, NULL, NULL);
        for (int k = 0; k < 4; k++) /* round it: c-h-g, c+h-g, c+h+g, c-h+g */
            for (int i = 0; i < 3; i++) corners[3 * k + i] = c[i] + (k == 1 || k == 2 ? 1 : -1) * sg.h[i] + (k >= 2 ? 1 : -1) * sg.g[i];
        memcpy(ha, sg.h, sizeof sg.h), memcpy(ha + 3, sg.g, sizeof sg.g);
        json_object_set_new(o, "half_axes", mat_json(ha, 2, 3));
        json_object_set_new(o, "corners", mat_json(corners, 4, 3));
        json_object_set_new(o, "size", json_pack("[f, f]", 2 * sqrt(jm_vec3_dot(sg.h, sg.h)), 2 * sqrt(jm_vec3_dot(sg.g, sg.g))));
    } else if (!jm_segment_is_compact(&sg)) {
        double a[3], b[3], ends[6];
        jm_segment_ends(&sg, NULL, a, b);
        memcpy(ends, a, sizeof a), memcpy(ends + 3, b, sizeof b);
        json_object_set_new(o, "half_segment", jm_json_darray(sg.h, 3));
        json_object_set_new(o, "bulge", json_real(sg.bulge));
        json_object_set_new(o, "ends", mat_json(ends, 2, 3));
        json_object_set_new(o, "length", json_real(2 * sqrt(sg.h[0] * sg.h[0] + sg.h[1] * sg.h[1] + sg.h[2] * sg.h[2])));
    }
    if (e) {
        json_object_set_new(o, "dual_quadric", mat_json(L->Q + 16 * l, 4, 4));
        json_object_set_new(o, "dual_quadric_linear", mat_json(L->Q_linear + 16 * l, 4, 4));
    }
    for (size_t i = 0; i < L->nframes; i++) {
        json_array_append_new(st, json_string(jm_light_state_names[L->state[l][i]]));
        json_array_append_new(ev, isnan(L->evidence[l][i]) ? json_null() : json_real(round(1000 * L->evidence[l][i]) / 1000));
        if (isnan(L->fit_iou[l][i])) continue;
        json_array_append_new(ff, json_string(frame_names[i]));
        json_array_append_new(fi, json_real(L->fit_iou[l][i]));
    }
    json_object_set_new(o, "state", st);
    json_object_set_new(o, "evidence", ev);
    if (!isnan(L->evidence_threshold[l])) {
        json_object_set_new(o, "evidence_threshold", json_real(L->evidence_threshold[l]));
        json_object_set_new(o, "state_profile", jm_json_darray(L->profile[l], JM_STATE_RINGS));
    }
    json_object_set_new(o, "fit_frames", ff);
    json_object_set_new(o, "fit_iou", fi);
    json_object_set_new(rms, "linear", isfinite(L->rms_linear[l]) ? json_real(L->rms_linear[l]) : json_null()); /* null: a segment no quadric fitted */
    json_object_set_new(rms, "refined", isfinite(L->rms_refined[l]) ? json_real(L->rms_refined[l]) : json_null());
    json_object_set_new(o, "rms_px", rms);
    json_object_set_new(o, "refinement", json_string(L->refinement[l]));
    if (L->kind_choice[l][0]) json_object_set_new(o, "kind_choice", json_string(L->kind_choice[l]));
    return o;
}

int jm_lights_save(const char *ws, const jm_lights *L, char *const *frame_names, const double normal[3], double d)
{
    char path[4096];
    if (jm_ws_path(path, sizeof path, ws, LIGHTS_FILE)) return JM_ERR_IO;
    if (L->n > JM_MAX_LIGHTS) return jm_fail(JM_ERR_INTERNAL, "%s: %d lights, more than %d", path, L->n, JM_MAX_LIGHTS);
    json_t *root = json_object(), *frames = json_array(), *lights = json_array(), *pl = json_object();
    json_object_set_new(root, "version", json_integer(1));
    for (size_t i = 0; i < L->nframes; i++) json_array_append_new(frames, json_string(frame_names[i]));
    json_object_set_new(root, "frames", frames);
    json_object_set_new(pl, "normal", jm_json_darray(normal, 3));
    json_object_set_new(pl, "d", json_real(d));
    json_object_set_new(root, "plane", pl);
    int rc = JM_OK;
    for (int l = 0; l < L->n && !rc; l++) {
        jm_ellipsoid e;
        if (L->seen[l]) json_array_append_new(lights, light_json(L, l, frame_names, NULL));
        else if (jm_dual_to_ellipsoid(L->Q + 16 * l, &e)) rc = jm_fail(JM_ERR_GEOMETRY, "%s: light %d is not an ellipsoid", path, l);
        else json_array_append_new(lights, light_json(L, l, frame_names, &e));
    }
    json_object_set_new(root, "lights", lights);
    if (!rc) rc = jm_json_save(root, path);
    json_decref(root);
    return rc;
}

int jm_lights_fit_count(const jm_lights *L, int l)
{
    int n = 0;
    for (size_t i = 0; i < L->nframes; i++) n += !isnan(L->fit_iou[l][i]);
    return n;
}

bool jm_lights_predicted(const jm_lights *L, int l, size_t i, int registered, const double Pm[12], jm_shape *sh)
{
    return registered && L->state[l][i] == JM_LIGHT_ON && jm_lights_shape(L, l, i, Pm, sh);
}
