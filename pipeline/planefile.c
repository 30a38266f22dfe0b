#include "planefile.h"

#include "../core/status.h"
#include "../io/json.h"
#include "../sfm/camera.h"

#include <string.h>

int jm_plane_file_save(const char *path, const jm_plane *pl, size_t points, double scale, const jm_colmap_model *m, const json_t *check)
{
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
    int rc = jm_json_save(j, path);
    json_decref(j);
    return rc;
}

int jm_plane_file_load(const char *path, jm_plane *pl)
{
    json_t *j;
    int rc = jm_json_load(path, &j);
    if (rc) return rc;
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
