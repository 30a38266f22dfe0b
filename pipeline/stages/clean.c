/* cleaned/<stem>.png: each predicted highlight filled from the other views that see the same plane
 * points without a highlight (plane homographies; the nearest camera first), and inpainted
 * where no view has them. */
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../sfm/plane.h"
#include "../../specular/conic.h"
#include "clean.h"
#include "stages.h"
#include "../../core/log.h"
#include "../workspace/scene.h"
#include "../../core/numeric.h"
#include "../../core/status.h"
#include "../../io/srgb.h"
#include "../workspace/diffuse_file.h"
#include "../workspace/workspace.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#define CACHE 16
#define CANDIDATES 8
#define GROW 3 /* px added around each predicted highlight */

typedef struct {
    long frame;
    jm_image img, mask, halo; /* the frame, its grown highlight mask, and the wider glow around it */
    unsigned long used;
} slot_t;

typedef struct {
    const jm_ctx *ctx;
    const jm_scene *s;
    const jm_diffuse_map *map; /* NULL: none */
    slot_t slot[CACHE];
    unsigned long clock;
} cache_t;

static int load(cache_t *c, long f, slot_t **out)
{
    int victim = 0;
    for (int k = 0; k < CACHE; k++) {
        if (c->slot[k].frame == f && c->slot[k].img.data) {
            c->slot[k].used = ++c->clock;
            *out = &c->slot[k];
            return JM_OK;
        }
        if (c->slot[k].used < c->slot[victim].used) victim = k;
    }
    slot_t *sl = &c->slot[victim];
    jm_image_free(&sl->img);
    jm_image_free(&sl->mask);
    jm_image_free(&sl->halo);
    char dir[4096], path[4200];
    const char *name = c->s->frames[f].name;
    int rc = jm_ws_path(dir, sizeof dir, c->ctx->ws, "images");
    if (!rc) rc = jm_path_join(path, sizeof path, dir, name);
    if (!rc) rc = jm_image_read(path, 3, c->ctx->cfg.frames.max_dim, &sl->img);
    jm_ws_path(dir, sizeof dir, c->ctx->ws, "masks");
    if (!rc) rc = jm_ws_stem_path(path, sizeof path, dir, name, ".png");
    if (!rc) rc = jm_image_read(path, 1, 0, &sl->mask);
    if (!rc) rc = jm_cv_dilate(&sl->mask, GROW);
    /* a highlight's glow reaches well past its predicted outline: never copy from there */
    if (!rc && !(rc = jm_image_alloc(&sl->halo, sl->mask.width, sl->mask.height, 1))) {
        memcpy(sl->halo.data, sl->mask.data, (size_t)sl->mask.width * sl->mask.height);
        rc = jm_cv_dilate_disc(&sl->halo, (sl->mask.width > sl->mask.height ? sl->mask.width : sl->mask.height) / 20);
    }
    if (rc) {
        jm_image_free(&sl->img);
        jm_image_free(&sl->mask);
        jm_image_free(&sl->halo);
        return rc;
    }
    sl->frame = f;
    sl->used = ++c->clock;
    *out = sl;
    return JM_OK;
}

static void homography(const jm_scene *s, const jm_frame *f, double H[9])
{
    jm_plane_homography(&s->plane, s->K, f->R, f->t, H);
}

/* Bilinear sample of a BGR image at COLMAP-convention (x, y). */
static void sample(const jm_image *im, double x, double y, unsigned char out[3])
{
    double px = x - 0.5, py = y - 0.5;
    int x0 = (int)floor(px), y0 = (int)floor(py);
    double fx = px - x0, fy = py - y0;
    if (x0 < 0) x0 = 0, fx = 0;
    if (y0 < 0) y0 = 0, fy = 0;
    if (x0 >= im->width - 1) x0 = im->width - 2, fx = 1;
    if (y0 >= im->height - 1) y0 = im->height - 2, fy = 1;
    const unsigned char *p = im->data + (size_t)y0 * im->stride + 3 * (size_t)x0;
    for (int c = 0; c < 3; c++) {
        double v = (1 - fy) * ((1 - fx) * p[c] + fx * p[3 + c]) + fy * ((1 - fx) * p[im->stride + c] + fx * p[im->stride + 3 + c]);
        out[c] = (unsigned char)(v + 0.5);
    }
}

