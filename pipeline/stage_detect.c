/* Stage detect, and `jolimas detect IMAGE...`: highlights per frame, in parallel. */
#include "../io/cv.h"
#include "../io/fs.h"
#include "../io/json.h"
#include "../io/srgb.h"
#include "../sfm/colmap_model.h"
#include "../specular/detect.h"
#include "../specular/diffuse.h"
#include "diffusefile.h"
#include "scene.h"
#include "context.h"
#include "../core/log.h"
#include "stage_detect.h"
#include "../core/status.h"
#include "parallel.h"
#include "workspace.h"
#include "wsguard.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

json_t *jm_detection_to_json(const char *name, const jm_detection *d)
{
    json_t *f = json_object(), *bl = json_array();
    json_object_set_new(f, "name", json_string(name));
    json_object_set_new(f, "threshold", json_real(d->threshold));
    json_object_set_new(f, "diffuse_whiteness", json_real(d->diffuse_w));
    json_object_set_new(f, "rejected", json_integer(d->rejected));
    for (int i = 0; i < d->nblobs; i++) {
        const jm_blob *b = &d->blobs[i];
        json_t *o = json_object();
        double c[2] = {b->cx, b->cy}, bbox[4] = {b->x0, b->y0, b->w, b->h}, Cs[9];
        double e[5] = {b->ellipse.cx, b->ellipse.cy, b->ellipse.a, b->ellipse.b, b->ellipse.theta};
        json_object_set_new(o, "centroid", jm_json_darray(c, 2));
        json_object_set_new(o, "area", json_integer(b->area));
        json_object_set_new(o, "bbox", jm_json_darray(bbox, 4));
        json_object_set_new(o, "fit_ok", json_boolean(b->fit_ok));
        json_object_set_new(o, "fit_iou", json_real(b->fit_iou));
        json_object_set_new(o, "border", json_boolean(b->border));
        json_object_set_new(o, "cut", json_boolean(b->cut));
        json_object_set_new(o, "free_frac", json_real(b->free_frac));
        json_object_set_new(o, "clip_frac", json_real(b->clip_frac));
        if (b->fit_ok) {
            jm_ellipse_to_dual(&b->ellipse, Cs);
            json_object_set_new(o, "ellipse", jm_json_darray(e, 5));
            json_object_set_new(o, "dual_conic", jm_json_darray(Cs, 9));
        }
        json_object_set_new(o, "mean_v", json_real(b->mean_v));
        json_object_set_new(o, "max_v", json_real(b->max_v));
        json_object_set_new(o, "saturated_frac", json_real(b->saturated_frac));
        json_object_set_new(o, "edge_drop", json_real(b->edge_drop));
        json_object_set_new(o, "samples", jm_json_darray(b->samples, 2 * b->nsamples));
        json_array_append_new(bl, o);
    }
    json_object_set_new(f, "blobs", bl);
    return f;
}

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

/* Image i: its mask into maskdir, its detections into results[i]. */
static int detect_one(void *user, size_t i)
{
    const detect_job *j = user;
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
    rc = jm_detect_frame_diffuse(&img, j->cam, j->o, diffuse, gain, &d);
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
    j->texts[i] = res ? jm_json_dump(res) : NULL;
    j->counts[i] = d.nblobs;
    json_decref(res);
    if (!rc && !j->texts[i]) rc = jm_nomem("detect");
    jm_detection_free(&d);
    return rc;
}

