/* Stage sfm: COLMAP (or an imported model, or jolimas predict's registration into a fitted workspace's model) on the keyframes, the other frames localised against it. */
#include "../../core/numeric.h"
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../sfm/colmap_run.h"
#include "../../sfm/check.h"
#include "../../sfm/guided.h"
#include "../../sfm/localise.h"
#include "../../sfm/viewcheck.h"
#include "../../sfm/plane.h"
#include "stages.h"
#include "../../core/log.h"
#include "../../core/status.h"
#include "../workspace/plane_file.h"
#include "../workspace/workspace.h"
#include "../workspace/frames_file.h"
#include "../workspace/sfm_summary.h"
#include "../run/parallel.h"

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

/* SIFT starts from the image doubled (COLMAP's first octave -1) only where the doubled image stays
 * within sfm.max_image_size, the bound on the image SIFT works on: a 1920x1080 keyframe doubled is
 * 3840 px, 3.4x the extraction time for a third more keypoints (README, SIFT's first octave). */
static int sift_no_upsampling(const jm_config *c, int width, int height)
{
    return 2 * (width > height ? width : height) > c->sfm.max_image_size;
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
        jm_colmap_reg_job job = {db, p, list, pairs, msparse, reg, log, mm.images[0].camera_id, ctx->cfg.sfm.max_features,
                                 ctx->cfg.sfm.max_image_size, ctx->cfg.run.threads,
                                 cam && sift_no_upsampling(&ctx->cfg, (int)cam->width, (int)cam->height)};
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

/* Consecutive frames whose plane homography fewer corners support do not track (sfm.features =
 * auto: COLMAP's own matcher). */
#define KLT_MIN_INLIERS 60
#define KLT_CORNERS 2000
#define GUIDE_RADIUS_PX 4

typedef struct {
    jm_klt k;
    char **names;
    size_t n;
    int overlap;
} guide_t;

static int guided(void *arg, const char *database, const char *matches)
{
    guide_t *g = arg;
    jm_colmap_db db;
    size_t total;
    int rc = jm_colmap_db_read(database, 1, &db);
    if (!rc) rc = jm_guided_match(&db, g->names, g->n, &g->k, g->overlap, GUIDE_RADIUS_PX, matches, &total);
    jm_colmap_db_free(&db);
    if (!rc) jm_info("sfm: %zu SIFT matches guided by the tracked homographies", total);
    return rc;
}

/* imgs/<name> of each frame, in a list for jm_free_list (*out NULL on failure). */
static int image_paths(const char *imgs, char *const *names, size_t n, char ***out)
{
    char **paths = calloc(n ? n : 1, sizeof *paths);
    int rc = paths ? JM_OK : jm_nomem("sfm");
    for (size_t i = 0; i < n && !rc; i++) {
        char p[4200];
        if (!(rc = jm_path_join(p, sizeof p, imgs, names[i])) && !(paths[i] = strdup(p))) rc = jm_nomem("sfm");
    }
    if (rc && paths) jm_free_list(paths, n), paths = NULL;
    *out = paths;
    return rc;
}

/* sfm.features: the plane's frame-to-frame homographies tracked through the frames in g->k
 * (*use = 1), or COLMAP's own matching (*use = 0: asked for, or auto and the frames do not track). */
static int track_frames(jm_ctx *ctx, char **names, size_t n, const char *imgs, guide_t *g, int *use, json_t *sum)
{
    *use = 0;
    const char *mode = ctx->cfg.sfm.features;
    if (!strcmp(mode, "sift") || n < 2) return JM_OK;
    char **paths;
    int rc = image_paths(imgs, names, n, &paths);
    if (!rc) rc = jm_klt_track(paths, n, KLT_CORNERS, &g->k);
    jm_free_list(paths, n);
    if (rc) return rc;
    size_t at, switched = 0;
    int weakest = jm_klt_weakest(&g->k, &at);
    for (size_t k = 0; k + 1 < n; k++) switched += g->k.steps[k].switched && g->k.steps[k].inliers;
    json_object_set_new(sum, "plane_tracking", json_pack("{s:i, s:i, s:i}", "steps", (int)(n - 1), "weakest_inliers", weakest,
                                                         "chosen_against_most_corners", (int)switched));
    if (switched)
        jm_info("sfm: in %zu of %zu steps the plane's motion that most corners supported lined the images up worse than another one: "
                "the other kept (a periodic texture)", switched, n - 1);
    if (weakest < KLT_MIN_INLIERS) {
        if (!strcmp(mode, "auto")) {
            jm_info("sfm: %s and %s share only %d tracked plane corners: COLMAP's own matching", names[at], names[at + 1], weakest);
            jm_klt_free(&g->k);
            return JM_OK;
        }
        jm_warn("sfm: %s and %s share only %d tracked plane corners: matching is unguided there", names[at], names[at + 1], weakest);
    }
    jm_info("sfm: plane tracked through %zu frames (at least %d corners from one to the next)", n, weakest);
    g->names = names, g->n = n, g->overlap = ctx->cfg.sfm.overlap;
    *use = 1;
    return JM_OK;
}

/* Planar scenes weaken self-calibration: if the focal length COLMAP estimated and the one the
 * plane's inter-image homographies imply disagree by more than sfm.focal_recheck, COLMAP runs
 * again with the latter held fixed (distortion still refined; camera_params written to params;
 * *rerun_focal gets the focal, 0 if no rerun). */
static int focal_recheck(jm_ctx *ctx, jm_colmap_job *job, jm_colmap_model *m, char *params, size_t len, double *rerun_focal)
{
    *rerun_focal = 0;
    if (!m->ncameras) return JM_OK;
    jm_colmap_db d;
    double fh, se;
    size_t refs;
    int rc = jm_colmap_db_read(job->database, 0, &d);
    if (!rc) rc = jm_focal_from_homographies(&d, m, &fh, &se, &refs);
    jm_colmap_db_free(&d);
    const jm_camera *cam = &m->cameras[0];
    double f = cam->params[0];
    if (rc || !jm_focal_disagrees(f, fh, se, ctx->cfg.sfm.focal_recheck)) return rc;
    if (jm_camera_params_with_focal(cam, fh, params, len)) return jm_fail(JM_ERR_INTERNAL, "sfm: camera parameters too long");
    jm_warn("sfm: COLMAP's focal length %.1f px and the %.1f +- %.1f px its plane's homographies imply (%zu reference images) differ by %.0f%%: "
            "running COLMAP again with the focal held at %.1f px",
            f, fh, se, refs, 100 * fabs(f / fh - 1), fh);
    job->camera_params = params, job->refine_distortion = 1;
    jm_colmap_free(m);
    *rerun_focal = fh;
    return jm_colmap_reconstruct(job, m);
}

/* The frames that are not keyframes posed against the keyframes' model m (plane from its points),
 * added to it; each one that is not, named in a warning and in sum's "unlocalised". */
static int localise_rest(jm_ctx *ctx, char **names, size_t n, const char *imgs, jm_colmap_model *m, json_t *sum)
{
    jm_plane pl;
    double scale;
    int rc = jm_model_plane(ctx, m, "sfm", &pl, &scale);
    jm_localise_result *res = calloc(n, sizeof *res);
    char **paths = NULL;
    if (!rc && !res) rc = jm_nomem("sfm");
    if (!rc) rc = image_paths(imgs, names, n, &paths);
    jm_localise_opts o;
    jm_localise_opts_init(&o);
    o.plane_px = ctx->cfg.plane.inlier_threshold * scale;
    o.threads = jm_threads(ctx->cfg.run.threads);
    const double t0 = jm_now();
    if (!rc) rc = jm_localise(m, &pl, names, paths, n, &o, res);
    json_object_set_new(sum, "localise_seconds", json_real(jm_now() - t0));
    size_t posed = 0, tried = 0, warned = 0;
    json_t *bad = json_array();
    double *inl = malloc(n * sizeof *inl);
    for (size_t i = 0; i < n && !rc; i++) {
        if (res[i].key) continue;
        tried++;
        if (res[i].posed) {
            if (inl) inl[posed] = res[i].inliers;
            posed++;
            continue;
        }
        json_t *b = json_object();
        json_object_set_new(b, "name", json_string(names[i]));
        json_object_set_new(b, "reason", json_string(res[i].why));
        json_array_append_new(bad, b);
        if (warned++ < 10) jm_warn("sfm: %s not localised: %s; its masks hold its detected highlights only", names[i], res[i].why);
    }
    if (warned > 10) jm_warn("sfm: %zu more frames not localised (all in sfm/summary.json)", warned - 10);
    if (!rc) jm_info("sfm: %zu of %zu other frames localised against the keyframes (median %.0f PnP inliers)", posed, tried,
                     inl && posed ? jm_median(inl, posed) : 0.0);
    json_object_set_new(sum, "localised", json_integer((json_int_t)posed));
    json_object_set_new(sum, "unlocalised", bad);
    free(inl);
    free(res);
    jm_free_list(paths, n);
    return rc;
}

/* The view check of model m (jm_view_check_run against the plane of its points), recorded in
 * sum's "view_check" with the matching that built the model; *passed = 0 when a pair of images
 * lines up better away from where the model's poses put it. A model without a plane to check
 * against passes here: the plane stage names that failure. */
static int view_check(const jm_ctx *ctx, const jm_colmap_model *m, const char *imgs, const char *matching, json_t *sum, jm_view_check *vc,
                      int *passed)
{
    jm_plane pl;
    double scale;
    *passed = 1;
    memset(vc, 0, sizeof *vc);
    if (jm_model_plane(ctx, m, "sfm", &pl, &scale)) {
        jm_clear_error();
        json_object_set_new(sum, "view_check", json_null());
        return JM_OK;
    }
    int rc = jm_view_check_run(m, &pl, imgs, vc);
    if (rc) return rc;
    *passed = vc->disagree == 0;
    json_t *o = json_object(), *w = json_object();
    json_object_set_new(o, "pairs", json_integer((json_int_t)vc->pairs));
    json_object_set_new(o, "disagree", json_integer((json_int_t)vc->disagree));
    json_object_set_new(o, "sigma_px", json_real(vc->sigma_px));
    json_object_set_new(o, "better_than", json_real(JM_VIEW_BETTER));
    json_object_set_new(o, "passed", json_boolean(*passed));
    json_object_set_new(o, "matching", json_string(matching));
    if (vc->pairs) {
        json_object_set_new(w, "a", json_string(vc->worst.a));
        json_object_set_new(w, "b", json_string(vc->worst.b));
        json_object_set_new(w, "offset_px", jm_json_darray(vc->worst.offset_px, 2));
        json_object_set_new(w, "mad", json_real(vc->worst.mad));
        json_object_set_new(w, "mad_model", json_real(vc->worst.mad0));
    }
    json_object_set_new(o, "worst", vc->pairs ? w : json_null());
    if (!vc->pairs) json_decref(w);
    json_object_set_new(sum, "view_check", o);
    jm_info("sfm: view check: %zu of %zu image pairs line up better away from the model's poses (blur %.0f px; the worst: %s and %s, "
            "%.0f px off, median difference %.2f against %.2f)",
            vc->disagree, vc->pairs, vc->sigma_px, vc->worst.a, vc->worst.b, hypot(vc->worst.offset_px[0], vc->worst.offset_px[1]), vc->worst.mad,
            vc->worst.mad0);
    return JM_OK;
}

/* The failure of a model that does not pass the view check: exit 4 and one line of its numbers. */
static int view_check_failed(const char *what, const jm_view_check *vc, const char *tried)
{
    return jm_fail(JM_ERR_COLMAP,
                   "%s: the reconstruction fails its view check: in %zu of %zu image pairs the plane lines up better away from where the "
                   "poses put it (%s and %s: %.0f px off, median difference %.2f against %.2f at the poses): the poses are wrong (a periodic "
                   "texture's matches slipped by a period?)%s",
                   what, vc->disagree, vc->pairs, vc->worst.a, vc->worst.b, hypot(vc->worst.offset_px[0], vc->worst.offset_px[1]), vc->worst.mad,
                   vc->worst.mad0, tried);
}

/* Whether model m registers at least sfm.min_registered_share of the nk keyframes kn; their count
 * into *reg. */
static int enough_registered(const jm_config *c, const jm_colmap_model *m, char **kn, size_t nk, size_t *reg)
{
    *reg = 0;
    for (size_t i = 0; i < nk; i++) *reg += jm_colmap_image_by_name(m, kn[i]) != NULL;
    return (double)*reg >= c->sfm.min_registered_share * (double)nk;
}

static int too_few_registered(const char *what, const jm_config *c, size_t reg, size_t nk, const char *log, const char *tried)
{
    return jm_fail(JM_ERR_COLMAP,
                   "%s: the reconstruction fails its check: it registers %zu of %zu keyframes (sfm.min_registered_share = %.0f%%): too few "
                   "features match across the frames (a dark or plain surface? see %s)%s",
                   what, reg, nk, 100 * c->sfm.min_registered_share, log, tried);
}

/* COLMAP on the keyframes (keys[i]; the others localised afterwards) into *m. A model that fails
 * its check is named by kept, where its database is kept (sfm/ is removed with the stage). */
static int reconstruct(jm_ctx *ctx, char **names, size_t n, const unsigned char *keys, const char *sfm, const char *imgs, const char *log,
                       const char *kept, json_t *sum, jm_colmap_model *m)
{
    const jm_config *c = &ctx->cfg;
    char db[4200], models[4200], matches[4200], list[4200];
    memset(m, 0, sizeof *m);
    char **kn = calloc(n ? n : 1, sizeof *kn);
    size_t nk = 0;
    int rc = kn ? JM_OK : jm_nomem("sfm");
    for (size_t i = 0; i < n && !rc; i++)
        if (keys[i]) kn[nk++] = names[i];
    FILE *fl = NULL; /* COLMAP's image list when some frames are not keyframes */
    if (!rc && nk < n && !(rc = jm_path_fmt(list, sizeof list, "%s/keyframes.txt", sfm)) && !(fl = fopen(list, "w")))
        rc = jm_fail(JM_ERR_IO, "%s: cannot write", list);
    for (size_t i = 0; fl && i < nk; i++) fprintf(fl, "%s\n", kn[i]);
    if (fl && fclose(fl) && !rc) rc = jm_fail(JM_ERR_IO, "%s: cannot write", list);
    /* auto: video frames are ordered (sequential); small unordered sets are matched exhaustively */
    int exhaustive = !strcmp(c->sfm.matcher, "exhaustive") ||
                     (!strcmp(c->sfm.matcher, "auto") && !ctx->input_is_video && nk <= (size_t)c->sfm.exhaustive_max);
    guide_t g = {0};
    int use = 0;
    double rerun_focal = 0;
    if (!rc && !(rc = jm_path_fmt(db, sizeof db, "%s/database.db", sfm)) && !(rc = jm_path_fmt(models, sizeof models, "%s/models", sfm)) &&
        !(rc = jm_path_fmt(matches, sizeof matches, "%s/guided_matches.txt", sfm)))
        rc = track_frames(ctx, kn, nk, imgs, &g, &use, sum);
    int w = 0, h = 0;
    char first[4400];
    if (!rc && nk && !(rc = jm_path_join(first, sizeof first, imgs, kn[0]))) rc = jm_image_size(first, &w, &h);
    if (!rc) {
        jm_colmap_job job = {db, imgs, models, log,
                             c->sfm.camera_model, c->sfm.camera_params, 0, exhaustive, c->sfm.overlap,
                             c->sfm.max_features, c->sfm.max_image_size, c->run.threads, c->sfm.single_thread, c->run.seed, 3,
                             use ? guided : NULL, &g, matches, nk < n ? list : NULL, sift_no_upsampling(c, w, h)};
        rc = jm_colmap_reconstruct(&job, m);
        char fixed[256];
        if (!rc && !c->sfm.camera_params[0]) rc = focal_recheck(ctx, &job, m, fixed, sizeof fixed, &rerun_focal);
        /* the model is checked by what did not build it, and must hold most keyframes; a guided
         * model that fails gets COLMAP's own matching */
        jm_view_check vc;
        int passed = 1, enough = 1;
        size_t reg = 0, reg_guided = 0;
        if (!rc) rc = view_check(ctx, m, imgs, use ? "guided" : "colmap", sum, &vc, &passed);
        if (!rc && passed) enough = enough_registered(c, m, kn, nk, &reg);
        if (!rc && (!passed || !enough) && use && !strcmp(c->sfm.features, "auto")) {
            jm_view_check vg = vc;
            char tried[256];
            if (!passed)
                jm_warn("sfm: the model matched guided by the tracked plane fails the view check (%zu of %zu pairs): COLMAP's own matching instead",
                        vc.disagree, vc.pairs);
            else
                jm_warn("sfm: the model matched guided by the tracked plane registers %zu of %zu keyframes: COLMAP's own matching instead", reg, nk);
            reg_guided = reg;
            jm_colmap_free(m);
            unlink(matches);
            job.match = NULL, job.camera_params = c->sfm.camera_params, job.refine_distortion = 0;
            rerun_focal = 0;
            rc = jm_colmap_reconstruct(&job, m);
            if (!rc && !c->sfm.camera_params[0]) rc = focal_recheck(ctx, &job, m, fixed, sizeof fixed, &rerun_focal);
            int passed_guided = passed;
            if (!rc) rc = view_check(ctx, m, imgs, "colmap", sum, &vc, &passed);
            if (!rc && passed) enough = enough_registered(c, m, kn, nk, &reg);
            if (!rc && !passed) rc = view_check_failed(kept, passed_guided ? &vc : &vg, passed_guided ? "" : "; COLMAP's own matching fails it too");
            else if (!rc && !enough) {
                snprintf(tried, sizeof tried, "; matched guided by the tracked plane, %zu", reg_guided);
                rc = too_few_registered(kept, c, reg, nk, log, tried);
            }
        } else if (!rc && !passed) {
            rc = view_check_failed(kept, &vc, "");
        } else if (!rc && !enough) {
            rc = too_few_registered(kept, c, reg, nk, log, "");
        }
    }
    jm_klt_free(&g.k);
    json_object_set_new(sum, "keyframes", json_integer((json_int_t)nk));
    json_object_set_new(sum, "focal_rerun_px", rerun_focal > 0 ? json_real(rerun_focal) : json_null());
    if (!rc && nk < n) rc = localise_rest(ctx, names, n, imgs, m, sum);
    if (rc) jm_colmap_free(m); /* a model that failed its check is no output */
    free(kn);
    return rc;
}

int jm_stage_sfm(jm_ctx *ctx)
{
    jm_frame_rec *fr;
    size_t n;
    int rc = jm_frames_file_load(ctx->ws, &fr, &n);
    if (rc) return rc;
    char **names = calloc(n ? n : 1, sizeof *names);
    unsigned char *keys = calloc(n ? n : 1, 1);
    if (!names || !keys) rc = jm_nomem("sfm");
    for (size_t i = 0; i < n && !rc; i++) names[i] = fr[i].name, keys[i] = (unsigned char)fr[i].key;
    char sfm[4096], sparse[4096], imgs[4096], log[4200], logs[4096], db[4200], kept[4200];
    jm_colmap_model m;
    json_t *sum = json_object();
    /* the log outlives a failed stage (whose outputs are removed): it is not in sfm/ */
    if (rc || (rc = jm_ws_path(sfm, sizeof sfm, ctx->ws, "sfm")) || (rc = jm_ws_path(sparse, sizeof sparse, ctx->ws, "sparse")) ||
        (rc = jm_ws_path(imgs, sizeof imgs, ctx->ws, "images")) || (rc = jm_ws_path(logs, sizeof logs, ctx->ws, "logs")) ||
        (rc = jm_path_fmt(log, sizeof log, "%s/colmap.log", logs)) || (rc = jm_path_fmt(db, sizeof db, "%s/database.db", sfm)) ||
        (rc = jm_path_fmt(kept, sizeof kept, "%s/database.db", logs)))
        goto out;
    if ((rc = jm_mkdir_p(sfm)) || (rc = jm_mkdir_p(sparse)) || (rc = jm_mkdir_p(logs))) goto out;
    unlink(log);
    unlink(kept);
    if (ctx->model_ws[0]) {
        if ((rc = register_frames(ctx, names, n, sfm, log, &m))) goto out;
    } else if (ctx->colmap_dir[0]) {
        if ((rc = read_import(ctx->colmap_dir, &m))) goto out;
        jm_info("sfm: imported %s (%zu images, %zu points)", ctx->colmap_dir, m.nimages, m.npoints);
        jm_view_check vc;
        int passed;
        if (!(rc = view_check(ctx, &m, imgs, "imported", sum, &vc, &passed)) && !passed) rc = view_check_failed(ctx->colmap_dir, &vc, "");
        if (rc) {
            jm_colmap_free(&m);
            goto out;
        }
    } else if ((rc = reconstruct(ctx, names, n, keys, sfm, imgs, log, kept, sum, &m))) {
        if (jm_is_file(db)) rename(db, kept); /* what the failed model was built from, for COLMAP's GUI */
        goto out;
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
    if (registered < n) jm_warn("sfm: %zu of %zu frames not registered; their masks hold their detected highlights only", n - registered, n);
    rc = jm_colmap_write_binary(sparse, &m);
    json_object_set_new(sum, "frames", json_integer((json_int_t)n));
    json_object_set_new(sum, "registered", json_integer((json_int_t)registered));
    json_object_set_new(sum, "points", json_integer((json_int_t)m.npoints));
    json_object_set_new(sum, "unregistered", missing);
    json_object_set_new(sum, "imported", json_string(ctx->colmap_dir));
    json_object_set_new(sum, "model", json_string(ctx->model_ws));
    if (!rc) rc = jm_sfm_summary_save(ctx->ws, sum);
    jm_info("sfm: %zu/%zu frames registered, %zu points", registered, n, m.npoints);
    jm_colmap_free(&m);
out:
    json_decref(sum);
    free(names);
    free(keys);
    jm_frames_file_free(fr, n);
    return rc;
}
