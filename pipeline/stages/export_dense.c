/* export.formats += undistorted: COLMAP's image_undistorter workspace in ws/dense, with masks
 * drawn directly in the undistorted cameras, for COLMAP dense reconstruction:
 * dense/masks/<image name>.png, 0 = specular (not fused), 255 = keep, the undistorted image's size,
 * for stereo_fusion --StereoFusion.mask_path (which resizes masks but does not undistort them). */
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/proc.h"
#include "../../sfm/colmap_model.h"
#include "../../sfm/colmap_run.h"
#include "../../specular/predict.h"
#include "export_dense.h"
#include "stages.h"
#include "../../core/log.h"
#include "../workspace/scene.h"
#include "../../core/numeric.h"
#include "../../core/status.h"
#include "../workspace/lights_file.h"
#include "../workspace/workspace.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The keep mask of frame i in an undistorted camera u: the lights' conics mapped by K_u K^-1. */
static int dense_mask(jm_ctx *ctx, const jm_scene *s, const jm_lights *L, size_t i, const jm_camera *u, const char *path)
{
    const jm_frame *f = &s->frames[i];
    double Ku[9], Ki[9], Hm[9];
    jm_camera_K(u, Ku);
    if (jm_mat3_inverse(s->K, Ki)) return jm_fail(JM_ERR_GEOMETRY, "%s: singular intrinsics", f->name);
    jm_mat3_mul(Ku, Ki, Hm);
    jm_image m;
    int rc = jm_image_alloc(&m, (int)u->width, (int)u->height, 1);
    if (rc) return rc;
    memset(m.data, 0, m.stride * (size_t)m.height);
    for (int l = 0; l < L->n; l++) {
        jm_shape sh;
        if (!jm_lights_predicted(L, l, i, f->registered, f->Pm, &sh)) continue;
        for (int k = 0; k < sh.n; k++) { /* each conic of its shape into the undistorted camera */
            jm_ellipse eu;
            double C[9], Cu[9];
            jm_ellipse_to_point(&sh.e[k], C);
            if (jm_point_transform(Hm, C, Cu) || jm_point_to_ellipse(Cu, &eu)) continue;
            jm_ellipse_raster(&eu, m.data, m.width, m.height, m.stride, 255);
        }
        double qu[8]; /* a panel's inside, its corners into the undistorted camera */
        for (int k = 0; k < sh.nq; k++) {
            const double *x = sh.quad + 2 * k, w = Hm[6] * x[0] + Hm[7] * x[1] + Hm[8];
            qu[2 * k] = (Hm[0] * x[0] + Hm[1] * x[1] + Hm[2]) / w, qu[2 * k + 1] = (Hm[3] * x[0] + Hm[4] * x[1] + Hm[5]) / w;
        }
        if (sh.nq == 4) jm_predict_quad_raster(qu, m.data, m.width, m.height, m.stride, 255);
    }
    if (ctx->cfg.predict.dilate_px > 0) rc = jm_cv_dilate(&m, ctx->cfg.predict.dilate_px);
    for (size_t p = 0; p < m.stride * (size_t)m.height; p++) m.data[p] = m.data[p] ? 0 : 255;
    if (!rc) rc = jm_image_write(path, &m);
    jm_image_free(&m);
    return rc;
}

int jm_export_dense(jm_ctx *ctx, const jm_scene *s, const jm_lights *L)
{
    char tmp[4096], dst[4096], images[4096], sparse[4096], log[4096], p[4200];
    int rc;
    if ((rc = jm_ws_path(tmp, sizeof tmp, ctx->ws, "dense.tmp")) || (rc = jm_ws_path(dst, sizeof dst, ctx->ws, "dense")) ||
        (rc = jm_ws_path(images, sizeof images, ctx->ws, "images")) || (rc = jm_ws_path(sparse, sizeof sparse, ctx->ws, "sparse")) ||
        (rc = jm_ws_path(log, sizeof log, ctx->ws, "logs")))
        return rc;
    if ((rc = jm_mkdir_p(log))) return rc;
    strncat(log, "/colmap.log", sizeof log - strlen(log) - 1);
    if (jm_is_dir(tmp) && (rc = jm_remove_tree(tmp))) return rc; /* a killed earlier try */
    if ((rc = jm_mkdir_p(tmp))) return rc;
    jm_info("export: colmap image_undistorter into %s", dst);
    char *argv[] = {"colmap", "image_undistorter", "--image_path", images, "--input_path", sparse, "--output_path", tmp,
                    "--output_type", "COLMAP", NULL};
    int ec;
    if ((rc = jm_proc_run(argv, log, &ec))) return rc;
    if (ec == 127) rc = jm_fail(JM_ERR_COLMAP, "colmap: not found on PATH (needed by export.formats = undistorted)");
    else if (ec) rc = jm_fail(JM_ERR_COLMAP, "colmap image_undistorter failed (exit %d); see %s", ec, log);
    jm_colmap_model m = {0};
    if (!rc && !(rc = jm_path_join(p, sizeof p, tmp, "sparse"))) rc = jm_colmap_read(p, &m);
    if (!rc && !(rc = jm_path_join(p, sizeof p, tmp, "masks"))) rc = jm_mkdir_p(p);
    size_t written = 0;
    for (size_t i = 0; i < s->n && !rc; i++) {
        const jm_colmap_image *im = jm_colmap_image_by_name(&m, s->frames[i].name);
        if (!im || !s->frames[i].registered) continue;
        const jm_camera *u = jm_colmap_camera_by_id(&m, im->camera_id);
        if (!u || u->model != JM_CAM_PINHOLE) {
            rc = jm_fail(JM_ERR_COLMAP, "%s/sparse: image %s: the undistorted camera is not PINHOLE", tmp, im->name);
            break;
        }
        if (!(rc = jm_path_fmt(p, sizeof p, "%s/masks/%s.png", tmp, im->name))) /* stereo fusion wants the image name + .png */
            rc = dense_mask(ctx, s, L, i, u, p);
        written++;
    }
    jm_colmap_free(&m);
    if (!rc && jm_is_dir(dst)) rc = jm_remove_tree(dst);
    if (!rc && rename(tmp, dst)) rc = jm_fail(JM_ERR_IO, "%s: cannot rename to %s", tmp, dst);
    if (rc) jm_remove_tree(tmp);
    else jm_info("export: %zu undistorted masks in %s/masks", written, dst);
    return rc;
}
