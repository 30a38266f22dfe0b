#include "frames.h"

#include "../../io/cv.h"
#include "../../io/exr.h"
#include "../../io/fs.h"
#include "../../io/hdr.h"
#include "../../io/json.h"
#include "../../io/stream.h"
#include "stages.h"
#include "../workspace/frames_file.h"
#include "../workspace/workspace.h"
#include "../../core/log.h"
#include "../../core/numeric.h"
#include "../../core/status.h"
#include "../run/parallel.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define TW 64
#define TH 48

static void thumbnail(const jm_image *f, unsigned char *out)
{
    for (int y = 0; y < TH; y++)
        for (int x = 0; x < TW; x++) {
            int x0 = x * f->width / TW, x1 = (x + 1) * f->width / TW, y0 = y * f->height / TH, y1 = (y + 1) * f->height / TH;
            long s = 0, c = 0;
            for (int yy = y0; yy < y1; yy++)
                for (int xx = x0; xx < x1; xx++) {
                    const unsigned char *p = f->data + (size_t)yy * f->stride + (size_t)xx * f->channels;
                    s += f->channels == 3 ? (p[0] + 2 * p[1] + p[2]) / 4 : p[0];
                    c++;
                }
            out[y * TW + x] = (unsigned char)(c ? s / c : 0);
        }
}

static int frames_from_folder(jm_ctx *ctx, const char *imgdir, json_t *frames)
{
    char **names;
    size_t n;
    int rc = jm_list_files(ctx->input, jm_image_exts, &names, &n);
    if (rc) return rc;
    if (n == 0) {
        jm_free_list(names, n);
        return jm_fail(JM_ERR_INPUT, "%s: no images (png, jpg, tiff) in the folder", ctx->input);
    }
    if (n < 3 || n > (size_t)ctx->cfg.frames.max_frames) {
        jm_free_list(names, n);
        return jm_fail(JM_ERR_INPUT, n < 3 ? "%s: %zu images; jolimas needs at least 3" : "%s: %zu images; more than frames.max_frames = %d",
                       ctx->input, n, ctx->cfg.frames.max_frames);
    }
    int w0 = 0, h0 = 0;
    jm_progress pr;
    jm_progress_begin(&pr, "frames", (long)n);
    for (size_t i = 0; i < n && rc == JM_OK; i++) {
        char src[4096], dst[4096];
        if ((rc = jm_path_join(src, sizeof src, ctx->input, names[i])) || (rc = jm_path_join(dst, sizeof dst, imgdir, names[i])))
            break;
        if (strchr(names[i], ' ')) {
            rc = jm_fail(JM_ERR_INPUT, "%s: image names with spaces break COLMAP's text models; rename it", src);
            break;
        }
        json_t *utf8 = json_string(names[i]); /* NULL unless valid UTF-8 */
        json_decref(utf8);
        if (!utf8) {
            rc = jm_fail(JM_ERR_INPUT, "%s: the image name is not UTF-8 (JSON and COLMAP's database need it); rename it", src);
            break;
        }
        jm_image img;
        if ((rc = jm_image_read(src, 3, ctx->cfg.frames.max_dim, &img))) break;
        if (i == 0) w0 = img.width, h0 = img.height;
        else if (img.width != w0 || img.height != h0)
            rc = jm_fail(JM_ERR_INPUT, "%s: frame %zu is %dx%d but the first image is %dx%d (one camera needs one size)",
                         src, i + 1, img.width, img.height, w0, h0);
        jm_image_free(&img);
        if (rc) break;
        if (symlink(src, dst) != 0) {
            rc = jm_fail(JM_ERR_IO, "%s: cannot link to %s", dst, src);
            break;
        }
        json_t *f = json_object();
        json_object_set_new(f, "name", json_string(names[i]));
        json_object_set_new(f, "source", json_string(src));
        json_object_set_new(f, "source_index", json_integer((json_int_t)i));
        json_array_append_new(frames, f);
        jm_progress_step(&pr);
    }
    jm_progress_end(&pr);
    jm_free_list(names, n);
    return rc;
}

/* The frames' own timestamps (a phone records at a variable rate), and what the decoder makes of
 * the stream: 10-bit SDR frames come out 8-bit (a warning); HDR ones (PQ, HLG) are decoded to linear
 * light by io/hdr. On failure st holds nothing. */
static int probe_stream(const jm_ctx *ctx, jm_stream_info *st)
{
    int rc = jm_stream_probe(ctx->input, st);
    if (rc) return rc;
    if (st->bits > 8 && !st->hdr) jm_warn("frames: %s is %d-bit video (%s): its frames are decoded to 8 bits per channel", ctx->input, st->bits, st->pix_fmt);
    return JM_OK;
}

