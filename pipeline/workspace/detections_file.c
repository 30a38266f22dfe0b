#include "detections_file.h"

#include "../../core/status.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "workspace.h"

#include <stdlib.h>
#include <string.h>

const char jm_detections_file_name[] = "detections.json";

json_t *jm_detection_to_json(const char *name, const jm_detection *d)
{
    json_t *f = json_object(), *bl = json_array();
    json_object_set_new(f, "name", json_string(name));
    json_object_set_new(f, "threshold", json_real(d->threshold));
    json_object_set_new(f, "diffuse_whiteness", json_real(d->diffuse_w));
    json_object_set_new(f, "rejected", json_integer(d->rejected));
    for (int i = 0; i < d->nblobs; i++) {
        const jm_blob *b = &d->blobs[i];
        json_t *o = json_object();
        double c[2] = {b->cx, b->cy}, bbox[4] = {b->x0, b->y0, b->w, b->h}, Cs[9];
        double e[5] = {b->ellipse.cx, b->ellipse.cy, b->ellipse.a, b->ellipse.b, b->ellipse.theta};
        json_object_set_new(o, "centroid", jm_json_darray(c, 2));
        json_object_set_new(o, "area", json_integer(b->area));
        json_object_set_new(o, "bbox", jm_json_darray(bbox, 4));
        json_object_set_new(o, "fit_ok", json_boolean(b->fit_ok));
        json_object_set_new(o, "fit_iou", json_real(b->fit_iou));
        json_object_set_new(o, "border", json_boolean(b->border));
        json_object_set_new(o, "cut", json_boolean(b->cut));
        json_object_set_new(o, "free_frac", json_real(b->free_frac));
        json_object_set_new(o, "clip_frac", json_real(b->clip_frac));
        if (b->fit_ok) {
            jm_ellipse_to_dual(&b->ellipse, Cs);
            json_object_set_new(o, "ellipse", jm_json_darray(e, 5));
            json_object_set_new(o, "dual_conic", jm_json_darray(Cs, 9));
        }
        json_object_set_new(o, "mean_v", json_real(b->mean_v));
        json_object_set_new(o, "max_v", json_real(b->max_v));
        json_object_set_new(o, "saturated_frac", json_real(b->saturated_frac));
        json_object_set_new(o, "edge_drop", json_real(b->edge_drop));
        json_object_set_new(o, "samples", jm_json_darray(b->samples, 2 * b->nsamples));
        json_array_append_new(bl, o);
    }
    json_object_set_new(f, "blobs", bl);
    return f;
}

int jm_detections_file_save(const char *dir, char *const *frames, size_t n)
{
    char path[4096];
    int rc = jm_path_join(path, sizeof path, dir, jm_detections_file_name);
    return rc ? jm_fail(JM_ERR_IO, "%s/%s: path too long", dir, jm_detections_file_name) : jm_json_save_items(path, "frames", frames, n);
}

typedef struct {
    jm_scene *s;
    const char *path;
} det_load;

/* Frame i's detections (one item of detections.json's frames). */
static int load_frame_detections(void *user, size_t i, const json_t *fr)
{
    const det_load *L = user;
    jm_scene *s = L->s;
    if (i >= s->n) return JM_OK; /* counted: load_detections refuses the file */
    const json_t *bl = json_object_get(fr, "blobs");
    jm_frame *f = &s->frames[i];
    f->threshold = jm_json_num(fr, "threshold"), f->diffuse_w = jm_json_num(fr, "diffuse_whiteness");
    f->ndet = (int)json_array_size(bl);
    f->dets = calloc((size_t)(f->ndet ? f->ndet : 1), sizeof(jm_det));
    if (!f->dets) return jm_nomem(NULL);
    for (int k = 0; k < f->ndet; k++) {
        const json_t *b = json_array_get(bl, (size_t)k);
        jm_det *d = &f->dets[k];
        double c[2], e[5];
        d->fit_ok = json_is_true(json_object_get(b, "fit_ok"));
        d->border = json_is_true(json_object_get(b, "border"));
        d->cut = json_is_true(json_object_get(b, "cut"));
        d->free_frac = json_number_value(json_object_get(b, "free_frac"));
        d->clip_frac = json_number_value(json_object_get(b, "clip_frac")); /* 0 when absent */
        d->area = (int)json_integer_value(json_object_get(b, "area"));
        jm_json_get_darray(json_object_get(b, "bbox"), d->bbox, 4);
        if (jm_json_get_darray(json_object_get(b, "centroid"), c, 2)) return jm_fail(JM_ERR_INPUT, "%s: frame %zu blob %d: no centroid", L->path, i + 1, k);
        jm_camera_undistort_pixel(&s->cam, c[0], c[1], &d->u, &d->v);
        if (d->fit_ok && !jm_json_get_darray(json_object_get(b, "ellipse"), e, 5)) {
            d->e = (jm_ellipse){e[0], e[1], e[2], e[3], e[4]};
            jm_ellipse_to_dual(&d->e, d->Cs);
            d->u = e[0], d->v = e[1];
        } else {
            d->fit_ok = 0;
        }
        const json_t *sm = json_object_get(b, "samples");
        d->nsamples = (int)json_array_size(sm) / 2;
        d->samples = malloc(sizeof(double) * 2 * (size_t)(d->nsamples ? d->nsamples : 1));
        if (!d->samples || (d->nsamples && jm_json_get_darray(sm, d->samples, 2 * d->nsamples)))
            return jm_fail(JM_ERR_INPUT, "%s: frame %zu blob %d: bad samples", L->path, i + 1, k);
    }
    return JM_OK;
}

/* detections.json, a frame at a time (a long video's whole tree would be ~5x the file). */
int jm_detections_file_load(const char *ws, jm_scene *s)
{
    char path[4096];
    size_t n;
    int rc = jm_ws_path(path, sizeof path, ws, jm_detections_file_name);
    det_load L = {s, path};
    if (!rc) rc = jm_json_load_items(path, "frames", load_frame_detections, &L, &n);
    if (!rc && n != s->n) rc = jm_fail(JM_ERR_INPUT, "%s: %zu frames, frames.json has %zu", path, n, s->n);
    return rc;
}

typedef struct {
    size_t n, *counts;
} count_job;

static int count_one(void *user, size_t i, const json_t *fr)
{
    count_job *j = user;
    if (i < j->n) j->counts[i] = json_array_size(json_object_get(fr, "blobs"));
    return JM_OK;
}

int jm_detections_file_counts(const char *ws, size_t n, size_t *counts)
{
    char path[4096];
    size_t seen;
    memset(counts, 0, n * sizeof *counts);
    count_job j = {n, counts};
    int rc = jm_ws_path(path, sizeof path, ws, jm_detections_file_name);
    return rc ? rc : jm_json_load_items(path, "frames", count_one, &j, &seen);
}
