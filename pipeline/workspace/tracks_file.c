#include "tracks_file.h"

#include "../../core/status.h"
#include "../../io/json.h"
#include "workspace.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define TRACKS_FILE "tracks.json"

static json_t *track_json(const jm_track *k, int id)
{
    json_t *o = json_object(), *d = json_array();
    json_object_set_new(o, "point", jm_json_darray(k->point, 3));
    json_object_set_new(o, "views", json_integer(k->views));
    json_object_set_new(o, "spread_deg", json_real(k->spread_deg));
    json_object_set_new(o, "rms", json_real(k->rms));
    json_object_set_new(o, "height", json_real(k->height));
    for (int i = 0; i < k->n; i++) json_array_append_new(d, json_pack("[ii]", k->dets[i][0], k->dets[i][1]));
    json_object_set_new(o, "detections", d);
    if (id >= 0) json_object_set_new(o, "id", json_integer(id));
    return o;
}

int jm_tracks_save(const char *ws, const jm_tracks *t)
{
    char path[4096];
    int rc = jm_ws_path(path, sizeof path, ws, TRACKS_FILE);
    if (rc) return rc;
    json_t *root = json_object(), *jl = json_array(), *jo = json_array();
    if (t->model[0]) {
        json_object_set_new(root, "model", json_string(t->model));
    } else {
        json_object_set_new(root, "tolerance", json_real(t->tolerance));
        json_object_set_new(root, "rays", json_integer(t->rays));
        for (int i = 0; i < t->nobjects; i++) json_array_append_new(jo, track_json(&t->objects[i], -1));
        json_object_set_new(root, "objects", jo);
        jo = NULL;
    }
    for (int i = 0; i < t->nlights; i++) json_array_append_new(jl, track_json(&t->lights[i], i));
    json_object_set_new(root, "lights", jl);
    json_decref(jo);
    rc = jm_json_save(root, path);
    json_decref(root);
    return rc;
}

void jm_tracks_free(jm_tracks *t)
{
    for (int i = 0; t->lights && i < t->nlights; i++) free(t->lights[i].dets);
    for (int i = 0; t->objects && i < t->nobjects; i++) free(t->objects[i].dets);
    free(t->lights), free(t->objects);
    memset(t, 0, sizeof *t);
}

static int load_list(const char *path, const json_t *a, jm_track **out, int *n)
{
    *n = (int)json_array_size(a);
    *out = calloc((size_t)(*n ? *n : 1), sizeof **out);
    if (!*out) return jm_nomem(NULL);
    for (int i = 0; i < *n; i++) {
        const json_t *o = json_array_get(a, (size_t)i), *d = json_object_get(o, "detections");
        jm_track *k = &(*out)[i];
        if (jm_json_get_darray(json_object_get(o, "point"), k->point, 3)) return jm_fail(JM_ERR_INPUT, "%s: track %d: no point", path, i);
        k->views = (int)json_integer_value(json_object_get(o, "views"));
        k->spread_deg = jm_json_num(o, "spread_deg"), k->rms = jm_json_num(o, "rms"), k->height = jm_json_num(o, "height");
        k->n = (int)json_array_size(d);
        if (!(k->dets = malloc(sizeof *k->dets * (size_t)(k->n ? k->n : 1)))) return jm_nomem(NULL);
        for (int j = 0; j < k->n; j++) {
            const json_t *p = json_array_get(d, (size_t)j);
            if (!json_is_integer(json_array_get(p, 0)) || !json_is_integer(json_array_get(p, 1)))
                return jm_fail(JM_ERR_INPUT, "%s: track %d: detection %d is not a (frame, detection) pair", path, i, j);
            k->dets[j][0] = (int)json_integer_value(json_array_get(p, 0));
            k->dets[j][1] = (int)json_integer_value(json_array_get(p, 1));
        }
    }
    return JM_OK;
}

int jm_tracks_load(const char *ws, jm_tracks *t)
{
    char path[4096];
    json_t *j;
    memset(t, 0, sizeof *t);
    int rc = jm_ws_path(path, sizeof path, ws, TRACKS_FILE);
    if (rc || (rc = jm_json_load(path, &j))) return rc;
    const char *model = json_string_value(json_object_get(j, "model"));
    snprintf(t->model, sizeof t->model, "%s", model ? model : "");
    t->tolerance = jm_json_num(j, "tolerance");
    t->rays = (int)json_integer_value(json_object_get(j, "rays"));
    rc = load_list(path, json_object_get(j, "lights"), &t->lights, &t->nlights);
    if (!rc) rc = load_list(path, json_object_get(j, "objects"), &t->objects, &t->nobjects);
    json_decref(j);
    if (rc) jm_tracks_free(t);
    return rc;
}
