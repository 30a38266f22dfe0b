/* Stage detect: the plane's diffuse map, then highlights per frame, in parallel. */
#include "../../core/numeric.h"
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../io/srgb.h"
#include "../../sfm/colmap_model.h"
#include "../../specular/detect.h"
#include "../../specular/diffuse.h"
#include "../workspace/diffuse_file.h"
#include "../workspace/scene.h"
#include "detect_views.h"
#include "stages.h"
#include "../../core/log.h"
#include "../workspace/detections_file.h"
#include "../workspace/lights_file.h"
#include "../../core/status.h"
#include "../run/parallel.h"
#include "../run/runner.h"
#include "../workspace/workspace.h"
#include "../workspace/frames_file.h"
#include "../workspace/guard.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* Detects in every named image of `dir`, writing masks into `maskdir`. texts[i] is the frame's
 * detections as jm_json_dump's text (a long video's trees would grow the memory by ~20 KB a
 * frame), NULL where nothing was done, and counts[i] its highlights; the first error (in frame
 * order) is returned. */
typedef struct {
    char **names;
    const char *dir, *maskdir;
    const jm_camera *cam;
    const jm_detect_opts *o;
    int max_dim;
    char **texts;
    int *counts;
    jm_diffuse_map *map;       /* NULL: each frame's own diffuse level; frame i writes only its gain */
    const float *undist;       /* with map: the camera's undistortion table (NULL: pinhole) */
    const jm_scene *scene;     /* with map: the frames' homographies (frame i = scene frame i) */
    const size_t *which;       /* job k is frame which[k] (NULL: frame k) */
    double **obs;              /* not NULL: each frame's fitted highlights, then its sharp-edged blobs
                                  rejected (jm_detection.sharp), JM_OBS_DOUBLES each */
    int *nobs;
    double *const *keep;       /* not NULL: each frame's sharp-edged blobs to keep (detect.keep_sharp) */
    const int *nkeep;
    double **regions;          /* not NULL: each frame's mask regions (jm_detection_regions), for the views to judge */
    int *nregions;
    double *const *drop;       /* not NULL: each frame's regions to clear (detect.drop_regions) */
    const int *ndrop;
} detect_job;

/* Frame i's gain against the map, from its image (H: plane -> its undistorted pixels; the
 * whiteness only where the gain reads it). */
static int view_gain(const detect_job *j, const jm_image *img, const double H[9], size_t i)
{
    jm_diffuse_view v = {NULL, {0}, img->data, img->stride};
    memcpy(v.H, H, sizeof v.H);
    return jm_diffuse_view_gain(j->map, &v, j->cam, img->width, img->height, &j->map->gain[i], &j->map->gain_spread[i]);
}

