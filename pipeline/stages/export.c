/* Stage export: consumer layouts (COLMAP, nerfstudio), EXR files, overlays and the report. */
#include "../../io/cv.h"
#include "../../io/exr.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../io/srgb.h"
#include "../../sfm/colmap_model.h"
#include "../../specular/conic.h"
#include "../../specular/predict.h"
#include "../report/report.h"
#include "clean.h"
#include "export_dense.h"
#include "stages.h"
#include "../../core/log.h"
#include "../workspace/scene.h"
#include "../../core/status.h"
#include "../run/version.h"
#include "../workspace/lights_file.h"
#include "../run/parallel.h"
#include "../workspace/frames_file.h"
#include "../workspace/workspace.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char *const bgr_names[3] = {"B", "G", "R"};

/* sRGB 8-bit -> linear as HALF bits, one table for every pixel: an HDR video's frames divided by
 * their exposure (in reference whites, as decoded) */
static uint16_t srgb_half[256];
static void srgb_lut_init(double exposure)
{
    for (int c = 0; c < 256; c++) srgb_half[c] = jm_exr_half((float)(jm_srgb_to_linear(c) / exposure));
}

static int read_mask(const char *dir, const char *name, int W, int H, jm_image *m)
{
    char path[4096];
    int rc = jm_ws_stem_path(path, sizeof path, dir, name, ".png");
    if (!rc) rc = jm_image_read(path, 1, 0, m);
    if (!rc && (m->width != W || m->height != H)) {
        jm_image_free(m);
        rc = jm_fail(JM_ERR_INPUT, "%s: mask is not %dx%d", path, W, H);
    }
    return rc;
}

/* nerfstudio/<kind>_2, _4 and _8 of one frame's image or mask (nearest != 0: a mask, never
 * interpolated), as ns-process-data lays them out; the file keeps its name, or its stem + ext. */
static int write_downscales(const jm_ctx *ctx, const char *kind, const char *name, const char *ext, const jm_image *img, int nearest)
{
    int rc = JM_OK;
    for (int k = 2; k <= 8 && !rc; k *= 2) {
        char dir[4096], rel[64], path[4200];
        jm_image d;
        snprintf(rel, sizeof rel, "nerfstudio/%s_%d", kind, k);
        jm_ws_path(dir, sizeof dir, ctx->ws, rel);
        if ((rc = ext ? jm_ws_stem_path(path, sizeof path, dir, name, ext) : jm_path_join(path, sizeof path, dir, name))) break;
        if (!(rc = jm_cv_downscale(img, k, nearest, &d))) {
            rc = jm_image_write(path, &d);
            jm_image_free(&d);
        }
    }
    return rc;
}

/* The consumer layouts' keep masks (0 = ignore, i.e. specular; 255 = use) of one frame. */
static int write_keep_masks(const jm_ctx *ctx, const jm_frame *f, const jm_image *uni, const jm_export_formats *fm)
{
    char dir[4096], path[4200];
    const size_t N = (size_t)uni->width * uni->height;
    jm_image keep;
    int rc = jm_image_alloc(&keep, uni->width, uni->height, 1);
    if (rc) return rc;
    for (size_t p = 0; p < N; p++) keep.data[p] = uni->data[p] ? 0 : 255;
    if (fm->colmap) {
        jm_ws_path(dir, sizeof dir, ctx->ws, "colmap_masks");
        if (!(rc = jm_path_fmt(path, sizeof path, "%s/%s.png", dir, f->name))) /* COLMAP wants the image name + .png */
            rc = jm_image_write(path, &keep);
    }
    if (!rc && fm->nerfstudio) {
        jm_ws_path(dir, sizeof dir, ctx->ws, "nerfstudio/masks");
        if (!(rc = jm_ws_stem_path(path, sizeof path, dir, f->name, ".png"))) rc = jm_image_write(path, &keep);
        rc = rc ? rc : write_downscales(ctx, "masks", f->name, ".png", &keep, 1);
    }
    jm_image_free(&keep);
    return rc;
}

