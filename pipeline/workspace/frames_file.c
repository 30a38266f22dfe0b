#include "frames_file.h"

#include "../../core/status.h"
#include "../../io/json.h"
#include "workspace.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FRAMES_FILE "frames.json"

void jm_frames_file_free(jm_frame_rec *r, size_t n)
{
    for (size_t i = 0; r && i < n; i++) free(r[i].name);
    free(r);
}

int jm_frames_file_load(const char *ws, jm_frame_rec **recs, size_t *count)
{
    char p[4096];
    json_t *j;
    *recs = NULL;
    *count = 0;
    int rc = jm_ws_path(p, sizeof p, ws, FRAMES_FILE);
    if (rc || (rc = jm_json_load(p, &j))) return rc;
    json_t *fr = json_object_get(j, "frames");
    size_t n = json_array_size(fr);
    jm_frame_rec *v = calloc(n ? n : 1, sizeof *v);
    if (!v) rc = jm_nomem(NULL);
    for (size_t i = 0; i < n && !rc; i++) {
        const json_t *o = json_array_get(fr, i), *si = json_object_get(o, "source_index"), *tm = json_object_get(o, "time");
        const char *s = json_string_value(json_object_get(o, "name"));
        if (!s) rc = jm_fail(JM_ERR_INPUT, "%s: frame %zu has no name", p, i + 1);
        else if (!(v[i].name = strdup(s))) rc = jm_nomem(NULL);
        v[i].source_index = json_is_integer(si) ? (long)json_integer_value(si) : (long)i;
        v[i].time = json_is_number(tm) ? json_number_value(tm) : NAN;
        v[i].key = !json_is_false(json_object_get(o, "key")); /* absent (older workspaces, image folders): a keyframe */
    }
    json_decref(j);
    if (rc) {
        jm_frames_file_free(v, n);
        return rc;
    }
    *recs = v;
    *count = n;
    return JM_OK;
}

int jm_frames_file_names(const char *ws, char ***names, size_t *count)
{
    jm_frame_rec *r;
    size_t n;
    *names = NULL;
    *count = 0;
    int rc = jm_frames_file_load(ws, &r, &n);
    if (rc) return rc;
    char **v = calloc(n ? n : 1, sizeof *v);
    if (!v) {
        jm_frames_file_free(r, n);
        return jm_nomem(NULL);
    }
    for (size_t i = 0; i < n; i++) v[i] = r[i].name, r[i].name = NULL;
    jm_frames_file_free(r, n);
    *names = v;
    *count = n;
    return JM_OK;
}

int jm_frames_file_source(const char *ws, char *src, size_t n, int *video)
{
    char p[4096];
    json_t *j = NULL;
    src[0] = '\0';
    *video = 0;
    int rc = jm_ws_path(p, sizeof p, ws, FRAMES_FILE);
    if (rc || (rc = jm_json_load(p, &j))) return rc;
    const char *s = json_string_value(json_object_get(j, "source")), *kind = json_string_value(json_object_get(j, "kind"));
    snprintf(src, n, "%s", s ? s : "");
    *video = kind && !strcmp(kind, "video");
    json_decref(j);
    return JM_OK;
}

/* The number at frames.json's key (or key's member in object `in` when not NULL), 0 when absent or unreadable. */
static double frames_number(const char *ws, const char *in, const char *key)
{
    char p[4096];
    json_t *j = NULL;
    if (jm_ws_path(p, sizeof p, ws, FRAMES_FILE) || jm_json_load(p, &j)) return jm_clear_error(), 0;
    double f = json_number_value(json_object_get(in ? json_object_get(j, in) : j, key));
    json_decref(j);
    return f;
}

double jm_frames_file_focal_35mm(const char *ws)
{
    const double f = frames_number(ws, NULL, "focal_35mm");
    return f > 0 ? f : 0;
}

double jm_frames_file_exposure(const char *ws)
{
    const double e = frames_number(ws, "hdr", "exposure");
    return e > 0 ? e : 1;
}

int jm_frames_file_save(const char *ws, const json_t *root)
{
    char p[4096];
    int rc = jm_ws_path(p, sizeof p, ws, FRAMES_FILE);
    return rc ? rc : jm_json_save(root, p);
}