/* Image i: its mask into maskdir, its detections (as text) into texts[i] and their count into counts[i]. */
static int detect_one(void *user, size_t k)
{
    const detect_job *j = user;
    const size_t i = j->which ? j->which[k] : k;
    jm_detect_opts o = *j->o;
    if (j->keep) o.keep_sharp = j->keep[i], o.nkeep_sharp = j->nkeep[i];
    if (j->drop) o.drop_regions = j->drop[i], o.ndrop_regions = j->ndrop[i];
    char path[4096], mpath[4096];
    jm_image img;
    jm_detection d;
    int rc = jm_path_join(path, sizeof path, j->dir, j->names[i]);
    if (!rc) rc = jm_image_read(path, 3, j->max_dim, &img);
    if (rc) return rc;
    float *diffuse = NULL;
    const jm_frame *f = j->map ? &j->scene->frames[i] : NULL;
    if (f && f->registered && img.width == j->scene->width && img.height == j->scene->height) {
        double H[9];
        if (!(diffuse = malloc(sizeof *diffuse * (size_t)img.width * img.height))) {
            jm_image_free(&img);
            return jm_nomem("detect");
        }
        jm_plane_homography(&j->scene->plane, j->scene->K, f->R, f->t, H);
        if (isnan(j->map->gain[i])) rc = view_gain(j, &img, H, i); /* not one of the map's views */
        if (!rc) jm_diffuse_render(j->map, H, j->map->gain[i], j->undist, img.width, img.height, diffuse);
    }
    if (rc) {
        free(diffuse), jm_image_free(&img);
        return rc;
    }
    double gain = j->map ? jm_diffuse_exposure(j->map, i, j->o->map_exposure_spread) : 1;
    rc = jm_detect_frame_diffuse(&img, j->cam, &o, diffuse, gain, &d);
    free(diffuse);
    jm_image_free(&img);
    if (rc) return rc;
    jm_image m = {d.width, d.height, 1, (size_t)d.width, d.mask};
    rc = jm_ws_stem_path(mpath, sizeof mpath, j->maskdir, j->names[i], ".png");
    if (!rc) rc = jm_image_write(mpath, &m);
    json_t *res = jm_detection_to_json(j->names[i], &d);
    if (res && j->map) { /* the frame's gain against the map, and the part of it read as exposure */
        json_object_set_new(res, "map_gain", isfinite(j->map->gain[i]) ? json_real(j->map->gain[i]) : json_null());
        json_object_set_new(res, "exposure", json_real(gain));
    }
    free(j->texts[i]);
    j->texts[i] = res ? jm_json_dump(res) : NULL;
    j->counts[i] = d.nblobs;
    json_decref(res);
    if (!rc && !j->texts[i]) rc = jm_nomem("detect");
    if (!rc && j->regions && d.nblobs && f && f->registered) rc = jm_detection_regions(&d, j->cam, &j->regions[i], &j->nregions[i]);
    if (!rc && j->obs && d.nblobs + d.nsharp) { /* its fitted highlights and sharp-edged blobs, for the views to judge */
        int m = 0;
        double *g = malloc(sizeof *g * JM_OBS_DOUBLES * (size_t)(d.nblobs + d.nsharp));
        if (!g) rc = jm_nomem("detect");
        for (int k = 0; g && k < d.nblobs; k++) {
            const jm_blob *b = &d.blobs[k];
            if (!b->fit_ok) continue;
            const double o[JM_OBS_DOUBLES] = {b->cx, b->cy, b->ellipse.cx, b->ellipse.cy, b->ellipse.a, 0};
            memcpy(g + JM_OBS_DOUBLES * m++, o, sizeof o);
        }
        for (int k = 0; g && k < d.nsharp; k++, m++) memcpy(g + JM_OBS_DOUBLES * m, d.sharp + 5 * k, 5 * sizeof *g), g[JM_OBS_DOUBLES * m + 5] = 1;
        j->obs[i] = g, j->nobs[i] = m;
    }
    jm_detection_free(&d);
    return rc;
}

static int detect_all(char **names, size_t n, const char *dir, const char *maskdir, const jm_camera *cam, const jm_detect_opts *o,
                      int max_dim, int threads, jm_diffuse_map *map, const jm_scene *scene, char **texts, int *counts, const jm_ctx *ctx)
{
    float *undist = NULL;
    int rc = map ? jm_camera_undistort_table(cam, (int)scene->width, (int)scene->height, &undist) : JM_OK;
    detect_job job = {names, dir, maskdir, cam, o, max_dim, texts, counts, map, undist, scene, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL};
    /* with the scene, the views judge: the sharp-edged blobs kept aside (detect_views.h) */
    const int views = ctx && scene && scene->n == n && scene->frames;
    const size_t N = n ? n : 1;
    double **obs = views ? calloc(N, sizeof *obs) : NULL, **keep = views ? calloc(N, sizeof *keep) : NULL, **drop = views ? calloc(N, sizeof *drop) : NULL;
    int *nobs = views ? calloc(N, sizeof *nobs) : NULL, *nkeep = views ? calloc(N, sizeof *nkeep) : NULL, *ndrop = views ? calloc(N, sizeof *ndrop) : NULL;
    double **reg = views ? calloc(N, sizeof *reg) : NULL;
    int *nreg = views ? calloc(N, sizeof *nreg) : NULL;
    size_t *which = views ? malloc(sizeof *which * N) : NULL, again = 0;
    if (!rc && views && (!obs || !keep || !drop || !reg || !nobs || !nkeep || !ndrop || !nreg || !which)) rc = jm_nomem("detect");
    job.obs = obs, job.nobs = nobs, job.regions = reg, job.nregions = nreg;
    if (!rc) rc = jm_parallel_frames("detect", n, threads, detect_one, &job);
    if (!rc && views) again = jm_views_sharp_highlights(ctx, scene, obs, nobs, keep, nkeep), rc = jm_views_lit_surfaces(ctx, scene, reg, nreg, drop, ndrop, &again);
    if (!rc && again) { /* those frames again, keeping and dropping them */
        size_t k = 0;
        for (size_t i = 0; i < n; i++)
            if (nkeep[i] || ndrop[i]) which[k++] = i;
        job.which = which, job.keep = keep, job.nkeep = nkeep, job.drop = drop, job.ndrop = ndrop, job.obs = NULL, job.regions = NULL;
        rc = jm_parallel_frames("detect", k, threads, detect_one, &job);
    }
    for (size_t i = 0; views && i < n; i++) free(obs ? obs[i] : NULL), free(keep ? keep[i] : NULL), free(drop ? drop[i] : NULL), free(reg ? reg[i] : NULL);
    free(obs), free(keep), free(drop), free(reg), free(nobs), free(nkeep), free(ndrop), free(nreg), free(which);
    free(undist);
    return rc;
}

