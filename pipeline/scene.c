#include "scene.h"

#include "../core/numeric.h"
#include "../io/fs.h"
#include "../io/json.h"
#include "../sfm/colmap_model.h"
#include "../specular/quadric.h"
#include "../core/status.h"
#include "planefile.h"
#include "workspace.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void jm_scene_free(jm_scene *s)
{
    if (!s) return;
    for (size_t i = 0; i < s->n; i++) {
        for (int k = 0; k < s->frames[i].ndet; k++) free(s->frames[i].dets[k].samples);
        free(s->frames[i].dets);
        free(s->frames[i].name);
    }
    free(s->frames);
    memset(s, 0, sizeof *s);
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
static int load_detections(const char *ws, jm_scene *s)
{
    char path[4096];
    size_t n;
    int rc = jm_ws_path(path, sizeof path, ws, "detections.json");
    det_load L = {s, path};
    if (!rc) rc = jm_json_load_items(path, "frames", load_frame_detections, &L, &n);
    if (!rc && n != s->n) rc = jm_fail(JM_ERR_INPUT, "%s: %zu frames, frames.json has %zu", path, n, s->n);
    return rc;
}

int jm_scene_load(const char *ws, int with_detections, jm_scene *s)
{
    memset(s, 0, sizeof *s);
    char sparse[4096], path[4096];
    jm_frame_rec *fr;
    size_t n;
    int rc = jm_ws_frame_records(ws, &fr, &n);
    if (rc) return rc;
    jm_colmap_model m;
    jm_ws_path(sparse, sizeof sparse, ws, "sparse");
    if ((rc = jm_colmap_read_poses(sparse, &m))) {
        jm_frame_records_free(fr, n);
        return rc;
    }
    if (!m.ncameras) rc = jm_fail(JM_ERR_INPUT, "%s: no camera", sparse);
    s->frames = calloc(n ? n : 1, sizeof(jm_frame));
    if (!rc && !s->frames) rc = jm_nomem(NULL);
    if (!rc && !(rc = jm_ws_path(path, sizeof path, ws, "plane.json"))) rc = jm_plane_file_load(path, &s->plane);
    if (!rc) {
        s->n = n;
        s->cam = m.cameras[0];
        s->width = (int)s->cam.width, s->height = (int)s->cam.height;
        jm_camera_K(&s->cam, s->K);
        jm_plane_reflection(&s->plane, s->S);
        double *dist = malloc(n * sizeof(double));
        size_t nd = 0;
        for (size_t i = 0; i < n; i++) {
            jm_frame *f = &s->frames[i];
            f->name = fr[i].name;
            fr[i].name = NULL;
            f->source_index = fr[i].source_index;
            f->time = fr[i].time;
        f->key = fr[i].key;
            const jm_colmap_image *im = jm_colmap_image_by_name(&m, f->name);
            if (!im) continue;
            f->registered = 1;
            jm_quat_to_R(im->q, f->R);
            memcpy(f->t, im->t, sizeof f->t);
            jm_camera_P(s->K, f->R, f->t, f->P);
            jm_mirror_camera(f->P, s->S, f->Pm);
            jm_colmap_image_center(im, f->C);
            if (dist) dist[nd++] = fabs(jm_plane_distance(&s->plane, f->C));
        }
        jm_ws_path(sparse, sizeof sparse, ws, "sparse");
        if (dist && nd) s->scale = jm_median(dist, nd);
        free(dist);
        if (!(s->scale > 0)) rc = jm_fail(JM_ERR_GEOMETRY, "%s: the cameras lie on the plane", sparse);
    }
    if (!rc && with_detections) rc = load_detections(ws, s);
    jm_colmap_free(&m);
    jm_frame_records_free(fr, n);
    if (rc) jm_scene_free(s);
    return rc;
}