static int detect_all(char **names, size_t n, const char *dir, const char *maskdir, const jm_camera *cam, const jm_detect_opts *o,
                      int max_dim, int threads, jm_diffuse_map *map, const jm_scene *scene, char **texts, int *counts)
{
    float *undist = NULL;
    int rc = map ? jm_camera_undistort_table(cam, (int)scene->width, (int)scene->height, &undist) : JM_OK;
    detect_job job = {names, dir, maskdir, cam, o, max_dim, texts, counts, map, undist, scene};
    if (!rc) rc = jm_parallel_frames("detect", n, threads, detect_one, &job);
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
    char path[4096];
    /* a preview for the report: sRGB, black where fewer than map_min_views views see the plane */
    jm_image pv;
    if (!(rc = jm_image_alloc(&pv, m->w, m->h, 1))) {
        for (int b = 0; b < m->h; b++)
            for (int a = 0; a < m->w; a++) {
                size_t c = (size_t)b * m->w + a;
                pv.data[(size_t)b * pv.stride + a] =
                    m->count[c] >= (unsigned)ctx->cfg.detect.map_min_views ? (unsigned char)(jm_linear_to_srgb(m->lin[c]) + 0.5) : 0;
            }
        jm_ws_path(path, sizeof path, ctx->ws, "plane_diffuse.png");
        rc = jm_image_write(path, &pv);
        jm_image_free(&pv);
    }
    if (rc) jm_diffuse_free(m);
    else *ok = 1;
    return rc;
}

int jm_stage_detect(jm_ctx *ctx)
{
    char **names;
    size_t n;
    int rc = jm_ws_frames(ctx->ws, &names, &n);
    if (rc) return rc;
    char imgs[4096], maskdir[4096], sparse[4096], out[4096];
    jm_ws_path(imgs, sizeof imgs, ctx->ws, "images");
    jm_ws_path(maskdir, sizeof maskdir, ctx->ws, "detect");
    jm_ws_path(sparse, sizeof sparse, ctx->ws, "sparse");
    jm_ws_path(out, sizeof out, ctx->ws, "detections.json");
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
                        &s, texts, counts);
    if (!rc && have_map) { /* with every frame's gain */
        char path[4096];
        jm_ws_path(path, sizeof path, ctx->ws, "plane_diffuse.exr");
        rc = jm_diffuse_file_save(path, &map, &s);
    }
    jm_diffuse_free(&map);
    jm_scene_free(&s);
    size_t nblobs = 0, empty = 0, k = 0;
    for (size_t i = 0; texts && counts && i < n; i++) {
        if (!texts[i]) continue;
        nblobs += (size_t)counts[i], empty += counts[i] == 0;
        texts[k++] = texts[i];
    }
    if (!rc) rc = jm_json_save_items(out, "frames", texts, k);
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