/* This frame's light data for the EXR header, as JSON (the caller frees): per light its id, kind,
 * dual quadric (a segment's bead, with its half vector and bulge), its state in this frame and,
 * where it is predicted, the ellipse of its highlight (undistorted pixels: centre, semi-axes,
 * angle; a segment's: the ellipse of the same moments as its outline). Nothing of other frames:
 * the header does not grow with the video. */
static char *frame_lights_json(const jm_scene *s, const jm_lights *L, size_t i)
{
    const jm_frame *f = &s->frames[i];
    json_t *o = json_object(), *ls = json_array();
    json_object_set_new(o, "frame", json_string(f->name));
    json_object_set_new(o, "lights", ls);
    for (int l = 0; l < L->n; l++) {
        json_t *j = json_object();
        const double *h = L->half + 3 * l;
        const int seg = h[0] != 0 || h[1] != 0 || h[2] != 0;
        json_object_set_new(j, "id", json_integer(l));
        json_object_set_new(j, "kind", json_string(jm_lights_kind(L, l)));
        json_object_set_new(j, "state", json_string(jm_light_state_names[L->state[l][i]]));
        if (!L->seen[l]) { /* a detected light has no quadric: its ellipse is its detection */
            json_t *q = json_array();
            for (int k = 0; k < 16; k++) json_array_append_new(q, json_real(L->Q[16 * l + k]));
            json_object_set_new(j, "dual_quadric", q);
        }
        if (seg) {
            json_object_set_new(j, "half", json_pack("[f, f, f]", h[0], h[1], h[2]));
            json_object_set_new(j, "bulge", json_real(L->bulge[l]));
        }
        const double *g = L->half2 + 3 * l;
        if (g[0] != 0 || g[1] != 0 || g[2] != 0) json_object_set_new(j, "half2", json_pack("[f, f, f]", g[0], g[1], g[2]));
        jm_shape sh;
        if (jm_lights_predicted(L, l, i, f->registered, f->Pm, &sh))
            json_object_set_new(j, "ellipse", json_pack("[f, f, f, f, f]", sh.equiv.cx, sh.equiv.cy, sh.equiv.a, sh.equiv.b, sh.equiv.theta));
        json_array_append_new(ls, j);
    }
    char *text = json_dumps(o, JSON_COMPACT | JSON_REAL_PRECISION(10));
    json_decref(o);
    return text;
}

/* The EXR header of frame i: COLMAP cam_from_world, K, the plane, this frame's lights, and the
 * EXR-convention worldToCamera (camera y up: F = diag(1,-1,1); Imath row vectors, so the
 * transpose). `plane` (256 bytes) holds the plane's JSON; returns the attribute count. */
static int exr_attributes(const jm_scene *s, size_t i, const char *lights, char plane[256], jm_exr_attr at[10])
{
    const jm_frame *f = &s->frames[i];
    int na = 0;
    double M[16] = {0}, WC[16] = {0};
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) M[4 * r + c] = f->R[3 * r + c];
        M[4 * r + 3] = f->t[r];
    }
    M[15] = 1;
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++) WC[4 * c + r] = (r == 1 ? -1 : 1) * M[4 * r + c];
    snprintf(plane, 256, "{\"normal\": [%.17g, %.17g, %.17g], \"d\": %.17g}", s->plane.n[0], s->plane.n[1], s->plane.n[2], s->plane.d);
    at[na++] = (jm_exr_attr){.name = "jolimas/version", .type = JM_EXR_STRING, .s = JM_VERSION};
    at[na++] = (jm_exr_attr){.name = "jolimas/frame", .type = JM_EXR_INT, .i = (int)i};
    at[na++] = (jm_exr_attr){.name = "jolimas/image", .type = JM_EXR_STRING, .s = f->name};
    at[na++] = (jm_exr_attr){.name = "jolimas/sourceFrame", .type = JM_EXR_INT, .i = (int)f->source_index};
    if (!isnan(f->time)) at[na++] = (jm_exr_attr){.name = "jolimas/time", .type = JM_EXR_DOUBLE, .m = {f->time}};
    at[na] = (jm_exr_attr){.name = "jolimas/K", .type = JM_EXR_M33D};
    memcpy(at[na++].m, s->K, 9 * sizeof(double));
    at[na++] = (jm_exr_attr){.name = "jolimas/plane", .type = JM_EXR_STRING, .s = plane};
    at[na++] = (jm_exr_attr){.name = "jolimas/lights", .type = JM_EXR_STRING, .s = lights};
    if (f->registered) {
        at[na] = (jm_exr_attr){.name = "jolimas/camFromWorld", .type = JM_EXR_M44D};
        memcpy(at[na++].m, M, sizeof M);
        at[na] = (jm_exr_attr){.name = "worldToCamera", .type = JM_EXR_M44F};
        memcpy(at[na++].m, WC, sizeof WC);
    }
    return na;
}