/* The plane's diffuse map from the registered frames (at most detect.map_max_views of them), or
 * *ok = 0 when there is no plane or too few registered frames to build one. */
static int build_map(jm_ctx *ctx, const jm_scene *s, char **names, const char *imgs, jm_diffuse_map *m, int *ok)
{
    *ok = 0;
    size_t nreg = 0;
    for (size_t i = 0; i < s->n; i++) nreg += s->frames[i].registered;
    if (nreg < (size_t)ctx->cfg.detect.map_min_views) {
        jm_warn("detect: %zu registered frames, fewer than detect.map_min_views = %d: no diffuse map; each frame's own level is used", nreg,
                ctx->cfg.detect.map_min_views);
        return JM_OK;
    }
    const int W = s->width, H = s->height;
    /* at most map_max_views registered frames, evenly spread: memory does not grow with the video */
    const size_t nv = nreg < (size_t)ctx->cfg.detect.map_max_views ? nreg : (size_t)ctx->cfg.detect.map_max_views;
    size_t *of = calloc(nv, sizeof *of);
    jm_diffuse_view *v = calloc(nv, sizeof *v);
    unsigned char *whites = calloc(nv, (size_t)W * H);
    int rc = of && v && whites ? JM_OK : jm_nomem("detect");
    for (size_t i = 0, r = 0, k = 0; i < s->n && k < nv; i++)
        if (s->frames[i].registered && r++ * nv / nreg == k) of[k++] = i;
    for (size_t k = 0; k < nv && !rc; k++) {
        const size_t i = of[k];
        v[k].white = whites + k * (size_t)W * H;
        char path[4096];
        jm_image im;
        if ((rc = jm_path_join(path, sizeof path, imgs, names[i])) || (rc = jm_image_read(path, 3, ctx->cfg.frames.max_dim, &im))) break;
        if (im.width != W || im.height != H) rc = jm_fail(JM_ERR_INPUT, "%s: frame %zu: %dx%d, the camera %dx%d", path, i + 1, im.width, im.height, W, H);
        else jm_whiteness(&im, whites + k * (size_t)W * H);
        jm_image_free(&im);
        jm_plane_homography(&s->plane, s->K, s->frames[i].R, s->frames[i].t, v[k].H);
    }
    if (!rc) rc = jm_diffuse_build(v, nv, &s->cam, W, H, ctx->cfg.detect.map_percentile, 1u << 20, m);
    free(v), free(whites);
    /* gains per frame of the scene: the views' own; NAN for the others until detect_one measures them */
    double *g = rc ? NULL : malloc(s->n * sizeof *g), *gs = rc ? NULL : malloc(s->n * sizeof *gs);
    if (!rc && (!g || !gs)) rc = jm_nomem("detect");
    for (size_t i = 0; i < s->n && !rc; i++) g[i] = gs[i] = NAN;
    for (size_t k = 0; k < nv && !rc; k++) g[of[k]] = m->gain[k], gs[of[k]] = m->gain_spread[k];
    if (!rc) free(m->gain), free(m->gain_spread), m->gain = g, m->gain_spread = gs, m->nframes = s->n;
    else free(g), free(gs);
    free(of);
    if (!rc) rc = jm_diffuse_gate(m, ctx->cfg.detect.map_min_views, ctx->cfg.detect.map_max_spread);
    if (rc) {
        jm_diffuse_free(m);
        return rc;
    }
    size_t seen = 0, nc = (size_t)m->w * m->h;
    for (size_t c = 0; c < nc; c++) seen += m->count[c] >= (unsigned)ctx->cfg.detect.map_min_views;
    jm_info("detect: diffuse map %d x %d cells of %.3g, %.0f%% seen by at least %d views", m->w, m->h, m->cell, 100.0 * (double)seen / (double)nc,
            ctx->cfg.detect.map_min_views);
    rc = jm_diffuse_file_save_preview(ctx->ws, m, ctx->cfg.detect.map_min_views);
    if (rc) jm_diffuse_free(m);
    else *ok = 1;
    return rc;
}

