#include "diffuse_file.h"

#include "../../core/status.h"
#include "../../io/exr.h"
#include "../../io/png.h"
#include "../../io/srgb.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "workspace.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char jm_diffuse_file_name[] = "plane_diffuse.exr";
#define DIFFUSE_FILE jm_diffuse_file_name
#define PREVIEW_FILE "plane_diffuse.png"

int jm_diffuse_file_present(const char *ws) { return jm_ws_has_file(ws, DIFFUSE_FILE); }

int jm_diffuse_file_save(const char *ws, const jm_diffuse_map *m, const jm_scene *s)
{
    char path[4096];
    if (jm_ws_path(path, sizeof path, ws, DIFFUSE_FILE)) return JM_ERR_IO;
    size_t nc = (size_t)m->w * m->h;
    float *cnt = malloc(sizeof *cnt * nc);
    if (!cnt) return jm_nomem("diffuse map");
    for (size_t c = 0; c < nc; c++) cnt[c] = m->count[c];
    json_t *g = json_object();
    for (size_t i = 0; i < s->n && i < m->nframes; i++) json_object_set_new(g, s->frames[i].name, json_real(m->gain[i]));
    char *gs = json_dumps(g, JSON_COMPACT | JSON_SORT_KEYS);
    json_decref(g);
    jm_exr_plane pl[3] = {{"Y", m->lin, NULL}, {"count", cnt, NULL}, {"spread", m->spread, NULL}};
    jm_exr_attr at[3] = {{"jolimas/planeOrigin", JM_EXR_V3D, NULL, {m->s0, m->t0, 0}, 0},
                         {"jolimas/planeCell", JM_EXR_DOUBLE, NULL, {m->cell}, 0},
                         {"jolimas/gains", JM_EXR_STRING, gs ? gs : "{}", {0}, 0}};
    int rc = gs ? jm_exr_write(path, m->w, m->h, pl, 3, at, 3, JM_EXR_PIZ) : jm_nomem("diffuse map");
    free(gs);
    free(cnt);
    return rc;
}

int jm_diffuse_file_load(const char *ws, const jm_scene *s, jm_diffuse_map *m)
{
    memset(m, 0, sizeof *m);
    char path[4096];
    jm_exr_image im;
    int rc = jm_ws_path(path, sizeof path, ws, DIFFUSE_FILE);
    if (rc || (rc = jm_exr_read(path, 0, &im))) return rc;
    const float *y = jm_exr_channel(&im, "Y"), *cnt = jm_exr_channel(&im, "count"), *sp = jm_exr_channel(&im, "spread");
    double o[3] = {0}, cell = 0;
    char *gs = NULL;
    json_t *g = NULL;
    if (!y || !cnt || !sp) rc = jm_fail(JM_ERR_INPUT, "%s: no Y, count or spread channel", path);
    if (!rc) rc = jm_exr_read_attr_num(path, "jolimas/planeCell", JM_EXR_DOUBLE, &cell);
    if (!rc) rc = jm_exr_read_attr_num(path, "jolimas/planeOrigin", JM_EXR_V3D, o);
    if (!rc) rc = jm_exr_read_attr_string(path, "jolimas/gains", &gs);
    if (!rc && !(g = json_loads(gs, 0, NULL))) rc = jm_fail(JM_ERR_INPUT, "%s: jolimas/gains is not JSON", path);
    free(gs);
    size_t nc = (size_t)im.width * im.height;
    if (!rc) {
        m->w = im.width, m->h = im.height, m->s0 = o[0], m->t0 = o[1], m->cell = cell, m->nframes = s->n;
        m->lin = malloc(sizeof *m->lin * nc), m->count = malloc(sizeof *m->count * nc), m->spread = malloc(sizeof *m->spread * nc);
        m->gain = malloc(sizeof *m->gain * (s->n ? s->n : 1));
        if (!m->lin || !m->count || !m->spread || !m->gain) rc = jm_nomem("diffuse map");
    }
    for (size_t c = 0; c < nc && !rc; c++) m->lin[c] = y[c], m->count[c] = (unsigned short)cnt[c], m->spread[c] = sp[c];
    for (size_t i = 0; i < s->n && !rc; i++) {
        const json_t *v = json_object_get(g, s->frames[i].name);
        m->gain[i] = json_is_number(v) ? json_number_value(v) : NAN;
    }
    json_decref(g);
    jm_exr_free(&im);
    if (rc) jm_diffuse_free(m);
    return rc;
}

int jm_diffuse_file_save_preview(const char *ws, const jm_diffuse_map *m, int min_views)
{
    char path[4096];
    jm_image pv;
    int rc = jm_ws_path(path, sizeof path, ws, PREVIEW_FILE);
    if (rc || (rc = jm_image_alloc(&pv, m->w, m->h, 1))) return rc;
    for (int b = 0; b < m->h; b++)
        for (int a = 0; a < m->w; a++) {
            size_t c = (size_t)b * m->w + a;
            pv.data[(size_t)b * pv.stride + a] = m->count[c] >= (unsigned)min_views ? (unsigned char)(jm_linear_to_srgb(m->lin[c]) + 0.5) : 0;
        }
    rc = jm_png_write_file(path, &pv);
    jm_image_free(&pv);
    return rc;
}

int jm_diffuse_file_preview(const char *ws, char **png, size_t *n)
{
    char path[4096];
    *png = NULL, *n = 0;
    if (jm_ws_path(path, sizeof path, ws, PREVIEW_FILE) || !jm_is_file(path)) return JM_OK;
    return jm_read_file(path, png, n);
}