/* The smallest box (x0, y0, x1, y1 inclusive) that holds b and the non-zero elements of the W-wide
 * plane m of es-byte elements (8-bit masks; floats that are never -0) in region r (inclusive;
 * nothing is read outside it); b[2] < 0 while it holds none. Rows are scanned 8 bytes at a time. */
static void nonzero_box(const void *m, size_t es, int W, const int r[4], int b[4])
{
    const size_t n = (size_t)(r[2] - r[0] + 1) * es;
    for (int y = r[1]; y <= r[3] && r[2] >= r[0]; y++) {
        const unsigned char *row = (const unsigned char *)m + ((size_t)y * W + r[0]) * es;
        size_t i = 0, j = n;
        uint64_t w;
        while (i + 8 <= n && (memcpy(&w, row + i, 8), !w)) i += 8;
        while (i < n && !row[i]) i++;
        if (i == n) continue;
        while (j >= i + 8 && (memcpy(&w, row + j - 8, 8), !w)) j -= 8;
        while (!row[j - 1]) j--;
        const int x0 = r[0] + (int)(i / es), x1 = r[0] + (int)((j - 1) / es);
        if (b[2] < 0) b[0] = x0, b[1] = b[3] = y, b[2] = x1;
        b[0] = x0 < b[0] ? x0 : b[0], b[2] = x1 > b[2] ? x1 : b[2];
        b[1] = y < b[1] ? y : b[1], b[3] = y > b[3] ? y : b[3];
    }
}

/* exr/<stem>.exr of frame i, HALF: detect.Y (0 or 1), the soft prediction spec.Y, and each
 * light's mask light_<k>.Y (lm[k], no data where the light is not predicted: its 8-bit value /
 * 255, so 0 or 1 unless predict.masks = soft); with export.exr_plate the frame itself as linear
 * B, G, R. Without the plate only the box of the non-zero pixels is stored (the data window; a
 * pixel at the corner when there are none): readers take the rest as 0, and a frame costs what its
 * highlights cover. Compression: RLE for the mattes, PIZ with the plate, each the fastest that
 * bench_exr measures for them (mattes in their window, 1080p: RLE 5.2 ms / 144 KiB, PIZ 7.7 ms /
 * 131 KiB; with the plate PIZ 95 ms / 8.4 MiB against RLE's 76 ms / 11.9 MiB, kept for its size). */
