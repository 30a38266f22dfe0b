/* Stage detect: the plane's diffuse map, then highlights per frame, in parallel. */
#include "../../core/numeric.h"
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../io/srgb.h"
#include "../../sfm/colmap_model.h"
#include "../../specular/detect.h"
#include "../../specular/diffuse.h"
#include "../../specular/tracks.h"
#include "../workspace/diffuse_file.h"
#include "../workspace/scene.h"
#include "stages.h"
#include "../../core/log.h"
#include "../workspace/detections_file.h"
#include "../workspace/lights_file.h"
#include "../../core/status.h"
#include "../run/parallel.h"
#include "../workspace/workspace.h"
#include "../workspace/frames_file.h"
#include "../workspace/guard.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* A highlight or sharp-edged blob for mirrored_sharp: its centroid (x, y) in frame pixels,
 * undistorted (u, v), major semi-axis, and 1 when it is a sharp-edged blob the detector rejected. */
enum { OBS_DOUBLES = 6 };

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
                                  rejected (jm_detection.sharp), OBS_DOUBLES each */
    int *nobs;
    double *const *keep;       /* not NULL: each frame's sharp-edged blobs to keep (detect.keep_sharp) */
    const int *nkeep;
} detect_job;

/* Frame i's gain against the map, from its image (H: plane -> its undistorted pixels). */
static int view_gain(const detect_job *j, const jm_image *img, const double H[9], size_t i)
{
    unsigned char *white = malloc((size_t)img->width * img->height);
    if (!white) return jm_nomem("detect");
    jm_whiteness(img, white);
    jm_diffuse_view v = {white, {0}};
    memcpy(v.H, H, sizeof v.H);
    int rc = jm_diffuse_view_gain(j->map, &v, j->cam, img->width, img->height, &j->map->gain[i], &j->map->gain_spread[i]);
    free(white);
    return rc;
}

/* Image i: its mask into maskdir, its detections (as text) into texts[i] and their count into counts[i]. */
static int detect_one(void *user, size_t k)
{
    const detect_job *j = user;
    const size_t i = j->which ? j->which[k] : k;
    jm_detect_opts o = *j->o;
    if (j->keep) o.keep_sharp = j->keep[i], o.nkeep_sharp = j->nkeep[i];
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
    if (!rc && j->obs && d.nblobs + d.nsharp) { /* its fitted highlights and sharp-edged blobs, for the views to judge */
        int m = 0;
        double *g = malloc(sizeof *g * OBS_DOUBLES * (size_t)(d.nblobs + d.nsharp));
        if (!g) rc = jm_nomem("detect");
        for (int k = 0; g && k < d.nblobs; k++) {
            const jm_blob *b = &d.blobs[k];
            if (!b->fit_ok) continue;
            const double o[OBS_DOUBLES] = {b->cx, b->cy, b->ellipse.cx, b->ellipse.cy, b->ellipse.a, 0};
            memcpy(g + OBS_DOUBLES * m++, o, sizeof o);
        }
        for (int k = 0; g && k < d.nsharp; k++, m++) memcpy(g + OBS_DOUBLES * m, d.sharp + 5 * k, 5 * sizeof *g), g[OBS_DOUBLES * m + 5] = 1;
        j->obs[i] = g, j->nobs[i] = m;
    }
    jm_detection_free(&d);
    return rc;
}