/* A video's frames: OpenCV's decoder, or for PQ and HLG video io/hdr's, each frame's radiance in
 * reference whites times exposure, sRGB-encoded. */
typedef struct {
    jm_video *cv;
    jm_hdr *hdr;
    double exposure;
} frame_source;

static int source_open(const char *path, int hdr, double exposure, frame_source *s, jm_video_info *info)
{
    memset(s, 0, sizeof *s);
    s->exposure = exposure;
    return hdr ? jm_hdr_open(path, &s->hdr, info) : jm_video_open(path, &s->cv, info);
}

/* The next frame into *f; an HDR frame's brightness and radiance (jm_hdr_read) into *bright and
 * *linear when not NULL (0 and NULL for SDR). */
static int source_read(frame_source *s, jm_image *f, double *bright, float **linear, bool *got)
{
    if (bright) *bright = 0;
    if (linear) *linear = NULL;
    return s->hdr ? jm_hdr_read(s->hdr, s->exposure, f, bright, linear, got) : jm_video_read(s->cv, f, got);
}

static void source_close(frame_source *s)
{
    jm_video_close(s->cv);
    jm_hdr_close(s->hdr);
    memset(s, 0, sizeof *s);
}

/* An HDR video's frames are made with one exposure, chosen so that a highlight's outline on its
 * brightest surfaces stays below the 8-bit frames' white: bright[k] is frame k's 90th percentile of
 * max(R, G, B) in reference whites, the video's bright level their 90th percentile over frames,
 * and the outline there, specular_radiance above it (detect.specular_radiance), lands at
 * HDR_OUTLINE_AT of white, or the reference white at white (exposure 1, as SDR) when that leaves it
 * lower. A brighter exposure keeps the texture's contrast for SIFT and the tracker (the frames of
 * a generator walk exposed at 0.18 gave COLMAP 0.10 deg instead of 0.02). */
#define HDR_OUTLINE_AT 0.95
static double hdr_exposure(double *bright, size_t n, double specular_radiance, double *level)
{
    qsort(bright, n, sizeof *bright, jm_cmp_double); /* sorted in place: read only here */
    *level = n ? bright[(size_t)(0.9 * (double)(n - 1))] : 0;
    const double e = HDR_OUTLINE_AT / (*level + specular_radiance);
    return e < 1 ? e : 1;
}

/* The decoded frames in images/ (jm_image_write_quality, by the name's extension): PNG, or with
 * frames.video_images = jpg JPEG of quality JPEG_QUALITY. On the 1920x1080 generator video a JPEG
 * is 0.27 MB against 1.3, decodes in 12 ms against 34 and encodes in 6 against 50-80, its pixels
 * within 9 levels of the frame's (0.6 on average); but its noise lowers a pixel's whiteness,
 * min(B, G, R), by a level where it is white, so highlights come out about 2 % smaller
 * (test_everyframe's video: detected IoU 0.935 -> 0.916, predicted 0.958 -> 0.939, with 4:4:4
 * colour too). Hence PNG by default. */
#define JPEG_QUALITY 95

/* Frames decoded, then encoded or measured on run.threads threads at once, per thread: decoding
 * stays in order. bench_video 120's frames stage on 2 threads: 3.6 s with 1 per thread, 3.4 s with
 * 2 or 4 (4.2 s before, one thread doing it all). One thread takes each frame as it comes (2 at a
 * time cost it 20 % more: 4.2 -> 5.0 s). */
#define ENCODE_BATCH 2

/* Frame k's radiance (planes B, G, R) as images_linear/<stem>.exr, HALF, PIZ: what the EXR's plate
 * holds for an HDR video, unclipped. */
static int write_linear(const char *lindir, const char *name, const jm_image *img, const float *lin)
{
    char path[4200];
    const size_t N = (size_t)img->width * img->height;
    const jm_exr_plane pl[3] = {{"B", lin, NULL}, {"G", lin + N, NULL}, {"R", lin + 2 * N, NULL}};
    int rc = jm_ws_stem_path(path, sizeof path, lindir, name, ".exr");
    return rc ? rc : jm_exr_write(path, img->width, img->height, pl, 3, NULL, 0, JM_EXR_PIZ);
}

/* The images of the batch b[0..nb-1] written (names[k] in imgdir, and lin[k] when not NULL into
 * lindir) on `threads` threads; the first failure in frame order is returned. */