static int write_exr(const jm_ctx *ctx, const jm_scene *s, const jm_lights *L, size_t i, const jm_image *img, const jm_image *det,
                     const jm_image *lm)
{
    const jm_frame *f = &s->frames[i];
    const int W = s->width, H = s->height, plate = ctx->cfg.export_.exr_plate, np = 2 + L->n + (plate ? 3 : 0);
    const size_t N = (size_t)W * H;
    const uint16_t one = jm_exr_half(1.0f);
    char dir[4096], path[4200], plane[256];
    uint16_t *buf = malloc(sizeof *buf * (size_t)np * N); /* what the writer reads, the window, is all set below */
    float *soft = malloc(sizeof *soft * N);                 /* zero, and read, only where the shapes reach */
    jm_exr_plane *pl = calloc((size_t)np, sizeof *pl);
    char (*names)[32] = calloc((size_t)np, sizeof *names), *lights = frame_lights_json(s, L, i);
    int rc = buf && soft && pl && names && lights ? JM_OK : jm_nomem(NULL);
    /* an HDR video's plate: its radiance as the frames stage kept it, not clipped (images_linear/) */
    jm_exr_image linear = {0};
    const float *lin[3] = {NULL, NULL, NULL};
    if (plate && !rc && !(rc = jm_ws_path(dir, sizeof dir, ctx->ws, "images_linear")))
        rc = jm_ws_stem_path(path, sizeof path, dir, f->name, ".exr");
    if (plate && !rc && jm_is_file(path) && !(rc = jm_exr_read(path, 0, &linear))) {
        for (int c = 0; c < 3; c++) lin[c] = jm_exr_channel(&linear, bgr_names[c]);
        if (linear.width != W || linear.height != H || !lin[0] || !lin[1] || !lin[2])
            rc = jm_fail(JM_ERR_INPUT, "%s: not this frame's B, G, R at %dx%d", path, W, H);
    }
    static const char *const fixed[2] = {"detect.Y", "spec.Y"};
    for (int k = 0; k < np && !rc; k++) {
        if (k < 2) snprintf(names[k], sizeof names[k], "%s", fixed[k]);
        else if (k < 2 + L->n) snprintf(names[k], sizeof names[k], "light_%d.Y", k - 2);
        else snprintf(names[k], sizeof names[k], "%s", bgr_names[k - 2 - L->n]);
        pl[k] = (jm_exr_plane){.name = names[k], .half = buf + (size_t)k * N};
    }
    const double fo = ctx->cfg.predict.soft_falloff;
    int sb[4] = {W, H, -1, -1}; /* the box the soft predictions reach */
    for (int l = 0; l < L->n && !rc; l++) {
        jm_shape sh;
        if (lm[l].data && jm_lights_shape(L, l, i, f->Pm, &sh)) jm_predict_shape_soft_box(&s->cam, &sh, fo, W, H, sb);
    }
    for (int y = sb[1]; y <= sb[3] && !rc; y++) memset(soft + (size_t)y * W + sb[0], 0, sizeof *soft * (size_t)(sb[2] - sb[0] + 1));
    for (int l = 0; l < L->n && !rc; l++) {
        jm_shape sh;
        if (lm[l].data && jm_lights_shape(L, l, i, f->Pm, &sh)) jm_predict_shape_soft(&s->cam, &sh, fo, soft, W, H);
    }
    const int all[4] = {0, 0, W - 1, H - 1};
    int b[4] = {0, 0, W - 1, H - 1};
    if (!plate) {
        b[2] = -1;
        nonzero_box(det->data, 1, W, all, b);
        nonzero_box(soft, sizeof *soft, W, sb, b);
        for (int l = 0; l < L->n; l++)
            if (lm[l].data) nonzero_box(lm[l].data, 1, W, all, b);
        if (b[2] < 0) b[0] = b[1] = b[2] = b[3] = 0;
    }
    for (int y = b[1]; y <= b[3] && !rc; y++)
        for (int x = b[0]; x <= b[2]; x++) {
            const size_t p = (size_t)y * W + x;
            const int in = y >= sb[1] && y <= sb[3] && x >= sb[0] && x <= sb[2]; /* soft is set there only */
            buf[p] = det->data[p] ? one : 0;
            buf[N + p] = in && soft[p] != 0.0f ? jm_exr_half(soft[p]) : 0;
            for (int l = 0; l < L->n; l++) {
                const unsigned char v = lm[l].data ? lm[l].data[p] : 0;
                buf[(size_t)(2 + l) * N + p] = v == 255 ? one : v ? jm_exr_half((float)v / 255.0f) : 0;
            }
            for (int c = 0; plate && c < 3; c++)
                buf[(size_t)(2 + L->n + c) * N + p] = lin[c] ? jm_exr_half(lin[c][p]) : srgb_half[img->data[3 * p + (size_t)c]];
        }
    jm_exr_attr at[10];
    int na = rc ? 0 : exr_attributes(s, i, lights, plane, at);
    jm_ws_path(dir, sizeof dir, ctx->ws, "exr");
    if (!rc) rc = jm_ws_stem_path(path, sizeof path, dir, f->name, ".exr");
    if (!rc) rc = jm_exr_write_window(path, W, H, b, pl, np, at, na, plate ? JM_EXR_PIZ : JM_EXR_RLE);
    free(buf), free(soft), free(pl), free(names), free(lights);
    jm_exr_free(&linear);
    return rc;
}

