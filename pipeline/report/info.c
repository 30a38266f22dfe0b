#include "info.h"

#include "../../core/status.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../specular/quadric.h"
#include "../workspace/diffuse_file.h"
#include "../workspace/frames_file.h"
#include "../workspace/guard.h"
#include "../workspace/lights_file.h"
#include "../workspace/plane_file.h"
#include "../workspace/workspace.h"

#include <math.h>
#include <string.h>

/* The PNG, JPEG and EXR files in ws/rel, or -1 when the folder is absent. */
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

/* The plane and its check (plane.json), or null before the plane stage. */
static json_t *plane_summary(const char *ws, size_t *registered, int *rc)
{
    jm_plane pl;
    jm_plane_record r;
    *registered = 0;
    if ((*rc = jm_plane_file_load(ws, &pl)) || (*rc = jm_plane_file_record(ws, &r))) return json_null();
    *registered = r.registered;
    json_t *o = json_object(), *c = r.check;
    json_object_set_new(o, "normal", jm_json_darray(pl.n, 3));
    json_object_set_new(o, "inliers", json_integer((json_int_t)pl.inliers));
    json_object_set_new(o, "points", json_integer((json_int_t)r.points));
    if (c) {
        json_object_set(o, "check_passed", json_object_get(c, "passed"));
        json_object_set(o, "agreement", json_object_get(c, "agreement_pair_median"));
        json_object_set(o, "focal_px", json_object_get(c, "focal_px"));
        json_object_set(o, "focal_from_homographies_px", json_object_get(c, "focal_from_homographies_px"));
    }
    json_decref(c);
    return o;
}

/* Each light (lights.json): kind, centre, frames on / off / out, frames fitted. */
static json_t *lights_summary(const char *ws, int *rc)
{
    jm_lights L;
    if ((*rc = jm_lights_load(ws, 0, &L))) return json_null();
    json_t *a = json_array();
    for (int l = 0; l < L.n; l++) {
        long on = 0, off = 0, out = 0;
        for (size_t f = 0; f < L.nframes; f++) on += L.state[l][f] == JM_LIGHT_ON, off += L.state[l][f] == JM_LIGHT_OFF, out += L.state[l][f] == JM_LIGHT_OUT;
        jm_ellipsoid e;
        int placed = !L.seen[l] && !jm_dual_to_ellipsoid(L.Q + 16 * l, &e); /* a detected light has no centre */
        json_t *o = json_pack("{s:i, s:s, s:o, s:i, s:i, s:i, s:i}", "id", l, "kind", jm_lights_kind(&L, l), "center",
                              placed ? jm_json_darray(e.center, 3) : json_null(), "frames_on", (int)on, "frames_off", (int)off, "frames_out", (int)out,
                              "fit_frames", jm_lights_fit_count(&L, l));
        if (L.kind_choice[l][0]) json_object_set_new(o, "kind_choice", json_string(L.kind_choice[l]));
        json_array_append_new(a, o);
    }
    jm_lights_free(&L);
    return a;
}

