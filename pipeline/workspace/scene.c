#include "scene.h"

#include "../../core/numeric.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../sfm/colmap_model.h"
#include "../../specular/quadric.h"
#include "../../core/status.h"
#include "detections_file.h"
#include "frames_file.h"
#include "plane_file.h"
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

int jm_scene_load(const char *ws, int with_detections, jm_scene *s)
{
    memset(s, 0, sizeof *s);
    char sparse[4096];
    jm_frame_rec *fr;
    size_t n;
    int rc = jm_frames_file_load(ws, &fr, &n);
    if (rc) return rc;
    jm_colmap_model m;
    jm_ws_path(sparse, sizeof sparse, ws, "sparse");
    if ((rc = jm_colmap_read_poses(sparse, &m))) {
        jm_frames_file_free(fr, n);
        return rc;
    }
    if (!m.ncameras) rc = jm_fail(JM_ERR_INPUT, "%s: no camera", sparse);
    s->frames = calloc(n ? n : 1, sizeof(jm_frame));
    if (!rc && !s->frames) rc = jm_nomem(NULL);
    if (!rc) rc = jm_plane_file_load(ws, &s->plane);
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
    if (!rc && with_detections) rc = jm_detections_file_load(ws, s);
    jm_colmap_free(&m);
    jm_frames_file_free(fr, n);
    if (rc) jm_scene_free(s);
    return rc;
}