/* Every lit light's predicted mask of frame i (masks/light_<l>/<stem>.png) into lm[l]; no data
 * where the light is not predicted. */
static int read_light_masks(const jm_ctx *ctx, const jm_scene *s, const jm_lights *L, size_t i, jm_image *lm)
{
    const jm_frame *f = &s->frames[i];
    char dir[4096], ld[4200];
    int rc = JM_OK;
    jm_ws_path(dir, sizeof dir, ctx->ws, "masks");
    for (int l = 0; l < L->n && !rc; l++) {
        jm_shape sh;
        memset(&lm[l], 0, sizeof lm[l]);
        if (!jm_lights_predicted(L, l, i, f->registered, f->Pm, &sh)) continue;
        if (!(rc = jm_path_fmt(ld, sizeof ld, "%s/light_%d", dir, l))) rc = read_mask(ld, f->name, s->width, s->height, &lm[l]);
    }
    return rc;
}

/* IoU of light l's predicted mask (values > 127) and the detections in the mask's bounding box
 * grown by half its size each way, less the pixels another light is predicted at; NAN when the
 * mask is empty. lm: every light's mask (no data where not predicted). */
static double light_agreement(const jm_image *lm, int nl, int l, const jm_image *det)
{
    const int W = lm[l].width, H = lm[l].height;
    const unsigned char *P = lm[l].data;
    int x0 = W, y0 = H, x1 = -1, y1 = -1;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            uint64_t w; /* eight at a time where none is over 127 (no high bit) */
            if (x + 8 <= W && (memcpy(&w, P + (size_t)y * W + x, 8), !(w & 0x8080808080808080ull))) {
                x += 7;
                continue;
            }
            if (P[(size_t)y * W + x] > 127) x0 = x < x0 ? x : x0, x1 = x > x1 ? x : x1, y0 = y < y0 ? y : y0, y1 = y;
        }
    if (x1 < 0) return NAN;
    int gx = (x1 - x0 + 1) / 2, gy = (y1 - y0 + 1) / 2;
    x0 = x0 > gx ? x0 - gx : 0, y0 = y0 > gy ? y0 - gy : 0, x1 = x1 + gx < W ? x1 + gx : W - 1, y1 = y1 + gy < H ? y1 + gy : H - 1;
    size_t inter = 0, uni = 0;
    for (int y = y0; y <= y1; y++)
        for (int x = x0; x <= x1; x++) {
            size_t q = (size_t)y * W + x;
            int p = P[q] > 127, d = det->data[q] != 0;
            for (int m = 0; m < nl && d && !p; m++) d = m == l || !lm[m].data || lm[m].data[q] <= 127;
            inter += p && d, uni += p || d;
        }
    return (double)inter / (double)uni;
}

/* A shape's outline, 2 px wide, in colour col (BGR): its raster's pixels with a neighbour outside. */
static void draw_outline(const jm_scene *s, const jm_shape *sh, jm_image *img, const unsigned char col[3])
{
    const int W = s->width, H = s->height;
    unsigned char *m = calloc((size_t)W * H, 1);
    if (!m) return; /* an overlay without this outline */
    jm_predict_shape_raster(&s->cam, sh, m, W, H, 1);
    for (int j = 0; j < H; j++)
        for (int i = 0; i < W; i++) {
            if (!m[(size_t)j * W + i]) continue;
            int edge = 0;
            for (int dj = -2; dj <= 2 && !edge; dj++)
                for (int di = -2; di <= 2 && !edge; di++) {
                    int x = i + di, y = j + dj;
                    edge = x < 0 || y < 0 || x >= W || y >= H || !m[(size_t)y * W + x];
                }
            if (edge) memcpy(img->data + 3 * ((size_t)j * W + i), col, 3);
        }
    free(m);
}