int jm_wsinfo_build(const char *ws, json_t **out)
{
    *out = NULL;
    json_t *man = NULL;
    if (!jm_guard_is_workspace(ws)) return jm_fail(JM_ERR_INPUT, "%s: not a jolimas workspace (no manifest.json)", ws);
    int rc = jm_manifest_load(ws, &man), video = 0;
    jm_frame_rec *fr = NULL;
    size_t nf = 0, keys = 0, registered = 0;
    char src[4096] = "";
    int have_frames = !rc && jm_frames_file_source(ws, src, sizeof src, &video) == JM_OK;
    if (!have_frames) jm_clear_error();
    if (!rc && have_frames) rc = jm_frames_file_load(ws, &fr, &nf);
    for (size_t i = 0; i < nf; i++) keys += fr[i].key != 0;
    jm_frames_file_free(fr, nf);
    json_t *pl = NULL, *ls = NULL;
    /* where a stage's file is absent, its summary is null; a file that is there but unreadable is an error */
    if (!rc) pl = jm_plane_file_present(ws) ? plane_summary(ws, &registered, &rc) : json_null();
    if (!rc) ls = jm_lights_file_present(ws) ? lights_summary(ws, &rc) : json_null();
    if (rc) {
        json_decref(man), json_decref(pl), json_decref(ls);
        return rc;
    }
    json_t *o = json_object();
    json_object_set_new(o, "workspace", json_string(ws));
    json_object_set(o, "jolimas", json_object_get(man, "jolimas"));
    json_object_set_new(o, "input", have_frames && src[0] ? json_string(src) : json_null());
    json_object_set_new(o, "input_kind", have_frames ? json_string(video ? "video" : "images") : json_null());
    json_object_set_new(o, "frames", have_frames ? json_integer((json_int_t)nf) : json_null());
    json_object_set_new(o, "keyframes", have_frames ? json_integer((json_int_t)keys) : json_null());
    json_object_set_new(o, "registered", json_is_null(pl) ? json_null() : json_integer((json_int_t)registered));
    json_object_set_new(o, "plane", pl);
    json_object_set_new(o, "lights", ls);
    /* outputs present: file counts of the layouts, and the single files */
    static const char *const dirs[] = {"masks", "exr", "colmap_masks", "nerfstudio/masks", "cleaned", "overlays", "dense/masks"};
    json_t *outs = json_object();
    for (size_t i = 0; i < sizeof dirs / sizeof *dirs; i++) {
        long k = count_files(ws, dirs[i]);
        if (k >= 0) json_object_set_new(outs, dirs[i], json_integer(k));
    }
    static const char *const files[] = {"nerfstudio/transforms.json", "report.html"};
    for (size_t i = 0; i < sizeof files / sizeof *files; i++)
        if (jm_ws_has_file(ws, files[i])) json_object_set_new(outs, files[i], json_true());
    if (jm_diffuse_file_present(ws)) json_object_set_new(outs, jm_diffuse_file_name, json_true());
    if (jm_ws_has_file(ws, jm_guard_eval_file)) json_object_set_new(outs, jm_guard_eval_file, json_true());
    json_object_set_new(o, "outputs", outs);
    json_t *stages = json_array(), *recs = json_object_get(man, "stages");
    for (const char *const *sn = jm_stage_names; *sn; sn++) {
        const json_t *r = json_object_get(recs, *sn);
        json_t *s = json_pack("{s:s}", "name", *sn);
        json_object_set_new(s, "status", r ? json_incref(json_object_get(r, "status")) : json_string("not run"));
        if (r && json_is_number(json_object_get(r, "seconds"))) json_object_set(s, "seconds", json_object_get(r, "seconds"));
        if (r && json_is_string(json_object_get(r, "error"))) json_object_set(s, "error", json_object_get(r, "error"));
        if (r && json_integer_value(json_object_get(r, "warnings_total")) > 0) json_object_set(s, "warnings", json_object_get(r, "warnings_total"));
        json_array_append_new(stages, s);
    }
    json_object_set_new(o, "stages", stages);
    json_decref(man);
    *out = o;
    return JM_OK;
}

static const char *str(const json_t *o, const char *k, const char *dflt)
{
    const json_t *v = json_object_get(o, k);
    return json_is_string(v) ? json_string_value(v) : dflt;
}

void jm_wsinfo_print(FILE *f, const json_t *o)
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
            char at[128] = " (masked where detected, predicted nowhere else)";
            if (!jm_json_get_darray(json_object_get(l, "center"), c, 3)) snprintf(at, sizeof at, " at (%.3f, %.3f, %.3f) (COLMAP frame)", c[0], c[1], c[2]);
            fprintf(f, "  light %lld  %s%s; on in %lld frames, off in %lld, out of view in %lld; fitted on %lld\n",
                    (long long)json_integer_value(json_object_get(l, "id")), str(l, "kind", "?"), at,
                    (long long)json_integer_value(json_object_get(l, "frames_on")), (long long)json_integer_value(json_object_get(l, "frames_off")),
                    (long long)json_integer_value(json_object_get(l, "frames_out")), (long long)json_integer_value(json_object_get(l, "fit_frames")));
            if (json_is_string(json_object_get(l, "kind_choice"))) fprintf(f, "           kind %s\n", str(l, "kind_choice", "?"));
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