/* The sharp-edged blobs (rejected as white objects) that are a light's highlight, by the views'
 * evidence. With the frames' fitted highlights (obs[i], nobs[i] per frame, OBS_DOUBLES each),
 * their mirrored rays are grouped into lights as the tracks stage groups highlights
 * (jm_tracks_find with its tolerance, views and spread; a light at least tracks.min_height above
 * the plane), and the sharp blobs' direct rays the same way into lit surfaces (a point on or
 * above the plane, within tracks.min_height: the top of a white box, whose mirrored rays meet
 * below the plane where its mirror image is, or a white patch on the plane). A sharp blob is kept
 * (keep[i], nkeep[i]: the centroids, in frame pixels) when its mirrored ray joins a light whose
 * point it images (vouched), and the light holds at least tracks.min_views such blobs over
 * tracks.min_spread_deg, as a track must: a sharp highlight (a panel on a glossy top, its edge as
 * sharp as a white box's). A light where a lit surface is (the glossy top's reflection of a white
 * box: the reflection's mirrored rays meet at the box's top) vouches for nothing. What each rule
 * stopped: without the surfaces, blobs of different white boxes met as "lights" 0.15-0.22 m above
 * a generator's plane; without the light's own blobs, a light of 5 fitted highlights 0.12 m above
 * a Blender capture's plane caught 2 box tops; without their spread, a white patch in a tube's
 * glow, sharp in 3 frames over 8 degrees, joined a "light" 0.27 m above the plane. Returns how
 * many frames keep one. */
typedef struct {
    const jm_scene *s;
    int n, nl, ns;
    jm_ray *rays, *direct;      /* mirrored rays of every blob; direct rays of the sharp ones */
    const double **xy;          /* each ray's blob (OBS_DOUBLES) */
    int *assign, *surf, *of;    /* its light, the surface of its direct ray, that ray's index (-1: none) */
    jm_light_hyp *lights, *surfaces;
} sharp_views;

/* How far (pixels) X projects by camera P from the undistorted point (u, v); INFINITY behind it. */
static double reprojection(const double P[12], const double X[3], double u, double v)
{
    double x[3];
    for (int k = 0; k < 3; k++) x[k] = P[4 * k] * X[0] + P[4 * k + 1] * X[1] + P[4 * k + 2] * X[2] + P[4 * k + 3];
    return x[2] > 0 ? hypot(x[0] / x[2] - u, x[1] / x[2] - v) : INFINITY;
}

/* A fixed light's sharp highlight is the image of its mirror image up to perspective: its
 * centroid lies within this share of its major semi-axis of where the light's point is seen (0.7-3.7 %
 * in the median frame on four captures with sharp panels), while blobs of box faces turning from
 * view to view meet the tracks' ray tolerance loosely (40 % in the median on dev_checker_floor). */
#define SHARP_REPROJECTION 0.1

/* Whether ray r is a sharp blob that light l (its point X, refitted) vouches for: X seen there (by
 * the mirrored camera) lies within SHARP_REPROJECTION of the blob's major semi-axis of its centroid,
 * nearer it than the point of the lit surface its direct ray joins, if any, seen directly. */
static int vouched(const sharp_views *v, int r, int l, const double X[3])
{
    if (v->assign[r] != l || v->xy[r][5] == 0) return 0;
    const jm_frame *f = &v->s->frames[v->rays[r].frame];
    const double *g = v->xy[r], el = reprojection(f->Pm, X, g[2], g[3]);
    const int d = v->of[r], q = d >= 0 ? v->surf[d] : -1;
    return el <= SHARP_REPROJECTION * g[4] && (q < 0 || el < reprojection(f->P, v->surfaces[q].X, g[2], g[3]));
}

/* Light l's point from its rays whose blobs hold it (the point seen within their major semi-axis):
 * the RANSAC's least-squares point also takes the rays of blobs that only pass near it (a white box
 * beside a panel's highlight). Its own point when fewer than 2 do. */
static void refit_light(const sharp_views *v, int l, double X[3])
{
    memcpy(X, v->lights[l].X, 3 * sizeof *X);
    const jm_ray **in = malloc(sizeof *in * (size_t)(v->n ? v->n : 1));
    int m = 0;
    for (int r = 0; in && r < v->n; r++)
        if (v->assign[r] == l && reprojection(v->s->frames[v->rays[r].frame].Pm, v->lights[l].X, v->xy[r][2], v->xy[r][3]) <= v->xy[r][4]) in[m++] = &v->rays[r];
    double Y[3];
    if (m >= 2 && jm_rays_meet(in, m, Y) == JM_OK) memcpy(X, Y, sizeof Y);
    free(in);
}