/* The frame with detections tinted and each lit light's conic drawn, in place. */
static void draw_overlay(const jm_scene *s, const jm_lights *L, size_t i, jm_image *img, const jm_image *det)
{
    const jm_frame *f = &s->frames[i];
    const size_t N = (size_t)s->width * s->height;
    for (size_t p = 0; p < N; p++)
        if (det->data[p]) img->data[3 * p] = (unsigned char)(img->data[3 * p] / 2), img->data[3 * p + 2] = (unsigned char)(128 + img->data[3 * p + 2] / 2);
    static const unsigned char col[6][3] = {{0, 255, 0}, {0, 128, 255}, {255, 0, 255}, {255, 255, 0}, {0, 255, 255}, {255, 128, 0}};
    for (int l = 0; l < L->n; l++) {
        jm_shape sh;
        if (!jm_lights_predicted(L, l, i, f->registered, f->Pm, &sh)) continue;
        if (sh.n > 1) { /* a segment: the outline of its conics' union */
            draw_outline(s, &sh, img, col[l % 6]);
            continue;
        }
        const jm_ellipse e = sh.e[0];
        double cx, cy;
        jm_camera_distort_pixel(&s->cam, e.cx, e.cy, &cx, &cy);
        jm_cv_draw_ellipse(img, cx, cy, e.a, e.b, e.theta, col[l % 6][0], col[l % 6][1], col[l % 6][2], 2);
    }
}

/* overlays/<stem>.jpg (export.overlays: keyframes, or every frame with export.every_frame) and the
 * contact sheet's thumbnail of frame i; img is drawn on. */
static int overlay_and_thumb(const jm_ctx *ctx, const jm_scene *s, const jm_lights *L, size_t i, jm_image *img, const jm_image *det,
                             jm_report_data *rd)
{
    const jm_frame *f = &s->frames[i];
    int file = ctx->cfg.export_.overlays && (ctx->cfg.export_.every_frame || f->key), rc = JM_OK;
    if (!file && !rd->sheet[i]) return JM_OK;
    draw_overlay(s, L, i, img, det);
    if (file) {
        char dir[4096], path[4200];
        jm_ws_path(dir, sizeof dir, ctx->ws, "overlays");
        if (!(rc = jm_ws_stem_path(path, sizeof path, dir, f->name, ".jpg"))) rc = jm_image_write(path, img);
        rd->overlay[i] = !rc;
    }
    jm_image t;
    if (!rc && rd->sheet[i] && !(rc = jm_cv_downscale(img, jm_report_thumb_factor(img->width), 0, &t))) {
        rc = jm_image_encode_jpeg(&t, 80, &rd->thumb[i], &rd->thumb_n[i]);
        jm_image_free(&t);
    }
    return rc;
}

/* One frame's exports, and what the report needs of it (rd's entries of frame i). */
static int export_frame(jm_ctx *ctx, const jm_scene *s, const jm_lights *L, size_t i, const jm_export_formats *fm, jm_report_data *rd)
{
    const jm_frame *f = &s->frames[i];
    const int W = s->width, H = s->height;
    char dir[4096], path[4200];
    jm_image uni, det, img = {0}, lm[JM_MAX_LIGHTS] = {{0}};
    int rc;
    jm_ws_path(dir, sizeof dir, ctx->ws, "masks");
    if ((rc = read_mask(dir, f->name, W, H, &uni))) return rc;
    jm_ws_path(dir, sizeof dir, ctx->ws, "detect");
    if ((rc = read_mask(dir, f->name, W, H, &det))) { jm_image_free(&uni); return rc; }
    jm_ws_path(dir, sizeof dir, ctx->ws, "images");
    if (!(rc = jm_path_join(path, sizeof path, dir, f->name))) rc = jm_image_read(path, 3, ctx->cfg.frames.max_dim, &img);
    size_t un;
    double iou = jm_mask_iou(uni.data, det.data, (size_t)W * H, &un);
    rd->agree[i] = un ? iou : -1;
    if (!rc) rc = read_light_masks(ctx, s, L, i, lm);
    for (int l = 0; l < L->n && !rc; l++)
        if (lm[l].data) rd->light_iou[i * (size_t)L->n + (size_t)l] = light_agreement(lm, L->n, l, &det);
    if (!rc) rc = write_keep_masks(ctx, f, &uni, fm);
    if (!rc && fm->nerfstudio) { /* the image at full size is a link to the workspace's */
        char link[4200], target[4200];
        jm_ws_path(dir, sizeof dir, ctx->ws, "nerfstudio/images");
        if (!(rc = jm_path_join(link, sizeof link, dir, f->name)) && !(rc = jm_path_fmt(target, sizeof target, "../../images/%s", f->name)) &&
            symlink(target, link) != 0)
            rc = jm_fail(JM_ERR_IO, "%s: cannot link: %s", link, strerror(errno));
        if (!rc) rc = write_downscales(ctx, "images", f->name, NULL, &img, 0);
    }
    if (!rc && ctx->cfg.export_.exr) rc = write_exr(ctx, s, L, i, &img, &det, lm);
    if (!rc) rc = overlay_and_thumb(ctx, s, L, i, &img, &det, rd);
    for (int l = 0; l < L->n; l++) jm_image_free(&lm[l]);
    jm_image_free(&uni);
    jm_image_free(&det);
    jm_image_free(&img);
    return rc;
}

