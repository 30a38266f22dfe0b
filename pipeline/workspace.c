#include "workspace.h"

#include "../io/fs.h"
#include "../io/json.h"
#include "../core/status.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int jm_ws_path(char *out, size_t n, const char *ws, const char *rel)
{
    return jm_path_join(out, n, ws, rel) ? jm_fail(JM_ERR_IO, "%s/%s: path too long", ws, rel) : JM_OK;
}

int jm_ws_stem_path(char *out, size_t n, const char *dir, const char *image_name, const char *ext)
{
    char stem[1024], file[1100];
    jm_path_stem(stem, sizeof stem, image_name);
    snprintf(file, sizeof file, "%s%s", stem, ext);
    return jm_path_join(out, n, dir, file);
}

void jm_frame_records_free(jm_frame_rec *r, size_t n)
{
    for (size_t i = 0; r && i < n; i++) free(r[i].name);
    free(r);
}

int jm_ws_frame_records(const char *ws, jm_frame_rec **recs, size_t *count)
{
    char p[4096];
    json_t *j;
    *recs = NULL;
    *count = 0;
    int rc = jm_ws_path(p, sizeof p, ws, "frames.json");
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
        jm_frame_records_free(v, n);
        return rc;
    }
    *recs = v;
    *count = n;
    return JM_OK;
}

int jm_ws_frames(const char *ws, char ***names, size_t *count)
{
    jm_frame_rec *r;
    size_t n;
    *names = NULL;
    *count = 0;
    int rc = jm_ws_frame_records(ws, &r, &n);
    if (rc) return rc;
    char **v = calloc(n ? n : 1, sizeof *v);
    if (!v) {
        jm_frame_records_free(r, n);
        return jm_nomem(NULL);
    }
    for (size_t i = 0; i < n; i++) v[i] = r[i].name, r[i].name = NULL;
    jm_frame_records_free(r, n);
    *names = v;
    *count = n;
    return JM_OK;
}

int jm_parse_frame_ranges(const char *spec, size_t nframes, unsigned char *allowed)
{
    if (!strcmp(spec, "all") || !spec[0]) {
        memset(allowed, 1, nframes);
        return JM_OK;
    }
    memset(allowed, 0, nframes);
    const char *p = spec;
    while (*p) {
        char *end;
        long a = strtol(p, &end, 10), b;
        if (end == p || a < 1) return jm_fail(JM_ERR_USAGE, "quadrics.fit_frames = '%s': expected ranges like 1-21,25", spec);
        p = end;
        b = a;
        if (*p == '-') {
            b = strtol(p + 1, &end, 10);
            if (end == p + 1 || b < a) return jm_fail(JM_ERR_USAGE, "quadrics.fit_frames = '%s': bad range", spec);
            p = end;
        }
        for (long i = a; i <= b && (size_t)i <= nframes; i++) allowed[i - 1] = 1;
        if (*p == ',') p++;
        else if (*p) return jm_fail(JM_ERR_USAGE, "quadrics.fit_frames = '%s': expected ranges like 1-21,25", spec);
    }
    return JM_OK;
}
