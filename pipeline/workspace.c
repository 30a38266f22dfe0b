#include "workspace.h"

#include "../io/fs.h"
#include "../io/json.h"
#include "../core/status.h"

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

int jm_ws_frames(const char *ws, char ***names, size_t *count)
{
    char p[4096];
    json_t *j;
    *names = NULL;
    *count = 0;
    int rc = jm_ws_path(p, sizeof p, ws, "frames.json");
    if (rc || (rc = jm_json_load(p, &j))) return rc;
    json_t *fr = json_object_get(j, "frames");
    size_t n = json_array_size(fr);
    char **v = calloc(n ? n : 1, sizeof *v);
    if (!v) { json_decref(j); return jm_fail(JM_ERR_NOMEM, "out of memory"); }
    for (size_t i = 0; i < n; i++) {
        const char *s = json_string_value(json_object_get(json_array_get(fr, i), "name"));
        if (!s || !(v[i] = strdup(s))) {
            jm_free_list(v, i);
            json_decref(j);
            return jm_fail(JM_ERR_INPUT, "%s: frame %zu has no name", p, i + 1);
        }
    }
    json_decref(j);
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

void jm_lights_free(jm_lights *L)
{
    if (!L) return;
    for (int l = 0; l < L->n; l++) free(L->state[l]);
    free(L->state);
    free(L->Q);
    memset(L, 0, sizeof *L);
}

int jm_lights_load(const char *path, size_t nframes, jm_lights *L)
{
    memset(L, 0, sizeof *L);
    json_t *j;
    int rc = jm_json_load(path, &j);
    if (rc) return rc;
    json_t *jl = json_object_get(j, "lights");
    if (json_array_size(json_object_get(j, "frames")) != nframes)
        rc = jm_fail(JM_ERR_INPUT, "%s: %zu frames, the workspace has %zu", path, json_array_size(json_object_get(j, "frames")), nframes);
    L->n = (int)json_array_size(jl);
    L->Q = calloc((size_t)(L->n ? L->n : 1), 16 * sizeof(double));
    L->state = calloc((size_t)(L->n ? L->n : 1), sizeof *L->state);
    if (!rc && (!L->Q || !L->state)) rc = jm_fail(JM_ERR_NOMEM, "out of memory");
    for (int l = 0; l < L->n && !rc; l++) {
        json_t *o = json_array_get(jl, (size_t)l), *q = json_object_get(o, "dual_quadric"), *st = json_object_get(o, "state");
        for (int r = 0; r < 4 && !rc; r++)
            if (jm_json_get_darray(json_array_get(q, (size_t)r), L->Q + 16 * l + 4 * r, 4))
                rc = jm_fail(JM_ERR_INPUT, "%s: light %d: bad dual_quadric", path, l);
        L->state[l] = calloc(nframes ? nframes : 1, 1);
        if (!rc && (!L->state[l] || json_array_size(st) != nframes))
            rc = jm_fail(JM_ERR_INPUT, "%s: light %d: state needs %zu entries", path, l, nframes);
        for (size_t i = 0; i < nframes && !rc; i++) {
            const char *v = json_string_value(json_array_get(st, i));
            L->state[l][i] = v && !strcmp(v, "on") ? 1 : v && !strcmp(v, "off") ? 2 : 0;
        }
    }
    json_decref(j);
    if (rc) jm_lights_free(L);
    return rc;
}