typedef struct {
    jm_ctx *ctx;
    const jm_scene *s;
    const jm_lights *L;
    const jm_export_formats *fm;
    jm_report_data *rd;
} export_job;

static int export_one(void *user, size_t i)
{
    export_job *j = user;
    return export_frame(j->ctx, j->s, j->L, i, j->fm, j->rd);
}

static int write_transforms(const jm_ctx *ctx, const jm_scene *s)
{
    json_t *t = json_object(), *frames = json_array();
    const double *p = s->cam.params;
    int m = s->cam.model;
    double fx = p[0], fy = (m == 1 || m == 4) ? p[1] : p[0], cx = (m == 1 || m == 4) ? p[2] : p[1], cy = (m == 1 || m == 4) ? p[3] : p[2];
    double k1 = m == 2 || m == 3 ? p[3] : m == 4 ? p[4] : 0, k2 = m == 3 ? p[4] : m == 4 ? p[5] : 0;
    json_object_set_new(t, "camera_model", json_string("OPENCV"));
    json_object_set_new(t, "fl_x", json_real(fx));
    json_object_set_new(t, "fl_y", json_real(fy));
    json_object_set_new(t, "cx", json_real(cx));
    json_object_set_new(t, "cy", json_real(cy));
    json_object_set_new(t, "w", json_integer(s->width));
    json_object_set_new(t, "h", json_integer(s->height));
    json_object_set_new(t, "k1", json_real(k1));
    json_object_set_new(t, "k2", json_real(k2));
    json_object_set_new(t, "p1", json_real(m == 4 ? p[6] : 0));
    json_object_set_new(t, "p2", json_real(m == 4 ? p[7] : 0));
    for (size_t i = 0; i < s->n; i++) {
        const jm_frame *f = &s->frames[i];
        if (!f->registered) continue;
        /* camera->world in the OpenGL convention: [R^T | C], camera y and z columns negated */
        double c2w[16] = {0};
        for (int r = 0; r < 3; r++) {
            for (int c = 0; c < 3; c++) c2w[4 * r + c] = f->R[3 * c + r] * (c == 0 ? 1 : -1);
            c2w[4 * r + 3] = f->C[r];
        }
        c2w[15] = 1;
        char fp[1200], mp[1200];
        snprintf(fp, sizeof fp, "images/%s", f->name);
        jm_ws_stem_path(mp, sizeof mp, "masks", f->name, ".png");
        json_t *o = json_object(), *mat = json_array();
        for (int r = 0; r < 4; r++) json_array_append_new(mat, jm_json_darray(c2w + 4 * r, 4));
        json_object_set_new(o, "file_path", json_string(fp));
        json_object_set_new(o, "mask_path", json_string(mp));
        json_object_set_new(o, "transform_matrix", mat);
        json_array_append_new(frames, o);
    }
    json_object_set_new(t, "frames", frames);
    json_object_set_new(t, "ply_file_path", json_string("sparse_pc.ply"));
    char path[4096];
    jm_ws_path(path, sizeof path, ctx->ws, "nerfstudio/transforms.json");
    int rc = jm_json_save(t, path);
    json_decref(t);
    return rc;
}

/* nerfstudio/sparse_pc.ply: COLMAP's points (x, y, z in COLMAP's world, as transforms.json's
 * cameras; their colours), binary little-endian, for splatfacto's initialisation. */
