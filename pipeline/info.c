#include "info.h"

#include "../core/status.h"
#include "../io/fs.h"
#include "../io/json.h"

#include <math.h>
#include <string.h>

static const char *const STAGES[] = {"frames", "sfm", "plane", "detect", "tracks", "quadrics", "predict", "export"};

/* ws/rel as JSON, or NULL when the file is absent; a file that is there but unreadable is an error. */
static int load_opt(const char *ws, const char *rel, json_t **out)
{
    char p[4200];
    *out = NULL;
    int rc = jm_path_join(p, sizeof p, ws, rel);
    if (!rc && jm_is_file(p)) rc = jm_json_load(p, out);
    return rc;
}

/* Files (of any extension) in ws/rel, or -1 when the folder is absent. */
static long count_files(const char *ws, const char *rel)
{
    char p[4200];
    char **names;
    size_t n;
    if (jm_path_join(p, sizeof p, ws, rel) || !jm_is_dir(p)) return -1;
    static const char *const exts[] = {".png", ".jpg", ".exr", NULL};
    if (jm_list_files(p, exts, &names, &n)) return -1;
    jm_free_list(names, n);
    return (long)n;
}

static json_t *plane_summary(const json_t *pl)
{
    if (!pl) return json_null();
    json_t *o = json_object(), *c = json_object_get(pl, "check");
    json_object_set(o, "normal", json_object_get(pl, "normal"));
    json_object_set(o, "inliers", json_object_get(pl, "inliers"));
    json_object_set(o, "points", json_object_get(pl, "points"));
    if (c) {
        json_object_set(o, "check_passed", json_object_get(c, "passed"));
        json_object_set(o, "agreement", json_object_get(c, "agreement_pair_median"));
        json_object_set(o, "focal_px", json_object_get(c, "focal_px"));
        json_object_set(o, "focal_from_homographies_px", json_object_get(c, "focal_from_homographies_px"));
    }
    return o;
}

static json_t *lights_summary(const json_t *lj)
{
    json_t *a = json_array(), *ls = json_object_get(lj, "lights");
    for (size_t i = 0; i < json_array_size(ls); i++) {
        const json_t *l = json_array_get(ls, i), *st = json_object_get(l, "state");
        long on = 0, off = 0, out = 0;
        for (size_t f = 0; f < json_array_size(st); f++) {
            const char *v = json_string_value(json_array_get(st, f));
            on += v && !strcmp(v, "on"), off += v && !strcmp(v, "off"), out += v && !strcmp(v, "out");
        }
        const json_t *kind = json_object_get(l, "kind");
        json_array_append_new(a, json_pack("{s:O, s:s, s:O, s:i, s:i, s:i, s:i}", "id", json_object_get(l, "id"), "kind",
                                           json_is_string(kind) ? json_string_value(kind) : "quadric", "center", json_object_get(l, "center"),
                                           "frames_on", (int)on, "frames_off", (int)off, "frames_out", (int)out, "fit_frames",
                                           (int)json_array_size(json_object_get(l, "fit_frames"))));
    }
    return a;
}

int jm_info_build(const char *ws, json_t **out)
{
    *out = NULL;
    json_t *man = NULL, *fr = NULL, *pl = NULL, *lj = NULL;
    int rc = load_opt(ws, "manifest.json", &man);
    if (!rc && !man) rc = jm_fail(JM_ERR_INPUT, "%s: not a jolimas workspace (no manifest.json)", ws);
    if (!rc) rc = load_opt(ws, "frames.json", &fr);
    if (!rc) rc = load_opt(ws, "plane.json", &pl);
    if (!rc) rc = load_opt(ws, "lights.json", &lj);
    if (rc) {
        json_decref(man), json_decref(fr), json_decref(pl), json_decref(lj);
        return rc;
    }
    json_t *o = json_object(), *src = json_object_get(fr, "source");
    json_object_set_new(o, "workspace", json_string(ws));
    json_object_set(o, "jolimas", json_object_get(man, "jolimas"));
    json_object_set_new(o, "input", json_is_string(src) ? json_incref(src) : json_null());
    json_object_set(o, "input_kind", json_object_get(fr, "kind"));
    json_object_set_new(o, "frames", fr ? json_integer((json_int_t)json_array_size(json_object_get(fr, "frames"))) : json_null());
    size_t keys = 0;
    for (size_t i = 0; i < json_array_size(json_object_get(fr, "frames")); i++)
        keys += !json_is_false(json_object_get(json_array_get(json_object_get(fr, "frames"), i), "key"));
    json_object_set_new(o, "keyframes", fr ? json_integer((json_int_t)keys) : json_null());
    json_object_set_new(o, "registered", pl ? json_integer((json_int_t)json_object_size(json_object_get(pl, "homographies"))) : json_null());
    json_object_set_new(o, "plane", plane_summary(pl));
    json_object_set_new(o, "lights", lj ? lights_summary(lj) : json_null());
    /* outputs present: file counts of the layouts, and the single files */
    static const char *const dirs[] = {"masks", "exr", "colmap_masks", "nerfstudio/masks", "cleaned", "overlays", "dense/masks"};
    json_t *outs = json_object();
    for (size_t i = 0; i < sizeof dirs / sizeof *dirs; i++) {
        long k = count_files(ws, dirs[i]);
        if (k >= 0) json_object_set_new(outs, dirs[i], json_integer(k));
    }
    static const char *const files[] = {"nerfstudio/transforms.json", "report.html", "plane_diffuse.exr", "eval.json"};
    for (size_t i = 0; i < sizeof files / sizeof *files; i++) {
        char p[4200];
        if (!jm_path_join(p, sizeof p, ws, files[i]) && jm_is_file(p)) json_object_set_new(outs, files[i], json_true());
    }
    json_object_set_new(o, "outputs", outs);
    json_t *stages = json_array(), *recs = json_object_get(man, "stages");
    for (size_t i = 0; i < sizeof STAGES / sizeof *STAGES; i++) {
        const json_t *r = json_object_get(recs, STAGES[i]);
        json_t *s = json_pack("{s:s}", "name", STAGES[i]);
        json_object_set_new(s, "status", r ? json_incref(json_object_get(r, "status")) : json_string("not run"));
        if (r && json_is_number(json_object_get(r, "seconds"))) json_object_set(s, "seconds", json_object_get(r, "seconds"));
        if (r && json_is_string(json_object_get(r, "error"))) json_object_set(s, "error", json_object_get(r, "error"));
        if (r && json_integer_value(json_object_get(r, "warnings_total")) > 0) json_object_set(s, "warnings", json_object_get(r, "warnings_total"));
        json_array_append_new(stages, s);
    }
    json_object_set_new(o, "stages", stages);
    json_decref(man), json_decref(fr), json_decref(pl), json_decref(lj);
    *out = o;
    return JM_OK;
}