static int write_batch(const char *imgdir, const char *lindir, jm_image *b, float **lin, char (*names)[64], int nb, int threads)
{
    jm_outcome o[64];
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
    for (int k = 0; k < nb; k++) {
        char path[4096];
        int rc = jm_path_join(path, sizeof path, imgdir, names[k]);
        if (!rc) rc = jm_image_write_quality(path, &b[k], JPEG_QUALITY);
        if (!rc && lin[k]) rc = write_linear(lindir, names[k], &b[k], lin[k]);
        jm_outcome_set(&o[k], rc);
    }
    for (int k = 0; k < nb; k++) jm_image_free(&b[k]), free(lin[k]), lin[k] = NULL;
    return jm_outcome_raise(o, (size_t)nb, NULL);
}

/* The sharpness and thumbnail of the batch b[0..nb-1] on `threads` threads, into sharp[k] and
 * thumbs + k TW TH; the images are freed, the first failure is returned. */
static int measure_batch(jm_image *b, int nb, int threads, double *sharp, unsigned char *thumbs)
{
    jm_outcome o[64];
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1)
    for (int k = 0; k < nb; k++) {
        thumbnail(&b[k], thumbs + (size_t)k * TW * TH);
        jm_outcome_set(&o[k], jm_cv_sharpness(&b[k], &sharp[k]));
    }
    for (int k = 0; k < nb; k++) jm_image_free(&b[k]);
    return jm_outcome_raise(o, (size_t)nb, NULL);
}

/* Threads for the frames' encoding and measures: run.threads, at most 32 (batches of 64 frames). */
static int frame_threads(const jm_ctx *ctx)
{
    const int t = jm_threads(ctx->cfg.run.threads);
    return t < 32 ? t : 32;
}

/* Frames decoded before a batch is encoded or measured: ENCODE_BATCH per thread, or each frame as
 * it comes on one thread. */
static int frame_batch(int threads) { return threads > 1 ? ENCODE_BATCH * threads : 1; }

/* Pass 1: every frame of v decoded in order, its sharpness and thumbnail measured ENCODE_BATCH per
 * thread at a time, into *sharp and *thumbs (malloc'ed, *n of them), and an HDR frame's brightness
 * into *bright (malloc'ed too). */
static int measure_frames(const jm_ctx *ctx, frame_source *v, double **sharp, unsigned char **thumbs, double **bright, size_t *n)
{
    const int threads = frame_threads(ctx), batch = frame_batch(threads);
    size_t cap = 256;
    *sharp = malloc(cap * sizeof **sharp), *thumbs = malloc(cap * TW * TH), *bright = malloc(cap * sizeof **bright), *n = 0;
    int rc = *sharp && *thumbs && *bright ? JM_OK : jm_nomem(NULL), nb = 0;
    jm_image b[64];
    double lb;
    bool got = false;
    while (!rc && !(rc = source_read(v, &b[nb], &lb, NULL, &got)) && got) {
        if (*n + (size_t)nb == (size_t)ctx->cfg.frames.max_frames) {
            rc = jm_fail(JM_ERR_INPUT, "%s: more than frames.max_frames = %zu video frames", ctx->input, *n + (size_t)nb);
            nb++; /* freed below */
            break;
        }
        if (*n + (size_t)nb + 1 > cap) {
            cap *= 2;
            double *ns = realloc(*sharp, cap * sizeof **sharp), *nl = realloc(*bright, cap * sizeof **bright);
            unsigned char *nt = realloc(*thumbs, cap * TW * TH);
            if (ns) *sharp = ns;
            if (nl) *bright = nl;
            if (nt) *thumbs = nt;
            if (!ns || !nt || !nl) { nb++; rc = jm_nomem(NULL); break; }
        }
        (*bright)[*n + (size_t)nb] = lb;
        if (++nb < batch) continue;
        rc = measure_batch(b, nb, threads, *sharp + *n, *thumbs + *n * TW * TH);
        if ((*n + (size_t)nb) / 100 != *n / 100) jm_debug("frames: decoded %zu", *n + (size_t)nb);
        *n += (size_t)nb, nb = 0;
    }
    if (!rc && nb) rc = measure_batch(b, nb, threads, *sharp + *n, *thumbs + *n * TW * TH), *n += (size_t)nb, nb = 0;
    for (int k = 0; rc && k < nb; k++) jm_image_free(&b[k]);
    return rc;
}

/* Pass 2: decodes the video again (an HDR one with this exposure) and writes the frames that sel
 * marks (1: a frame, 2: a keyframe; kept of them) into imgdir, each with its entry in frames: time
 * from times (NULL: index / fps). */
