#include "plane_file.h"

#include "../../core/status.h"
#include "../../io/json.h"
#include "../../sfm/camera.h"
#include "workspace.h"

#include <string.h>

#define PLANE_FILE "plane.json"

int jm_plane_file_present(const char *ws) { return jm_ws_has_file(ws, PLANE_FILE); }

int jm_plane_file_path(const char *ws, char *out, size_t n) { return jm_ws_path(out, n, ws, PLANE_FILE); }

int jm_plane_file_save(const char *ws, const jm_plane *pl, size_t points, double scale, const jm_colmap_model *m, const json_t *check)
{
    char path[4096];
    int rc = jm_ws_path(path, sizeof path, ws, PLANE_FILE);
    if (rc) return rc;
    json_t *j = json_object(), *hs = json_object();
    json_object_set_new(j, "normal", jm_json_darray(pl->n, 3));
    json_object_set_new(j, "d", json_real(pl->d));
    json_object_set_new(j, "origin", jm_json_darray(pl->origin, 3));
    json_object_set_new(j, "axis_u", jm_json_darray(pl->u, 3));
    json_object_set_new(j, "axis_v", jm_json_darray(pl->v, 3));
    json_object_set_new(j, "inliers", json_integer((json_int_t)pl->inliers));
    json_object_set_new(j, "points", json_integer((json_int_t)points));
    json_object_set_new(j, "rms", json_real(pl->rms));
    json_object_set_new(j, "threshold", json_real(pl->threshold));
    json_object_set_new(j, "scale", json_real(scale));
    for (size_t i = 0; i < m->nimages; i++) {
        const jm_camera *c = jm_colmap_camera_by_id(m, m->images[i].camera_id);
        double K[9], R[9], H[9];
        jm_camera_K(c, K);
        jm_quat_to_R(m->images[i].q, R);
        jm_plane_homography(pl, K, R, m->images[i].t, H);
        json_object_set_new(hs, m->images[i].name, jm_json_darray(H, 9));
    }
    json_object_set_new(j, "homographies", hs);
    if (check) json_object_set(j, "check", (json_t *)check);
    rc = jm_json_save(j, path);
    json_decref(j);
    return rc;
}

int jm_plane_file_load(const char *ws, jm_plane *pl)
{
    char path[4096];
    json_t *j;
    int rc = jm_ws_path(path, sizeof path, ws, PLANE_FILE);
    if (rc || (rc = jm_json_load(path, &j))) return rc;
    memset(pl, 0, sizeof *pl);
    if (jm_json_get_darray(json_object_get(j, "normal"), pl->n, 3) || !json_is_number(json_object_get(j, "d")) ||
        jm_json_get_darray(json_object_get(j, "origin"), pl->origin, 3) ||
        jm_json_get_darray(json_object_get(j, "axis_u"), pl->u, 3) || jm_json_get_darray(json_object_get(j, "axis_v"), pl->v, 3))
        rc = jm_fail(JM_ERR_INPUT, "%s: missing or bad normal/d/origin/axis", path);
    pl->d = json_number_value(json_object_get(j, "d"));
    pl->inliers = (size_t)json_integer_value(json_object_get(j, "inliers"));
    pl->rms = json_number_value(json_object_get(j, "rms"));
    pl->threshold = json_number_value(json_object_get(j, "threshold"));
    json_decref(j);
    return rc;
}

int jm_plane_file_record(const char *ws, jm_plane_record *r)
{
    char path[4096];
    json_t *j;
    memset(r, 0, sizeof *r);
    int rc = jm_ws_path(path, sizeof path, ws, PLANE_FILE);
    if (rc || (rc = jm_json_load(path, &j))) return rc;
    r->points = (size_t)json_integer_value(json_object_get(j, "points"));
    r->registered = json_object_size(json_object_get(j, "homographies"));
    r->check = json_incref(json_object_get(j, "check"));
    json_decref(j);
    return JM_OK;
}
