/* Stages sfm (COLMAP or an imported model) and plane (dominant plane of the points). */
#include "../core/numeric.h"
#include "../io/cv.h"
#include "../io/fs.h"
#include "../io/json.h"
#include "../sfm/colmap_run.h"
#include "../sfm/plane.h"
#include "context.h"
#include "../core/log.h"
#include "../core/status.h"
#include "planefile.h"
#include "workspace.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* An imported model folder may hold the model itself or COLMAP's numbered sub-models. */
static int read_import(const char *dir, jm_colmap_model *m)
{
    char bin[4200], txt[4200], sub[4200];
    memset(m, 0, sizeof *m);
    int rc = jm_path_fmt(bin, sizeof bin, "%s/cameras.bin", dir);
    if (!rc) rc = jm_path_fmt(txt, sizeof txt, "%s/cameras.txt", dir);
    if (rc) return rc;
    if (jm_is_file(bin) || jm_is_file(txt)) return jm_colmap_read(dir, m);
    int found = 0;
    for (int i = 0; i < 100; i++) {
        if ((rc = jm_path_fmt(sub, sizeof sub, "%s/%d", dir, i))) { jm_colmap_free(m); return rc; }
        if (!jm_is_dir(sub)) continue;
        jm_colmap_model t;
        rc = jm_colmap_read(sub, &t);
        if (rc) { jm_colmap_free(m); return rc; }
        found = 1;
        if (t.nimages > m->nimages) { jm_colmap_free(m); *m = t; }
        else jm_colmap_free(&t);
    }
    return found ? JM_OK : jm_colmap_read(dir, m); /* reports what is missing */
}

/* jolimas predict: the new frames registered into the fitted workspace's model (its database
 * copied, features of the new frames, matches against every model image, image_registrator).
 * *m gets the cameras and the new frames only, under their own names, without points. */
static int register_frames(jm_ctx *ctx, char **names, size_t n, const char *sfm, const char *log, jm_colmap_model *m)
{
    char mdb[4200], db[4200], dir[4200], p[4400], msparse[4200], list[4200], pairs[4200], reg[4200];
    memset(m, 0, sizeof *m);
    int rc = jm_path_fmt(mdb, sizeof mdb, "%s/sfm/database.db", ctx->model_ws);
    if (!rc) rc = jm_path_fmt(msparse, sizeof msparse, "%s/sparse", ctx->model_ws);
    if (!rc) rc = jm_path_fmt(db, sizeof db, "%s/database.db", sfm);
    if (!rc) rc = jm_path_fmt(dir, sizeof dir, "%s/all/new", sfm);
    if (!rc) rc = jm_path_fmt(list, sizeof list, "%s/new_images.txt", sfm);
    if (!rc) rc = jm_path_fmt(pairs, sizeof pairs, "%s/pairs.txt", sfm);
    if (!rc) rc = jm_path_fmt(reg, sizeof reg, "%s/registered", sfm);
    if (rc) return rc;
    if (!jm_is_file(mdb))
        return jm_fail(JM_ERR_INPUT, "%s: no COLMAP database (sfm/database.db): the model must come from a jolimas run that ran COLMAP, not --colmap",
                       ctx->model_ws);
    jm_colmap_model mm;
    if ((rc = jm_colmap_read(msparse, &mm))) return rc;
    char *data = NULL;
    size_t len = 0;
    FILE *fl = NULL, *fp = NULL;
    if (!(rc = jm_read_file(mdb, &data, &len))) rc = jm_write_file_atomic(db, data, len);
    free(data);
    if (!rc) rc = jm_mkdir_p(dir);
    if (!rc && (!(fl = fopen(list, "w")) || !(fp = fopen(pairs, "w")))) rc = jm_fail(JM_ERR_IO, "%s: cannot write", sfm);
    const jm_camera *cam = mm.nimages ? jm_colmap_camera_by_id(&mm, mm.images[0].camera_id) : NULL;
    for (size_t i = 0; i < n && !rc; i++) {
        char src[4096], real[4096];
        if ((rc = jm_ws_path(src, sizeof src, ctx->ws, "images")) || (rc = jm_path_join(p, sizeof p, src, names[i]))) break;
        if (!realpath(p, real)) { rc = jm_fail(JM_ERR_INPUT, "%s: cannot resolve", p); break; }
        int w, h;
        if (cam && !(rc = jm_image_size(real, &w, &h)) && (w != cam->width || h != cam->height)) {
            rc = jm_fail(JM_ERR_INPUT, "%s: %dx%d, the model's camera is %lldx%lld", names[i], w, h, cam->width, cam->height);
            break;
        }
        if (rc) break;
        if ((rc = jm_path_join(p, sizeof p, dir, names[i]))) break;
        unlink(p);
        if (symlink(real, p)) { rc = jm_fail(JM_ERR_IO, "%s: cannot link", p); break; }
        fprintf(fl, "new/%s\n", names[i]);
        for (size_t k = 0; k < mm.nimages; k++) fprintf(fp, "new/%s %s\n", names[i], mm.images[k].name);
        for (size_t k = i + 1; k < n; k++) fprintf(fp, "new/%s new/%s\n", names[i], names[k]);
    }
    if (fl && fclose(fl) && !rc) rc = jm_fail(JM_ERR_IO, "%s: cannot write", list);
    if (fp && fclose(fp) && !rc) rc = jm_fail(JM_ERR_IO, "%s: cannot write", pairs);
    if (!rc && (!mm.nimages || !mm.ncameras)) rc = jm_fail(JM_ERR_INPUT, "%s: the model has no images", msparse);
    if (!rc && !(rc = jm_path_fmt(p, sizeof p, "%s/all", sfm))) {
        jm_colmap_reg_job job = {db, p, list, pairs, msparse, reg, log, mm.images[0].camera_id, ctx->cfg.sfm.max_features, ctx->cfg.run.threads};
        rc = jm_colmap_register(&job, m);
    }
    jm_colmap_free(&mm);
    if (rc) return rc;
    size_t k = 0;
    for (size_t i = 0; i < m->nimages; i++) {
        jm_colmap_image *im = &m->images[i];
        free(im->points2d);
        im->points2d = NULL, im->npoints2d = 0;
        if (strncmp(im->name, "new/", 4)) { free(im->name); continue; }
        memmove(im->name, im->name + 4, strlen(im->name) - 3);
        m->images[k++] = *im;
    }
    m->nimages = k;
    for (size_t i = 0; i < m->npoints; i++) free(m->points[i].track);
    free(m->points);
    m->points = NULL, m->npoints = 0;
    return JM_OK;
}