static const char *str(const json_t *o, const char *k, const char *dflt)
{
    const json_t *v = json_object_get(o, k);
    return json_is_string(v) ? json_string_value(v) : dflt;
}

void jm_info_print(FILE *f, const json_t *o)
{
    fprintf(f, "workspace  %s (jolimas %s)\n", str(o, "workspace", "?"), str(o, "jolimas", "?"));
    if (json_is_string(json_object_get(o, "input"))) fprintf(f, "input      %s (%s)\n", str(o, "input", "?"), str(o, "input_kind", "?"));
    const json_t *nf = json_object_get(o, "frames"), *nr = json_object_get(o, "registered"), *nk = json_object_get(o, "keyframes");
    if (json_is_integer(nf)) {
        fprintf(f, "frames     %lld", (long long)json_integer_value(nf));
        if (json_integer_value(nk) < json_integer_value(nf)) fprintf(f, " (%lld keyframes)", (long long)json_integer_value(nk));
        if (json_is_integer(nr)) fprintf(f, ", %lld registered", (long long)json_integer_value(nr));
        fputc('\n', f);
    }
    const json_t *pl = json_object_get(o, "plane");
    if (json_is_object(pl)) {
        double n[3] = {NAN, NAN, NAN};
        jm_json_get_darray(json_object_get(pl, "normal"), n, 3);
        fprintf(f, "plane      normal (%.3f, %.3f, %.3f), %lld of %lld points", n[0], n[1], n[2],
                (long long)json_integer_value(json_object_get(pl, "inliers")), (long long)json_integer_value(json_object_get(pl, "points")));
        if (json_is_boolean(json_object_get(pl, "check_passed")))
            fprintf(f, "; check %s: %.1f %% of matches agree, focal %.1f px (%.1f from the homographies)",
                    json_is_true(json_object_get(pl, "check_passed")) ? "passed" : "failed", 100 * jm_json_num(pl, "agreement"),
                    jm_json_num(pl, "focal_px"), jm_json_num(pl, "focal_from_homographies_px"));
        fputc('\n', f);
    }
    const json_t *ls = json_object_get(o, "lights");
    if (json_is_array(ls)) {
        fprintf(f, "lights     %zu\n", json_array_size(ls));
        for (size_t i = 0; i < json_array_size(ls); i++) {
            const json_t *l = json_array_get(ls, i);
            double c[3] = {NAN, NAN, NAN};
            jm_json_get_darray(json_object_get(l, "center"), c, 3);
            fprintf(f, "  light %lld  %s at (%.3f, %.3f, %.3f) (COLMAP frame); on in %lld frames, off in %lld, out of view in %lld; fitted on %lld\n",
                    (long long)json_integer_value(json_object_get(l, "id")), str(l, "kind", "?"), c[0], c[1], c[2],
                    (long long)json_integer_value(json_object_get(l, "frames_on")), (long long)json_integer_value(json_object_get(l, "frames_off")),
                    (long long)json_integer_value(json_object_get(l, "frames_out")), (long long)json_integer_value(json_object_get(l, "fit_frames")));
        }
    }
    const json_t *outs = json_object_get(o, "outputs");
    fprintf(f, "outputs   ");
    const char *k;
    const json_t *v;
    int any = 0;
    json_object_foreach((json_t *)outs, k, v) {
        if (json_is_integer(v)) fprintf(f, "%s %s/ (%lld)", any ? "," : "", k, (long long)json_integer_value(v));
        else fprintf(f, "%s %s", any ? "," : "", k);
        any = 1;
    }
    fprintf(f, "%s\n", any ? "" : " none");
    const json_t *st = json_object_get(o, "stages");
    for (size_t i = 0; i < json_array_size(st); i++) {
        const json_t *s = json_array_get(st, i);
        fprintf(f, "%-10s %s", i ? "" : "stages", str(s, "name", "?"));
        fprintf(f, "%*s%s", (int)(10 - strlen(str(s, "name", "?"))), "", str(s, "status", "?"));
        if (json_is_number(json_object_get(s, "seconds"))) fprintf(f, " %.1f s", jm_json_num(s, "seconds"));
        if (json_is_integer(json_object_get(s, "warnings"))) fprintf(f, ", %lld warning(s)", (long long)json_integer_value(json_object_get(s, "warnings")));
        if (json_is_string(json_object_get(s, "error"))) fprintf(f, ": %s", str(s, "error", ""));
        fputc('\n', f);
    }
}