int jm_stage_detect(jm_ctx *ctx)
{
    char **names;
    size_t n;
    int rc = jm_frames_file_names(ctx->ws, &names, &n);
    if (rc) return rc;
    char imgs[4096], maskdir[4096], sparse[4096];
    jm_ws_path(imgs, sizeof imgs, ctx->ws, "images");
    jm_ws_path(maskdir, sizeof maskdir, ctx->ws, "detect");
    jm_ws_path(sparse, sizeof sparse, ctx->ws, "sparse");
    jm_colmap_model m;
    if ((rc = jm_colmap_read_poses(sparse, &m))) {
        jm_free_list(names, n);
        return rc;
    }
    jm_camera cam0 = m.ncameras ? m.cameras[0] : (jm_camera){0}; /* one shared camera; the rest is not kept */
    const jm_camera *cam = m.ncameras ? &cam0 : NULL;
    jm_colmap_free(&m);
    char **texts = calloc(n ? n : 1, sizeof *texts);
    int *counts = calloc(n ? n : 1, sizeof *counts);
    if (!texts || !counts) rc = jm_nomem("detect");
    jm_scene s = {0};
    jm_diffuse_map map = {0};
    int have_map = 0;
    if (!rc && ctx->cfg.detect.diffuse_map && !(rc = jm_scene_load(ctx->ws, 0, &s))) {
        if (s.n != n) rc = jm_fail(JM_ERR_INPUT, "%s: %zu frames, the scene %zu", ctx->ws, n, s.n);
        else {
            const double t0 = jm_now();
            rc = build_map(ctx, &s, names, imgs, &map, &have_map);
            jm_runner_note("map_seconds", jm_now() - t0); /* once per capture: bench_video's frames do not pay it */
        }
    }
    if (!rc) rc = jm_mkdir_p(maskdir);
    /* an HDR video's frames hold its radiance times their exposure */
    jm_detect_opts o = ctx->cfg.detect;
    jm_detect_opts_expose(&o, jm_frames_file_exposure(ctx->ws));
    if (!rc)
        rc = detect_all(names, n, imgs, maskdir, cam, &o, ctx->cfg.frames.max_dim, ctx->cfg.run.threads, have_map ? &map : NULL,
                        have_map ? &s : NULL, texts, counts, ctx);
    if (!rc && have_map) rc = jm_diffuse_file_save(ctx->ws, &map, &s); /* with every frame's gain */
    jm_diffuse_free(&map);
    jm_scene_free(&s);
    size_t nblobs = 0, empty = 0, k = 0;
    for (size_t i = 0; texts && counts && i < n; i++) {
        if (!texts[i]) continue;
        nblobs += (size_t)counts[i], empty += counts[i] == 0;
        texts[k++] = texts[i];
    }
    if (!rc) rc = jm_detections_file_save(ctx->ws, texts, k);
    if (texts) jm_free_list(texts, k);
    free(counts);
    if (!rc) {
        jm_info("detect: %zu highlights in %zu frames", nblobs, n);
        if (nblobs == 0) jm_warn("detect: no highlight detected in any frame; masks will be empty");
        else if (empty) jm_info("detect: %zu frames without a highlight", empty);
    }
    jm_free_list(names, n);
    return rc;
}

int jm_detect_images(char **names, size_t n, const char *dir, const char *maskdir, const jm_config *cfg, char **texts, int *counts)
{
    return detect_all(names, n, dir, maskdir, NULL, &cfg->detect, cfg->frames.max_dim, 1, NULL, NULL, texts, counts, NULL);
}