static int above_plane(const double X[3], void *u)
{
    const double *hp = u; /* the plane n.X + d = 0 and the least height */
    return hp[0] * X[0] + hp[1] * X[1] + hp[2] * X[2] + hp[3] >= hp[4];
}

static size_t mirrored_sharp(const jm_ctx *ctx, const jm_scene *s, double *const *obs, const int *nobs, double **keep, int *nkeep)
{
    size_t total = 0, frames = 0, sharp = 0;
    for (size_t i = 0; i < s->n; i++)
        for (int k = 0; s->frames[i].registered && k < nobs[i]; k++) total++, sharp += obs[i][OBS_DOUBLES * k + 5] != 0;
    if (total < 3 || !sharp) return 0;
    sharp_views v = {s, 0, 0, 0, malloc(sizeof *v.rays * total), malloc(sizeof *v.direct * total), malloc(sizeof *v.xy * total),
                     malloc(sizeof *v.assign * total), malloc(sizeof *v.surf * total), malloc(sizeof *v.of * total), NULL, NULL};
    int nd = 0;
    if (!v.rays || !v.direct || !v.xy || !v.assign || !v.surf || !v.of) goto done;
    for (size_t i = 0; i < s->n; i++)
        for (int k = 0; s->frames[i].registered && k < nobs[i]; k++) {
            const double *g = obs[i] + OBS_DOUBLES * k;
            if (jm_ray_from_pixel(s->frames[i].Pm, g[2], g[3], &v.rays[v.n])) continue;
            v.rays[v.n].frame = (int)i, v.rays[v.n].det = k, v.xy[v.n] = g, v.of[v.n] = -1;
            if (g[5] != 0 && !jm_ray_from_pixel(s->frames[i].P, g[2], g[3], &v.direct[nd])) v.direct[nd].frame = (int)i, v.of[v.n] = nd++;
            v.n++;
        }
    const double light_h[5] = {s->plane.n[0], s->plane.n[1], s->plane.n[2], s->plane.d, ctx->cfg.tracks.min_height * s->scale};
    /* a surface is on or above the plane: a white patch on it meets it within the noise */
    const double surf_h[5] = {s->plane.n[0], s->plane.n[1], s->plane.n[2], s->plane.d, -ctx->cfg.tracks.min_height * s->scale};
    jm_tracks_opts o = {ctx->cfg.tracks.ray_tolerance * s->scale, ctx->cfg.tracks.min_views, ctx->cfg.tracks.min_spread_deg,
                        ctx->cfg.tracks.ransac_iterations, (unsigned long long)ctx->cfg.run.seed, JM_MAX_LIGHTS};
    if (jm_tracks_find(v.rays, v.n, &o, above_plane, (void *)light_h, v.assign, &v.lights, &v.nl) ||
        jm_tracks_find(v.direct, nd, &o, above_plane, (void *)surf_h, v.surf, &v.surfaces, &v.ns))
        goto done;
    for (int l = 0; l < v.nl; l++) {
        int nsh = 0, f0 = INT32_MAX, f1 = -1;
        double X[3];
        refit_light(&v, l, X);
        const double h = jm_plane_distance(&s->plane, v.lights[l].X);
        int q = 0; /* a "light" where a lit surface is, is that surface's reflection in the glossy top */
        while (q < v.ns && !(hypot(hypot(X[0] - v.surfaces[q].X[0], X[1] - v.surfaces[q].X[1]), X[2] - v.surfaces[q].X[2]) < o.tolerance)) q++;
        if (q < v.ns) {
            jm_debug("detect: a light %.2g above the plane is where a lit surface is (its reflection in the surface): its sharp-edged blobs rejected", h);
            continue;
        }
        double cmin = 1; /* the cosine of the widest angle between those blobs' rays */
        for (int r = 0; r < v.n; r++) {
            if (!vouched(&v, r, l, X)) continue;
            nsh++;
            for (int r2 = 0; r2 < r; r2++)
                if (vouched(&v, r2, l, X)) cmin = fmin(cmin, jm_vec3_dot(v.rays[r].dir, v.rays[r2].dir));
        }
        const double spread = acos(fmax(-1, fmin(1, cmin))) * 180 / M_PI;
        if (nsh < ctx->cfg.tracks.min_views || spread < ctx->cfg.tracks.min_spread_deg) {
            if (nsh) jm_debug("detect: %d sharp-edged blobs over %.1f deg join a light %.2g above the plane, too few to be its own: rejected", nsh, spread, h);
            continue;
        }
        for (int r = 0; r < v.n; r++) {
            const size_t i = (size_t)v.rays[r].frame;
            if (!vouched(&v, r, l, X) || (!keep[i] && !(keep[i] = malloc(sizeof **keep * 2 * (size_t)nobs[i])))) continue;
            frames += nkeep[i] == 0;
            keep[i][2 * nkeep[i]] = v.xy[r][0], keep[i][2 * nkeep[i] + 1] = v.xy[r][1], nkeep[i]++;
            f0 = (int)i < f0 ? (int)i : f0, f1 = (int)i > f1 ? (int)i : f1;
        }
        jm_info("detect: %d sharp-edged highlights of frames %d-%d are, with %d others, a light's (%.2g above the plane, its mirrored rays "
                "within %.2g RMS): kept",
                nsh, f0 + 1, f1 + 1, v.lights[l].nviews - nsh, h, v.lights[l].rms);
    }
done:
    free(v.rays), free(v.direct), free(v.xy), free(v.assign), free(v.surf), free(v.of), free(v.lights), free(v.surfaces);
    return frames;
}

