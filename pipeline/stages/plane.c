/* Stage plane: the dominant plane of the model's points (or plane.given, or jolimas predict's
 * model's plane), and the reconstruction check before anything is built on the model. */
#include "../../core/log.h"
#include "../../core/numeric.h"
#include "../../core/status.h"
#include "../../io/fs.h"
#include "../../sfm/check.h"
#include "../../sfm/colmap_db.h"
#include "../../sfm/plane.h"
#include "../workspace/frames_file.h"
#include "../workspace/plane_file.h"
#include "../workspace/sfm_summary.h"
#include "../workspace/workspace.h"
#include "stages.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* plane.given = "nx,ny,nz,d": normalised, oriented towards the cameras, with a frame at the
 * projection of the points' (or cameras') centroid. */
static int given_plane(const char *spec, const double *pts, size_t n, const double *cams, size_t nc, double thr, jm_plane *pl)
{
    double v[4];
    memset(pl, 0, sizeof *pl);
    if (sscanf(spec, "%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2], &v[3]) != 4)
        return jm_fail(JM_ERR_USAGE, "plane.given = '%s': expected nx,ny,nz,d", spec);
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!(len > 0)) return jm_fail(JM_ERR_USAGE, "plane.given = '%s': the normal is zero", spec);
    for (int j = 0; j < 3; j++) pl->n[j] = v[j] / len;
    pl->d = v[3] / len;
    double side = 0, c[3] = {0, 0, 0};
    const double *src = n ? pts : cams;
    size_t ns = n ? n : nc;
    for (size_t i = 0; i < nc; i++) side += jm_plane_distance(pl, cams + 3 * i);
    if (side < 0) {
        for (int j = 0; j < 3; j++) pl->n[j] = -pl->n[j];
        pl->d = -pl->d;
    }
    for (size_t i = 0; i < ns; i++)
        for (int j = 0; j < 3; j++) c[j] += src[3 * i + j] / (double)ns;
    double dc = jm_plane_distance(pl, c), ss = 0;
    for (int j = 0; j < 3; j++) pl->origin[j] = c[j] - dc * pl->n[j];
    /* u: the world axis least aligned with n, made orthogonal */
    int k = fabs(pl->n[0]) < fabs(pl->n[1]) ? (fabs(pl->n[0]) < fabs(pl->n[2]) ? 0 : 2) : (fabs(pl->n[1]) < fabs(pl->n[2]) ? 1 : 2);
    double e[3] = {0, 0, 0};
    e[k] = 1;
    double en = e[0] * pl->n[0] + e[1] * pl->n[1] + e[2] * pl->n[2];
    for (int j = 0; j < 3; j++) pl->u[j] = e[j] - en * pl->n[j];
    double un = sqrt(pl->u[0] * pl->u[0] + pl->u[1] * pl->u[1] + pl->u[2] * pl->u[2]);
    for (int j = 0; j < 3; j++) pl->u[j] /= un;
    pl->v[0] = pl->n[1] * pl->u[2] - pl->n[2] * pl->u[1];
    pl->v[1] = pl->n[2] * pl->u[0] - pl->n[0] * pl->u[2];
    pl->v[2] = pl->n[0] * pl->u[1] - pl->n[1] * pl->u[0];
    for (size_t i = 0; i < n; i++) {
        double dd = jm_plane_distance(pl, pts + 3 * i);
        if (fabs(dd) < thr) pl->inliers++, ss += dd * dd;
    }
    pl->rms = pl->inliers ? sqrt(ss / (double)pl->inliers) : 0;
    pl->threshold = thr;
    return JM_OK;
}

#define AGREE_PX 3.0

/* What the clip's metadata says of the focal, for the check's line and its refusals: where it names
 * its lens (frames.json's focal_35mm) *meta_px gets it in pixels (the 35 mm equivalent over 43.27
 * mm, 35 mm film's diagonal, times the frame's; 0: none) and hint (n bytes) the camera_params to
 * give for it ("" without). COLMAP is not started from it: on dev_phone_panel's clip every start
 * from 0.95 to 1.36 times the true focal had the guided model register 3-6 of 45 keyframes,
 * against 45 from COLMAP's own 1.2 times the longer side. */
static void intrinsics_hint(const jm_ctx *ctx, const jm_camera *cam, char *hint, size_t n, double *meta_px)
{
    const double f35 = cam ? jm_frames_file_focal_35mm(ctx->ws) : 0;
    char params[256];
    *meta_px = f35 * (cam ? hypot((double)cam->width, (double)cam->height) : 0) / hypot(36, 24);
    hint[0] = '\0';
    if (*meta_px > 0 && !jm_camera_params_with_focal(cam, *meta_px, params, sizeof params))
        snprintf(hint, n, " (the clip's metadata names a %.1f mm lens, 35 mm equivalent: e.g. sfm.camera_params = %s)", f35, params);
}

/* The check's refusal for matches that disagree with the plane: what the numbers show, and only
 * the remedies this run has not used. */
static int agreement_refused(const jm_ctx *ctx, const char *db, const jm_plane_agreement *a, double f, double dist, const char *hint)
{
    char why[400], tried[700] = "";
    if (a->own_median >= ctx->cfg.plane.min_agreement)
        snprintf(why, sizeof why, "their own best homographies fit %.1f%%: the poses are wrong", 100 * a->own_median);
    else
        snprintf(why, sizeof why,
                 "no one homography fits more than %.1f%% of a pair's matches: most lie off the plane (objects, reflections) or slipped by a "
                 "period of a repetitive texture, and the poses cannot be vouched for",
                 100 * a->own_median);
    /* auto has tried the tracked plane where the frames track */
    const int sift = !strcmp(ctx->cfg.sfm.features, "sift"), given = ctx->cfg.sfm.camera_params[0] != 0;
    const char *klt = "; try sfm.features = klt";
    if (sift && !given) snprintf(tried, sizeof tried, "%s, or give the intrinsics in sfm.camera_params if they are known%s", klt, hint);
    else if (sift) snprintf(tried, sizeof tried, "%s", klt);
    else if (!given) snprintf(tried, sizeof tried, "; give the intrinsics in sfm.camera_params if they are known%s", hint);
    return jm_fail(JM_ERR_COLMAP,
                   "%s: the reconstruction fails its check: in the median of %zu image pairs, %.1f%% of the verified matches agree within %.0f px with the "
                   "homography of the fitted plane (need %.0f%%; focal %.1f px, distortion up to %.1f px), %s%s",
                   db, a->pairs, 100 * a->pair_median, AGREE_PX, 100 * ctx->cfg.plane.min_agreement, f, dist, why, tried);
}

/* The reconstruction check, before anything is built on the model: the share of COLMAP's verified
 * matches that the fitted plane's homographies reproduce (a model built on matches slipped by a
 * period of a tiled floor, or with a wrong focal length, fails it), the intrinsics, the plane's
 * inlier RMS. *out gets the numbers for plane.json; JM_ERR_COLMAP (exit 4) with one line of them
 * if the agreement is below plane.min_agreement. No database (an imported model): not measured. */
static int check_model(jm_ctx *ctx, const jm_colmap_model *m, const jm_plane *pl, double scale, json_t **out)
{
    char db[4200];
    int rc = jm_ws_path(db, sizeof db, ctx->ws, "sfm/database.db");
    if (rc) return rc;
    json_t *c = *out = json_object(), *sum = NULL;
    /* what the sfm stage checked and how it tracked the plane (sfm/summary.json) */
    if ((rc = jm_sfm_summary_load(ctx->ws, &sum))) return rc;
    json_t *vc = json_object_get(sum, "view_check");
    json_object_set(c, "view_check", vc ? vc : json_null());
    if (json_object_get(sum, "plane_tracking")) json_object_set(c, "plane_tracking", json_object_get(sum, "plane_tracking"));
    const int view_ok = !json_is_false(json_object_get(vc, "passed"));
    json_decref(sum);
    const jm_camera *cam = m->ncameras ? &m->cameras[0] : NULL;
    double f = cam ? cam->params[0] : 0, dist = cam ? jm_camera_distortion_px(cam) : 0;
    json_object_set_new(c, "focal_px", json_real(f));
    json_object_set_new(c, "distortion_max_px", json_real(dist));
    json_object_set_new(c, "plane_rms_relative", json_real(scale > 0 ? pl->rms / scale : 0));
    json_object_set_new(c, "tolerance_px", json_real(AGREE_PX));
    json_object_set_new(c, "min_agreement", json_real(ctx->cfg.plane.min_agreement));
    if (!jm_is_file(db) || ctx->colmap_dir[0] || ctx->model_ws[0]) {
        json_object_set_new(c, "agreement", json_null());
        json_object_set_new(c, "passed", json_boolean(view_ok));
        return JM_OK;
    }
    jm_colmap_db d;
    jm_plane_agreement a;
    double fh, se;
    size_t refs;
    if ((rc = jm_colmap_db_read(db, 0, &d))) return rc;
    rc = jm_plane_agreement_measure(&d, m, pl, AGREE_PX, &a);
    if (!rc) rc = jm_focal_from_homographies(&d, m, &fh, &se, &refs);
    jm_colmap_db_free(&d);
    if (rc) return rc;
    json_object_set_new(c, "agreement", json_real(a.fraction));
    json_object_set_new(c, "agreement_pair_median", json_real(a.pair_median));
    json_object_set_new(c, "own_homography_pair_median", json_real(a.own_median));
    json_object_set_new(c, "pairs", json_integer((json_int_t)a.pairs));
    json_object_set_new(c, "matches", json_integer((json_int_t)a.matches));
    json_object_set_new(c, "focal_from_homographies_px", fh > 0 ? json_real(fh) : json_null());
    json_object_set_new(c, "focal_from_homographies_se_px", fh > 0 ? json_real(se) : json_null());
    json_object_set_new(c, "focal_references", json_integer((json_int_t)refs));
    char said[160] = "cannot say", hint[512];
    double meta = 0;
    intrinsics_hint(ctx, cam, hint, sizeof hint, &meta);
    json_object_set_new(c, "focal_metadata_px", meta > 0 ? json_real(meta) : json_null());
    if (fh > 0) snprintf(said, sizeof said, "say %.1f px", fh);
    if (meta > 0) snprintf(said + strlen(said), sizeof said - strlen(said), "; the clip's metadata %.1f px", meta);
    jm_info("plane: %.1f%% of %zu verified matches agree with the plane's homographies (median over %zu pairs %.1f%%; the pairs' own best "
            "homographies %.1f%%); focal %.1f px (the homographies %s), distortion up to %.1f px",
            100 * a.fraction, a.matches, a.pairs, 100 * a.pair_median, 100 * a.own_median, f, said, dist);
    double maxd = ctx->cfg.plane.max_focal_disagreement;
    int agree_ok = a.pairs > 0 && a.pair_median >= ctx->cfg.plane.min_agreement, focal_ok = !jm_focal_disagrees(f, fh, se, maxd);
    /* a focal COLMAP estimated (none given) that the homographies cannot confirm, for want of
     * references or of precision, is not vouched for */
    int confirmed = jm_focal_confirms(fh, se, maxd) || ctx->cfg.sfm.camera_params[0];
    json_object_set_new(c, "passed", json_boolean(agree_ok && focal_ok && confirmed && view_ok));
    if (!agree_ok) return agreement_refused(ctx, db, &a, f, dist, hint);
    if (!confirmed && fh > 0)
        return jm_fail(JM_ERR_COLMAP,
                       "%s: the reconstruction fails its check: COLMAP estimated the focal length (%.1f px), and the plane's homographies know it "
                       "only to +-%.0f%% (%.1f +- %.1f px from %zu reference images; they confirm to %.0f%%): too few or too imprecise matches (a dark "
                       "or plain surface?); give the camera's intrinsics in sfm.camera_params%s",
                       db, f, 100 * se / fh, fh, se, refs, 100 * maxd, hint);
    if (!confirmed)
        return jm_fail(JM_ERR_COLMAP,
                       "%s: the reconstruction fails its check: COLMAP estimated the focal length (%.1f px), and the plane's homographies cannot "
                       "confirm it (fewer than 3 images share 50 matches, most on the plane, with 3 others; %zu verified pairs, %zu matches): too "
                       "few features match (a dark or plain surface?); give the camera's intrinsics in sfm.camera_params%s",
                       db, f, a.pairs, a.matches, hint);
    if (!focal_ok)
        return jm_fail(JM_ERR_COLMAP,
                       "%s: the reconstruction fails its check: focal %.1f px, but the plane's homographies between %zu reference images and their neighbours "
                       "say %.1f +- %.1f px (%+.0f%%, more than %.0f%%): give the camera's intrinsics in sfm.camera_params, or leave them free",
                       db, f, refs, fh, se, 100 * (f / fh - 1), 100 * maxd);
    return JM_OK;
}

/* The plane of model m's points (plane.given, or the model workspace's for jolimas predict, or
 * RANSAC) and *scale, the points' median distance to the mean camera centre; errors name `what`. */
int jm_model_plane(const jm_ctx *ctx, const jm_colmap_model *m, const char *what, jm_plane *pl, double *scale)
{
    double *pts = malloc((m->npoints ? m->npoints : 1) * 3 * sizeof(double));
    double *cams = malloc((m->nimages ? m->nimages : 1) * 3 * sizeof(double));
    double *dist = malloc((m->npoints ? m->npoints : 1) * sizeof(double));
    int rc = pts && cams && dist ? JM_OK : jm_nomem("plane");
    if (rc) goto out;
    for (size_t i = 0; i < m->npoints; i++) memcpy(pts + 3 * i, m->points[i].xyz, 3 * sizeof(double));
    for (size_t i = 0; i < m->nimages; i++) jm_colmap_image_center(&m->images[i], cams + 3 * i);
    double cc[3] = {0, 0, 0};
    for (size_t i = 0; i < m->nimages; i++)
        for (int j = 0; j < 3; j++) cc[j] += cams[3 * i + j] / (double)m->nimages;
    for (size_t i = 0; i < m->npoints; i++) {
        double d2 = 0;
        for (int j = 0; j < 3; j++) d2 += (pts[3 * i + j] - cc[j]) * (pts[3 * i + j] - cc[j]);
        dist[i] = sqrt(d2);
    }
    *scale = m->npoints ? jm_median(dist, m->npoints) : 1;
    if (!m->npoints && !ctx->cfg.plane.given[0] && !ctx->model_ws[0]) {
        rc = jm_fail(JM_ERR_GEOMETRY, "%s: the model has no 3D points to find the plane in (give plane.given = nx,ny,nz,d)", what);
        goto out;
    }
    jm_plane_opts o;
    jm_plane_opts_init(&o);
    o.iterations = ctx->cfg.plane.ransac_iterations;
    o.threshold = ctx->cfg.plane.inlier_threshold * *scale;
    o.min_inliers = (size_t)ctx->cfg.plane.min_inliers;
    o.seed = (unsigned long long)ctx->cfg.run.seed;
    char given[512];
    snprintf(given, sizeof given, "%s", ctx->cfg.plane.given);
    if (ctx->model_ws[0]) { /* jolimas predict: the fitted workspace's plane, in the same world */
        jm_plane mpl;
        if ((rc = jm_plane_file_load(ctx->model_ws, &mpl))) goto out;
        snprintf(given, sizeof given, "%.17g,%.17g,%.17g,%.17g", mpl.n[0], mpl.n[1], mpl.n[2], mpl.d);
    }
    if (given[0]) rc = given_plane(given, pts, m->npoints, cams, m->nimages, o.threshold, pl);
    else if ((rc = jm_plane_fit(pts, m->npoints, cams, m->nimages, &o, pl, NULL))) rc = jm_fail(rc, "%s: %s", what, jm_last_error());
out:
    free(pts);
    free(cams);
    free(dist);
    return rc;
}

int jm_stage_plane(jm_ctx *ctx)
{
    char sparse[4096];
    jm_ws_path(sparse, sizeof sparse, ctx->ws, "sparse");
    jm_colmap_model m;
    int rc = jm_colmap_read(sparse, &m);
    if (rc) return rc;
    jm_plane pl;
    double scale;
    json_t *check = NULL;
    if (!(rc = jm_model_plane(ctx, &m, sparse, &pl, &scale)) && !(rc = check_model(ctx, &m, &pl, scale, &check)))
        rc = jm_plane_file_save(ctx->ws, &pl, m.npoints, scale, &m, check);
    json_decref(check);
    if (!rc)
        jm_info("plane: %zu of %zu points within %.3g (RMS %.3g), normal (%.4f, %.4f, %.4f)", pl.inliers, m.npoints, pl.threshold, pl.rms,
                pl.n[0], pl.n[1], pl.n[2]);
    jm_colmap_free(&m);
    return rc;
}