static int write_chosen(const jm_ctx *ctx, const char *imgdir, size_t n, const unsigned char *sel, size_t kept, const double *sharp,
                        const double *times, int hdr, double exposure, json_t *frames)
{
    frame_source v;
    jm_video_info info;
    int rc = source_open(ctx->input, hdr, exposure, &v, &info), r;
    if (rc) return rc;
    const int threads = frame_threads(ctx), batch = frame_batch(threads), want_lin = hdr && ctx->cfg.export_.exr_plate;
    char lindir[4096] = "";
    if (want_lin && ((rc = jm_path_join(lindir, sizeof lindir, ctx->ws, "images_linear")) || (rc = jm_mkdir_p(lindir)))) {
        source_close(&v);
        return rc;
    }
    jm_image b[64];
    float *lin[64] = {NULL};
    char names[64][64];
    int nb = 0;
    jm_progress pr;
    jm_progress_begin(&pr, "frames", (long)kept);
    size_t out = 0;
    bool got = false;
    for (size_t i = 0; i < n && rc == JM_OK; i++) {
        if ((r = source_read(&v, &b[nb], NULL, want_lin ? &lin[nb] : NULL, &got)) || !got) {
            rc = r ? r : jm_fail(JM_ERR_INPUT, "%s: frame %zu: video ended early on the second pass", ctx->input, i + 1);
            break;
        }
        if (!sel[i]) {
            jm_image_free(&b[nb]), free(lin[nb]), lin[nb] = NULL;
            continue;
        }
        snprintf(names[nb], sizeof names[nb], "frame_%06zu.%s", ++out, ctx->cfg.frames.video_images);
        json_t *fr = json_object();
        json_object_set_new(fr, "name", json_string(names[nb]));
        json_object_set_new(fr, "source_index", json_integer((json_int_t)i));
        json_object_set_new(fr, "time", json_real(times ? times[i] : info.fps > 0 ? (double)i / info.fps : 0));
        json_object_set_new(fr, "sharpness", json_real(sharp[i]));
        json_object_set_new(fr, "key", json_boolean(sel[i] == 2));
        json_array_append_new(frames, fr);
        if (++nb == batch) {
            rc = write_batch(imgdir, lindir, b, lin, names, nb, threads);
            for (; nb > 0; nb--) jm_progress_step(&pr);
        }
    }
    if (!rc && nb) rc = write_batch(imgdir, lindir, b, lin, names, nb, threads);
    for (int k = 0; rc && k < nb; k++) jm_image_free(&b[k]), free(lin[k]); /* a failed run writes nothing more */
    jm_progress_end(&pr);
    source_close(&v);
    return rc;
}

/* Which of the n decoded frames are frames of the workspace (every frames.stride-th) and which of
 * those are keyframes for COLMAP (the sharpest of each window of target_count windows, blurred
 * frames and near-duplicates left out): sel[i] = 0, 1 (a frame) or 2 (a keyframe). */
static int choose(const jm_ctx *ctx, size_t n, const double *sharp, const unsigned char *thumbs, unsigned char *sel, size_t *frames,
                  size_t *keys)
{
    size_t stride = ctx->cfg.frames.stride > 1 ? (size_t)ctx->cfg.frames.stride : 1, m = (n + stride - 1) / stride;
    double *s = malloc(m * sizeof *s);
    unsigned char *t = malloc(m * TW * TH), *keep = malloc(m);
    int rc = s && t && keep ? JM_OK : jm_nomem("frames");
    for (size_t k = 0; k < m && !rc; k++) s[k] = sharp[k * stride], memcpy(t + k * TW * TH, thumbs + k * stride * TW * TH, TW * TH);
    jm_frames_opts o = {0, ctx->cfg.frames.target_count, ctx->cfg.frames.sharpness_window, ctx->cfg.frames.min_sharpness,
                        ctx->cfg.frames.duplicate_diff};
    if (!rc) rc = jm_frames_select(m, s, t, TW, TH, &o, keep, keys);
    memset(sel, 0, n);
    for (size_t k = 0; k < m && !rc; k++) sel[k * stride] = keep[k] ? 2 : 1;
    *frames = m;
    free(s), free(t), free(keep);
    return rc;
}