int jm_stage_sfm(jm_ctx *ctx)
{
    char **names;
    size_t n;
    int rc = jm_ws_frames(ctx->ws, &names, &n);
    if (rc) return rc;
    char sfm[4096], sparse[4096], imgs[4096], db[4200], models[4200], log[4200], logs[4096];
    jm_colmap_model m;
    /* the log outlives a failed stage (whose outputs are removed): it is not in sfm/ */
    if ((rc = jm_ws_path(sfm, sizeof sfm, ctx->ws, "sfm")) || (rc = jm_ws_path(sparse, sizeof sparse, ctx->ws, "sparse")) ||
        (rc = jm_ws_path(imgs, sizeof imgs, ctx->ws, "images")) || (rc = jm_path_fmt(db, sizeof db, "%s/database.db", sfm)) ||
        (rc = jm_path_fmt(models, sizeof models, "%s/models", sfm)) || (rc = jm_ws_path(logs, sizeof logs, ctx->ws, "logs")) ||
        (rc = jm_path_fmt(log, sizeof log, "%s/colmap.log", logs)))
        goto out;
    if ((rc = jm_mkdir_p(sfm)) || (rc = jm_mkdir_p(sparse)) || (rc = jm_mkdir_p(logs))) goto out;
    unlink(log);
    if (ctx->model_ws[0]) {
        if ((rc = register_frames(ctx, names, n, sfm, log, &m))) goto out;
    } else if (ctx->colmap_dir[0]) {
        if ((rc = read_import(ctx->colmap_dir, &m))) goto out;
        jm_info("sfm: imported %s (%zu images, %zu points)", ctx->colmap_dir, m.nimages, m.npoints);
    } else {
        const jm_config *c = &ctx->cfg;
        /* auto: video frames are ordered (sequential); small unordered sets are matched exhaustively */
        int exhaustive = !strcmp(c->sfm.matcher, "exhaustive") ||
                         (!strcmp(c->sfm.matcher, "auto") && !ctx->input_is_video && n <= (size_t)c->sfm.exhaustive_max);
        jm_colmap_job job = {db, imgs, models, log,
                             c->sfm.camera_model, c->sfm.camera_params, exhaustive, c->sfm.overlap,
                             c->sfm.max_features, c->run.threads, c->sfm.single_thread, c->run.seed, 3};
        if ((rc = jm_colmap_reconstruct(&job, &m))) goto out;
    }
    size_t registered = 0;
    json_t *missing = json_array();
    for (size_t i = 0; i < n; i++) {
        if (jm_colmap_image_by_name(&m, names[i])) registered++;
        else json_array_append_new(missing, json_string(names[i]));
    }
    size_t need = ctx->model_ws[0] ? 1 : (size_t)(ctx->cfg.sfm.min_registered > 3 ? ctx->cfg.sfm.min_registered : 3);
    if (registered < need) {
        json_decref(missing);
        jm_colmap_free(&m);
        rc = jm_fail(ctx->colmap_dir[0] ? JM_ERR_INPUT : JM_ERR_COLMAP,
                     "sfm: only %zu of %zu frames are registered in the model (need %zu); see %s", registered, n, need,
                     ctx->colmap_dir[0] ? ctx->colmap_dir : log);
        goto out;
    }
    if (registered < n) jm_warn("sfm: %zu of %zu frames not registered; their masks will be empty", n - registered, n);
    rc = jm_colmap_write_binary(sparse, &m);
    json_t *sum = json_object();
    json_object_set_new(sum, "frames", json_integer((json_int_t)n));
    json_object_set_new(sum, "registered", json_integer((json_int_t)registered));
    json_object_set_new(sum, "points", json_integer((json_int_t)m.npoints));
    json_object_set_new(sum, "unregistered", missing);
    json_object_set_new(sum, "imported", json_string(ctx->colmap_dir));
    json_object_set_new(sum, "model", json_string(ctx->model_ws));
    char p[4200];
    if (!rc && !(rc = jm_path_fmt(p, sizeof p, "%s/summary.json", sfm))) rc = jm_json_save(sum, p);
    json_decref(sum);
    jm_info("sfm: %zu/%zu frames registered, %zu points", registered, n, m.npoints);
    jm_colmap_free(&m);
out:
    jm_free_list(names, n);
    return rc;
}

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