/* A colour taken from view j for the plane point of view i's undistorted pixel (u, v): where the
 * diffuse map is well observed, less j's specular residual there (the glow of a highlight, which
 * is white) and brought to i's exposure. */
static void to_this_view(const cache_t *c, long i, long j, const double Hinv[9], double u, double v, unsigned char rgb[3])
{
    double ps, pt, gi = c->map->gain[i], gj = c->map->gain[j];
    if (!(fabs(jm_homography_apply(Hinv, u, v, &ps, &pt)) > 1e-12) || !(gi > 0) || !(gj > 0)) return;
    double d = jm_diffuse_at(c->map, ps, pt);
    if (!isfinite(d)) return;
    double lin[3], mn = INFINITY;
    for (int k = 0; k < 3; k++) lin[k] = jm_srgb_to_linear(rgb[k]), mn = fmin(mn, lin[k]);
    double spec = fmax(0, mn - gj * d);
    for (int k = 0; k < 3; k++) rgb[k] = (unsigned char)(jm_linear_to_srgb((lin[k] - spec) * gi / gj) + 0.5);
}

static int clean_frame(cache_t *c, long i, long *filled, long *inpainted)
{
    const jm_scene *s = c->s;
    const jm_frame *f = &s->frames[i];
    const int W = s->width, H = s->height;
    slot_t *me;
    int rc = load(c, i, &me);
    if (rc) return rc;
    jm_image out, hole;
    if ((rc = jm_image_alloc(&out, W, H, 3))) return rc;
    if ((rc = jm_image_alloc(&hole, W, H, 1))) { jm_image_free(&out); return rc; }
    memcpy(out.data, me->img.data, (size_t)W * H * 3);
    /* mask of this frame, copied: the cache may evict it while we load the candidates */
    unsigned char *mask = malloc((size_t)W * H);
    if (!mask) { jm_image_free(&out), jm_image_free(&hole); return jm_nomem(NULL); }
    memcpy(mask, me->mask.data, (size_t)W * H);
    long nm = 0;
    for (size_t q = 0; q < (size_t)W * H; q++) nm += mask[q] != 0;
    if (f->registered && nm) {
        /* candidates: registered keyframes by camera distance (a video's other frames lie between
         * them, too close to see the plane point without the highlight) */
        long cand[CANDIDATES];
        int nc = 0;
        double cd[CANDIDATES];
        for (long j = 0; j < (long)s->n; j++) {
            if (j == i || !s->frames[j].registered || !s->frames[j].key) continue;
            double d = hypot(hypot(s->frames[j].C[0] - f->C[0], s->frames[j].C[1] - f->C[1]), s->frames[j].C[2] - f->C[2]);
            int k;
            if (nc == CANDIDATES) {
                if (d >= cd[CANDIDATES - 1]) continue;
                k = CANDIDATES - 1;
            } else {
                k = nc++;
            }
            while (k > 0 && cd[k - 1] > d) cand[k] = cand[k - 1], cd[k] = cd[k - 1], k--;
            cand[k] = j, cd[k] = d;
        }
        double Hi[9], Hinv[9];
        homography(s, f, Hi);
        if (jm_mat3_inverse(Hi, Hinv)) nc = 0;
        unsigned char *done = calloc((size_t)W * H, 1);
        for (int k = 0; k < nc && !rc && done; k++) {
            slot_t *src;
            if ((rc = load(c, cand[k], &src))) break;
            double Hj[9], M[9];
            homography(s, &s->frames[cand[k]], Hj);
            jm_mat3_mul(Hj, Hinv, M); /* undistorted pixel of i -> undistorted pixel of j, through the plane */
            for (int y = 0; y < H; y++)
                for (int x = 0; x < W; x++) {
                    size_t q = (size_t)y * W + x;
                    if (!mask[q] || done[q]) continue;
                    double u, v;
                    jm_camera_undistort_pixel(&s->cam, x + 0.5, y + 0.5, &u, &v);
                    double uj, vj, xj, yj;
                    if (!(jm_homography_apply(M, u, v, &uj, &vj) > 0)) continue;
                    jm_camera_distort_pixel(&s->cam, uj, vj, &xj, &yj);
                    if (xj < 1 || yj < 1 || xj >= W - 1 || yj >= H - 1) continue;
                    if (src->halo.data[(size_t)yj * W + (size_t)xj]) continue; /* a highlight (or its glow) there too */
                    sample(&src->img, xj, yj, out.data + 3 * q);
                    if (c->map) to_this_view(c, i, cand[k], Hinv, u, v, out.data + 3 * q);
                    done[q] = 1;
                }
        }
        for (size_t q = 0; q < (size_t)W * H; q++)
            if (mask[q]) {
                if (done && done[q]) (*filled)++;
                else hole.data[q] = 255, (*inpainted)++;
            }
        free(done);
    } else {
        for (size_t q = 0; q < (size_t)W * H; q++)
            if (mask[q]) hole.data[q] = 255, (*inpainted)++;
    }
    free(mask);
    if (!rc) {
        long nh = 0;
        for (size_t q = 0; q < (size_t)W * H; q++) nh += hole.data[q] != 0;
        if (nh) {
            jm_image ip;
            if (!(rc = jm_cv_inpaint(&out, &hole, 5, &ip))) {
                for (size_t q = 0; q < (size_t)W * H; q++)
                    if (hole.data[q]) memcpy(out.data + 3 * q, ip.data + 3 * q, 3);
                jm_image_free(&ip);
            }
        }
    }
    if (!rc) {
        char dir[4096], path[4200];
        jm_ws_path(dir, sizeof dir, c->ctx->ws, "cleaned");
        rc = jm_ws_stem_path(path, sizeof path, dir, f->name, ".png");
        if (!rc) rc = jm_image_write(path, &out);
    }
    jm_image_free(&out);
    jm_image_free(&hole);
    return rc;
}