static int write_sparse_ply(const jm_ctx *ctx)
{
    char sparse[4096], path[4096], head[256];
    jm_colmap_model m;
    jm_ws_path(sparse, sizeof sparse, ctx->ws, "sparse");
    int rc = jm_colmap_read(sparse, &m);
    if (rc) return rc;
    int hl = snprintf(head, sizeof head,
                      "ply\nformat binary_little_endian 1.0\nelement vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
                      "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
                      m.npoints);
    size_t n = (size_t)hl + 15 * m.npoints;
    unsigned char *buf = malloc(n);
    if (!buf) rc = jm_nomem(NULL);
    for (size_t i = 0; i < m.npoints && !rc; i++) {
        unsigned char *q = buf + hl + 15 * i;
        for (int k = 0; k < 3; k++) {
            float v = (float)m.points[i].xyz[k];
            memcpy(q + 4 * k, &v, 4); /* x86 and ARM: little-endian */
        }
        memcpy(q + 12, m.points[i].rgb, 3);
    }
    if (!rc) {
        memcpy(buf, head, (size_t)hl);
        jm_ws_path(path, sizeof path, ctx->ws, "nerfstudio/sparse_pc.ply");
        rc = jm_write_file_atomic(path, buf, n);
    }
    free(buf);
    jm_colmap_free(&m);
    return rc;
}

int jm_stage_export(jm_ctx *ctx)
{
    jm_export_formats fm;
    int rc = jm_export_formats_parse(ctx->cfg.export_.formats, &fm);
    if (rc) return rc;
    const double exposure = jm_frames_file_exposure(ctx->ws);
    srgb_lut_init(exposure);
    char lind[4096];
    if (exposure != 1 && ctx->cfg.export_.exr && ctx->cfg.export_.exr_plate && !jm_ws_path(lind, sizeof lind, ctx->ws, "images_linear") && !jm_is_dir(lind))
        jm_warn("export: the EXR plate is the 8-bit frames' radiance, clipped at %.2f reference whites: the frames stage kept no images_linear/ "
                "(export.exr_plate was off when it ran; run again --from frames for the whole radiance)",
                1 / exposure);
    jm_scene s;
    if ((rc = jm_scene_load(ctx->ws, 0, &s))) return rc;
    jm_lights L;
    if ((rc = jm_lights_load(ctx->ws, s.n, &L))) { jm_scene_free(&s); return rc; }
    static const char *const dirs[] = {"exr",      "colmap_masks", "overlays",   "nerfstudio/masks", "nerfstudio/images", "nerfstudio/images_2",
                                       "nerfstudio/images_4", "nerfstudio/images_8", "nerfstudio/masks_2", "nerfstudio/masks_4", "nerfstudio/masks_8"};
    for (int k = 0; k < 11 && !rc; k++) {
        if ((k == 0 && !ctx->cfg.export_.exr) || (k == 1 && !fm.colmap) || (k == 2 && !ctx->cfg.export_.overlays) || (k >= 3 && !fm.nerfstudio))
            continue;
        char d[4096];
        jm_ws_path(d, sizeof d, ctx->ws, dirs[k]);
        rc = jm_mkdir_p(d);
        if (!rc && k == 0) jm_remove_temp_files(d); /* leftovers of a killed EXR write */
    }
    if (rc) goto out;
    jm_report_data rd;
    if ((rc = jm_report_data_alloc(&rd, s.n, L.n))) goto out;
    jm_report_pick_sheet(&s, ctx->cfg.export_.every_frame, &rd);
    export_job job = {ctx, &s, &L, &fm, &rd};
    rc = jm_parallel_frames("export", s.n, ctx->cfg.run.threads, export_one, &job);
    if (!rc && fm.nerfstudio) rc = write_transforms(ctx, &s);
    if (!rc && fm.nerfstudio) rc = write_sparse_ply(ctx);
    if (!rc && ctx->cfg.export_.cleaned) rc = jm_export_cleaned(ctx, &s);
    if (!rc && fm.undistorted) rc = jm_export_dense(ctx, &s, &L);
    if (!rc) rc = jm_export_report(ctx, &s, &L, &rd);
    jm_report_data_free(&rd, s.n);
out:
    jm_lights_free(&L);
    jm_scene_free(&s);
    return rc;
}