int jm_stage_plane(jm_ctx *ctx)
{
    char sparse[4096], out[4096];
    jm_ws_path(sparse, sizeof sparse, ctx->ws, "sparse");
    jm_ws_path(out, sizeof out, ctx->ws, "plane.json");
    jm_colmap_model m;
    int rc = jm_colmap_read(sparse, &m);
    if (rc) return rc;
    double *pts = malloc((m.npoints ? m.npoints : 1) * 3 * sizeof(double));
    double *cams = malloc((m.nimages ? m.nimages : 1) * 3 * sizeof(double));
    double *dist = malloc((m.npoints ? m.npoints : 1) * sizeof(double));
    if (!pts || !cams || !dist) {
        rc = jm_nomem("plane");
        goto out;
    }
    for (size_t i = 0; i < m.npoints; i++) memcpy(pts + 3 * i, m.points[i].xyz, 3 * sizeof(double));
    for (size_t i = 0; i < m.nimages; i++) jm_colmap_image_center(&m.images[i], cams + 3 * i);
    /* scale: median distance from the points to the mean camera centre */
    double cc[3] = {0, 0, 0};
    for (size_t i = 0; i < m.nimages; i++)
        for (int j = 0; j < 3; j++) cc[j] += cams[3 * i + j] / (double)m.nimages;
    for (size_t i = 0; i < m.npoints; i++) {
        double d2 = 0;
        for (int j = 0; j < 3; j++) d2 += (pts[3 * i + j] - cc[j]) * (pts[3 * i + j] - cc[j]);
        dist[i] = sqrt(d2);
    }
    double scale = m.npoints ? jm_median(dist, m.npoints) : 1;
    if (!m.npoints && !ctx->cfg.plane.given[0] && !ctx->model_ws[0]) {
        rc = jm_fail(JM_ERR_GEOMETRY, "%s: the model has no 3D points to find the plane in (give plane.given = nx,ny,nz,d)", sparse);
        goto out;
    }
    jm_plane_opts o;
    jm_plane_opts_init(&o);
    o.iterations = ctx->cfg.plane.ransac_iterations;
    o.threshold = ctx->cfg.plane.inlier_threshold * scale;
    o.min_inliers = (size_t)ctx->cfg.plane.min_inliers;
    o.seed = (unsigned long long)ctx->cfg.run.seed;
    jm_plane pl;
    char given[512];
    snprintf(given, sizeof given, "%s", ctx->cfg.plane.given);
    if (ctx->model_ws[0]) { /* jolimas predict: the fitted workspace's plane, in the same world */
        char mp[4200];
        jm_plane mpl;
        if ((rc = jm_path_fmt(mp, sizeof mp, "%s/plane.json", ctx->model_ws)) || (rc = jm_plane_file_load(mp, &mpl))) goto out;
        double nd[4] = {mpl.n[0], mpl.n[1], mpl.n[2], mpl.d};
        snprintf(given, sizeof given, "%.17g,%.17g,%.17g,%.17g", nd[0], nd[1], nd[2], nd[3]);
    }
    if (given[0]) {
        if ((rc = given_plane(given, pts, m.npoints, cams, m.nimages, o.threshold, &pl))) goto out;
    } else if ((rc = jm_plane_fit(pts, m.npoints, cams, m.nimages, &o, &pl, NULL))) {
        rc = jm_fail(rc, "%s: %s", sparse, jm_last_error());
        goto out;
    }
    rc = jm_plane_file_save(out, &pl, m.npoints, scale, &m);
    jm_info("plane: %zu of %zu points within %.3g (RMS %.3g), normal (%.4f, %.4f, %.4f)", pl.inliers, m.npoints,
            pl.threshold, pl.rms, pl.n[0], pl.n[1], pl.n[2]);
out:
    free(pts);
    free(cams);
    free(dist);
    jm_colmap_free(&m);
    return rc;
}