int jm_export_cleaned(jm_ctx *ctx, const jm_scene *s)
{
    char dir[4096];
    jm_ws_path(dir, sizeof dir, ctx->ws, "cleaned");
    int rc = jm_mkdir_p(dir);
    if (rc) return rc;
    /* contiguous blocks of frames per thread, each thread with its own cache of neighbours;
     * a frame's output depends on the inputs only, so the thread count changes nothing */
    const int nth = omp_get_max_threads();
    cache_t *caches = calloc((size_t)nth, sizeof *caches);
    if (!caches) return jm_nomem(NULL);
    /* the plane's diffuse map, when the detect stage made one */
    jm_diffuse_map map;
    int have_map = jm_diffuse_file_present(ctx->ws) && !(rc = jm_diffuse_file_load(ctx->ws, s, &map)) &&
                   !(rc = jm_diffuse_gate(&map, ctx->cfg.detect.map_min_views, ctx->cfg.detect.map_max_spread));
    if (rc && have_map) jm_diffuse_free(&map);
    if (rc) {
        free(caches);
        return rc;
    }
    long filled = 0, inpainted = 0, bad = -1;
    char err[1024] = "";
    jm_progress pr;
    jm_progress_begin(&pr, "cleaned", (long)s->n);
#pragma omp parallel num_threads(nth) reduction(+ : filled, inpainted)
    {
        cache_t *c = &caches[omp_get_thread_num()];
        c->ctx = ctx, c->s = s, c->map = have_map ? &map : NULL;
        for (int k = 0; k < CACHE; k++) c->slot[k].frame = -1;
#pragma omp for schedule(static)
        for (long i = 0; i < (long)s->n; i++) {
            int r = ctx->cfg.export_.every_frame || s->frames[i].key ? clean_frame(c, i, &filled, &inpainted) : JM_OK;
#pragma omp critical
            {
                if (r && (bad < 0 || i < bad)) bad = i, rc = r, snprintf(err, sizeof err, "%s", jm_last_error());
                jm_progress_step(&pr);
            }
        }
        for (int k = 0; k < CACHE; k++) jm_image_free(&c->slot[k].img), jm_image_free(&c->slot[k].mask), jm_image_free(&c->slot[k].halo);
    }
    jm_progress_end(&pr);
    free(caches);
    if (have_map) jm_diffuse_free(&map);
    if (rc) return jm_fail(rc, "frame %ld: %s", bad + 1, err);
    jm_info("cleaned: %ld highlight pixels filled from other views, %ld inpainted", filled, inpainted);
    return JM_OK;
}