static int cmp_cstr(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* The files `jolimas detect` writes into its folder (sorted, NULL-terminated, caller frees with
 * jm_free_list(v, 2 n + 1)); two images that would write the same file are refused. */
static int detect_outputs(int nimages, char **images, char ***out)
{
    size_t n = 2 * (size_t)nimages + 1;
    char **v = calloc(n + 1, sizeof *v);
    if (!v) return jm_nomem(NULL);
    int rc = JM_OK;
    for (int i = 0; i < nimages && !rc; i++) {
        char stem[1024], name[1100];
        jm_path_stem(stem, sizeof stem, images[i]);
        snprintf(name, sizeof name, "%s.png", stem);
        if (!(v[2 * i] = strdup(name))) rc = JM_ERR_NOMEM;
        snprintf(name, sizeof name, "%s_overlay.jpg", stem);
        if (!(v[2 * i + 1] = strdup(name))) rc = JM_ERR_NOMEM;
    }
    if (!rc && !(v[n - 1] = strdup("detections.json"))) rc = JM_ERR_NOMEM;
    if (rc) {
        jm_free_list(v, n);
        return jm_fail(rc, "out of memory");
    }
    qsort(v, n, sizeof *v, cmp_cstr);
    for (size_t i = 1; i < n; i++)
        if (!strcmp(v[i - 1], v[i])) {
            char dup[1100];
            snprintf(dup, sizeof dup, "%s", v[i]);
            jm_free_list(v, n);
            return jm_fail(JM_ERR_USAGE, "detect: two images would both write %s (same name in different folders)", dup);
        }
    *out = v;
    return JM_OK;
}

static int detect_images(int nimages, char **images, const char *outdir, const jm_config *cfg);

int jm_cmd_detect(int nimages, char **images, const char *outdir, const jm_config *cfg)
{
    char root[4096], real[4096];
    int rc = jm_path_resolve(outdir, root, sizeof root);
    for (int i = 0; i < nimages && !rc; i++) {
        if (!realpath(images[i], real)) rc = jm_fail(JM_ERR_INPUT, "%s: cannot resolve path", images[i]);
        else if (jm_path_is_within(real, root))
            rc = jm_fail(JM_ERR_USAGE, "%s: lies in the output folder %s; give -o another folder", images[i], outdir);
    }
    char **planned = NULL;
    if (rc || (rc = detect_outputs(nimages, images, &planned))) return rc;
    size_t nplanned = 2 * (size_t)nimages + 1;
    jm_wsguard g;
    json_t *m = NULL, *none = json_array(), *paths;
    if (!(rc = jm_ws_open(&g, outdir, "detect", 0)) && !(rc = jm_ws_manifest_load(g.root, &m))) {
        const json_t *old = json_is_array(json_object_get(m, "paths")) ? json_object_get(m, "paths") : none;
        if (!(rc = jm_ws_check_owned(g.root, (const char *const *)planned, old)) && !(rc = jm_ws_remove_owned(g.root, old))) {
            rc = jm_ws_settle(g.root, (const char *const *)planned, detect_images(nimages, images, g.root, cfg), &paths);
            json_object_set_new(m, "command", json_string("detect"));
            json_object_set_new(m, "paths", paths);
            int save = jm_ws_manifest_save(g.root, m);
            if (!rc) rc = save;
        }
    }
    json_decref(none);
    json_decref(m);
    jm_ws_close(&g);
    jm_free_list(planned, nplanned);
    return rc;
}

static int detect_images(int nimages, char **images, const char *outdir, const jm_config *cfg)
{
    int rc = JM_OK;
    json_t *frames = json_array();
    for (int i = 0; i < nimages && !rc; i++) {
        /* each image may come from its own folder */
        char dir[4096];
        snprintf(dir, sizeof dir, "%s", images[i]);
        char *slash = strrchr(dir, '/');
        char *base = (char *)jm_path_base(images[i]);
        if (slash) *slash = '\0';
        else snprintf(dir, sizeof dir, ".");
        char *text = NULL;
        int count;
        rc = detect_all(&base, 1, dir, outdir, NULL, &cfg->detect, cfg->frames.max_dim, 1, NULL, NULL, &text, &count);
        json_t *res = text ? json_loads(text, 0, NULL) : NULL;
        if (!rc && text && !res) rc = jm_nomem("detect");
        free(text);
        if (!rc && res) {
            jm_image img;
            if (!jm_image_read(images[i], 3, cfg->frames.max_dim, &img)) {
                json_t *bl = json_object_get(res, "blobs");
                for (size_t k = 0; k < json_array_size(bl); k++) {
                    double e[5];
                    json_t *b = json_array_get(bl, k);
                    if (!jm_json_get_darray(json_object_get(b, "ellipse"), e, 5))
                        jm_cv_draw_ellipse(&img, e[0], e[1], e[2], e[3], e[4], 0, 255, 0, 2);
                    else {
                        double bb[4];
                        jm_json_get_darray(json_object_get(b, "bbox"), bb, 4);
                        jm_cv_draw_ellipse(&img, bb[0] + bb[2] / 2, bb[1] + bb[3] / 2, bb[2] / 2, bb[3] / 2, 0, 255, 128, 0, 1);
                    }
                }
                char p[4096];
                rc = jm_ws_stem_path(p, sizeof p, outdir, images[i], "_overlay.jpg");
                if (!rc) rc = jm_image_write(p, &img);
                jm_image_free(&img);
            }
            json_array_append_new(frames, res);
        } else {
            json_decref(res);
        }
    }
    json_t *root = json_object();
    json_object_set_new(root, "frames", frames);
    char p[4200];
    if (!rc && !(rc = jm_path_join(p, sizeof p, outdir, "detections.json"))) rc = jm_json_save(root, p);
    json_decref(root);
    return rc;
}