static int detect_all(char **names, size_t n, const char *dir, const char *maskdir, const jm_camera *cam, const jm_detect_opts *o,
                      int max_dim, int threads, jm_diffuse_map *map, const jm_scene *scene, char **texts, int *counts, const jm_ctx *ctx)
{
    float *undist = NULL;
    int rc = map ? jm_camera_undistort_table(cam, (int)scene->width, (int)scene->height, &undist) : JM_OK;
    detect_job job = {names, dir, maskdir, cam, o, max_dim, texts, counts, map, undist, scene, NULL, NULL, NULL, NULL, NULL};
    /* with the scene: the sharp-edged blobs kept aside, for the views to judge (mirrored_sharp) */
    const int views = ctx && scene && scene->n == n && scene->frames;
    double **obs = views ? calloc(n ? n : 1, sizeof *obs) : NULL, **keep = views ? calloc(n ? n : 1, sizeof *keep) : NULL;
    int *nobs = views ? calloc(n ? n : 1, sizeof *nobs) : NULL, *nkeep = views ? calloc(n ? n : 1, sizeof *nkeep) : NULL;
    size_t *which = views ? malloc(sizeof *which * (n ? n : 1)) : NULL;
    if (!rc && views && (!obs || !keep || !nobs || !nkeep || !which)) rc = jm_nomem("detect");
    job.obs = obs, job.nobs = nobs;
    if (!rc) rc = jm_parallel_frames("detect", n, threads, detect_one, &job);
    if (!rc && views && mirrored_sharp(ctx, scene, obs, nobs, keep, nkeep)) { /* those frames again, keeping them */
        size_t k = 0;
        for (size_t i = 0; i < n; i++)
            if (nkeep[i]) which[k++] = i;
        job.which = which, job.keep = keep, job.nkeep = nkeep, job.obs = NULL;
        rc = jm_parallel_frames("detect", k, threads, detect_one, &job);
    }
    for (size_t i = 0; views && i < n; i++) free(obs ? obs[i] : NULL), free(keep ? keep[i] : NULL);
    free(obs), free(keep), free(nobs), free(nkeep), free(which);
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
        else rc = build_map(ctx, &s, names, imgs, &map, &have_map);
    }
    if (!rc) rc = jm_mkdir_p(maskdir);
    if (!rc)
        rc = detect_all(names, n, imgs, maskdir, cam, &ctx->cfg.detect, ctx->cfg.frames.max_dim, ctx->cfg.run.threads, have_map ? &map : NULL,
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