static int frames_from_video(jm_ctx *ctx, const char *imgdir, json_t *frames, json_t *root)
{
    frame_source v;
    jm_video_info info;
    int rc = source_open(ctx->input, 0, 1, &v, &info);
    if (rc) return rc;
    if (info.width > ctx->cfg.frames.max_dim || info.height > ctx->cfg.frames.max_dim) {
        source_close(&v);
        return jm_fail(JM_ERR_INPUT, "%s: video is %dx%d, larger than frames.max_dim = %d", ctx->input, info.width,
                       info.height, ctx->cfg.frames.max_dim);
    }
    jm_stream_info st;
    if ((rc = probe_stream(ctx, &st))) {
        source_close(&v);
        return rc;
    }
    if (st.hdr) { /* OpenCV would decode it as SDR, washed out */
        const double fps = info.fps;
        source_close(&v);
        if ((rc = source_open(ctx->input, 1, 1, &v, &info))) {
            jm_stream_info_free(&st);
            return rc;
        }
        info.fps = fps;
    }
    /* pass 1: sharpness and thumbnails of every frame (an HDR one with its reference white at white) */
    size_t n = 0;
    double *sharp = NULL, *bright = NULL;
    unsigned char *thumbs = NULL;
    int r = measure_frames(ctx, &v, &sharp, &thumbs, &bright, &n);
    if (!rc) rc = r;
    source_close(&v);
    double exposure = 1, level = 0;
    if (!rc && st.hdr) {
        exposure = hdr_exposure(bright, n, ctx->cfg.detect.specular_radiance, &level);
        jm_info("frames: %s is HDR video (%s, transfer %s): decoded to linear light; bright surfaces at %.2f reference whites, "
                "frames exposed %.3f (%s)",
                ctx->input, st.pix_fmt, st.transfer, level, exposure, exposure < 1 ? "a highlight's outline on them below white" : "reference white at white");
        json_t *h = json_object();
        json_object_set_new(h, "transfer", json_string(st.transfer));
        json_object_set_new(h, "bright_level", json_real(level));
        json_object_set_new(h, "exposure", json_real(exposure));
        json_object_set_new(root, "hdr", h);
    }
    free(bright);
    const int stamped = st.n == n;
    if (!rc && !stamped)
        jm_warn("frames: %s: the container lists %zu frames and %zu were decoded: frame times are index / fps (%.3f)", ctx->input, st.n, n,
                info.fps);
    if (!rc && n < 3) rc = jm_fail(JM_ERR_INPUT, "%s: the video has %zu decodable frames, jolimas needs at least 3", ctx->input, n);
    unsigned char *sel = rc ? NULL : malloc(n);
    if (!rc && !sel) rc = jm_nomem(NULL);
    size_t kept = 0, keys = 0;
    if (!rc) {
        rc = choose(ctx, n, sharp, thumbs, sel, &kept, &keys);
        if (!rc) jm_info("frames: %zu of %zu video frames, %zu of them keyframes for COLMAP", kept, n, keys);
        if (!rc && keys < 3) rc = jm_fail(JM_ERR_INPUT, "%s: only %zu distinct sharp frames (need 3)", ctx->input, keys);
    }
    if (!rc) rc = write_chosen(ctx, imgdir, n, sel, kept, sharp, stamped ? st.times : NULL, st.hdr, exposure, frames);
    json_object_set_new(root, "fps", json_real(info.fps));
    json_object_set_new(root, "times", json_string(stamped ? "stream" : "index/fps"));
    json_object_set_new(root, "pix_fmt", json_string(st.pix_fmt));
    if (st.focal_35mm > 0) {
        json_object_set_new(root, "focal_35mm", json_real(st.focal_35mm));
        jm_info("frames: the video's metadata names its lens: %.1f mm, 35 mm equivalent (a witness of the focal length)", st.focal_35mm);
    }
    jm_stream_info_free(&st);
    json_object_set_new(root, "video_frames", json_integer((json_int_t)n));
    json_object_set_new(root, "rotation", json_integer(info.rotation));
    free(sharp);
    free(thumbs);
    free(sel);
    return rc;
}

int jm_stage_frames(jm_ctx *ctx)
{
    char imgdir[4096];
    int rc;
    if ((rc = jm_path_join(imgdir, sizeof imgdir, ctx->ws, "images")) || (rc = jm_mkdir_p(imgdir))) return rc;
    json_t *root = json_object(), *frames = json_array();
    json_object_set_new(root, "source", json_string(ctx->input));
    json_object_set_new(root, "kind", json_string(ctx->input_is_video ? "video" : "images"));
    rc = ctx->input_is_video ? frames_from_video(ctx, imgdir, frames, root) : frames_from_folder(ctx, imgdir, frames);
    json_object_set_new(root, "frames", frames);
    if (!rc) rc = jm_frames_file_save(ctx->ws, root);
    json_decref(root);
    return rc;
}
