#include "hdr.h"

#include "srgb.h"
#include "../core/status.h"

#include <libavcodec/avcodec.h>
#include <libavformat/avformat.h>
#include <libavutil/display.h>
#include <libavutil/pixdesc.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define ENC_N 65536 /* steps of the sRGB encoding table over 0-1 (0.05 of a code at black) */
/* The brightness histogram: a float's exponent and top 7 mantissa bits, from 2^-10 up (bins of
 * 1/128 of an octave, 0.54 %). */
#define BIN_LO (127 - 10)
#define BINS (16 * 128)

typedef struct {
    int sx, sy, wide, cw, ch;                    /* chroma subsampling (log2), more than 8 bits, chroma plane size */
    float y0, ys, c0, cs;                        /* signal = (Y - y0) ys, colour difference = (C - c0) cs */
    float cr_r, cb_b, cr_g, cb_g;                /* R' = Y' + cr_r Cr, G' = Y' + cb_g Cb + cr_g Cr, B' = Y' + cb_b Cb */
} ycc_t;

struct jm_hdr {
    AVFormatContext *fc;
    AVCodecContext *cc;
    AVPacket *pkt;
    AVFrame *fr;
    int vs, pq, bt2020, rotation, flushed;
    ycc_t ycc;         /* how the frames' codes become R', G', B' (set for the first frame of a format and width) */
    int format, width;
    long decoded;      /* frames handed out so far */
    uint16_t *rgb;     /* a row's R', G', B' signal values, 0-65535 */
    float *chroma;     /* a row's Cb and Cr, interpolated to it */
    float lin[65536];  /* a signal value -> linear light in reference whites */
    unsigned char enc[ENC_N + 1];
    unsigned hist[BINS];
    char path[4096];
};

/* A signal value E (0-1) of PQ (pq) or HLG as linear light in reference whites. */
static double signal_to_linear(int pq, double E)
{
    if (pq) { /* SMPTE ST 2084's EOTF, 10000 cd/m2 at 1; reference white 203 cd/m2 */
        const double m1 = 2610.0 / 16384, m2 = 2523.0 / 4096 * 128, c1 = 3424.0 / 4096, c2 = 2413.0 / 4096 * 32, c3 = 2392.0 / 4096 * 32;
        const double p = pow(E, 1 / m2), num = p - c1 > 0 ? p - c1 : 0;
        return pow(num / (c2 - c3 * p), 1 / m1) * 10000 / 203;
    }
    /* ARIB STD-B67's inverse OETF (scene light, 1 at a full signal); reference white is a 75 % signal */
    const double a = 0.17883277, b = 1 - 4 * a, c = 0.5 - a * log(4 * a);
    const double ref = (exp((0.75 - c) / a) + b) / 12;
    return (E <= 0.5 ? E * E / 3 : (exp((E - c) / a) + b) / 12) / ref;
}

void jm_hdr_close(jm_hdr *h)
{
    if (!h) return;
    av_frame_free(&h->fr);
    av_packet_free(&h->pkt);
    avcodec_free_context(&h->cc);
    avformat_close_input(&h->fc);
    free(h->rgb);
    free(h->chroma);
    free(h);
}

int jm_hdr_open(const char *path, jm_hdr **out, jm_video_info *info)
{
    *out = NULL;
    memset(info, 0, sizeof *info);
    jm_hdr *h = calloc(1, sizeof *h);
    if (!h) return jm_nomem(path);
    snprintf(h->path, sizeof h->path, "%s", path);
    av_log_set_level(AV_LOG_QUIET);
    int rc = avformat_open_input(&h->fc, path, NULL, NULL) < 0 || avformat_find_stream_info(h->fc, NULL) < 0
                 ? jm_fail(JM_ERR_INPUT, "%s: cannot open video (corrupt, empty or unsupported)", path)
                 : JM_OK;
    const AVCodec *codec = NULL;
    if (!rc && (h->vs = av_find_best_stream(h->fc, AVMEDIA_TYPE_VIDEO, -1, -1, &codec, 0)) < 0)
        rc = jm_fail(JM_ERR_INPUT, "%s: no video stream it can decode", path);
    const AVStream *st = rc ? NULL : h->fc->streams[h->vs];
    if (!rc) {
        const enum AVColorTransferCharacteristic t = st->codecpar->color_trc;
        if (t != AVCOL_TRC_SMPTE2084 && t != AVCOL_TRC_ARIB_STD_B67) rc = jm_fail(JM_ERR_INPUT, "%s: not PQ or HLG video", path);
        h->pq = t == AVCOL_TRC_SMPTE2084;
        h->bt2020 = st->codecpar->color_primaries != AVCOL_PRI_BT709;
    }
    if (!rc && (!(h->cc = avcodec_alloc_context3(codec)) || avcodec_parameters_to_context(h->cc, st->codecpar) < 0 ||
                avcodec_open2(h->cc, codec, NULL) < 0))
        rc = jm_fail(JM_ERR_INPUT, "%s: cannot open the video's decoder", path);
    if (!rc && (!(h->pkt = av_packet_alloc()) || !(h->fr = av_frame_alloc()))) rc = jm_nomem(path);
    if (rc) {
        jm_hdr_close(h);
        return rc;
    }
    /* the display matrix's angle, as OpenCV reads it for SDR video: the frames turned clockwise by it
     * come out upright (test_video's portrait clips check the direction) */
    const uint8_t *dm = av_stream_get_side_data(st, AV_PKT_DATA_DISPLAYMATRIX, NULL);
    int r = dm ? (int)lround(av_display_rotation_get((const int32_t *)dm)) : 0;
    h->rotation = ((r % 360) + 360) % 360;
    if (h->rotation % 90) h->rotation = 0;
    const int w = st->codecpar->width, ht = st->codecpar->height, turned = h->rotation == 90 || h->rotation == 270;
    info->width = turned ? ht : w, info->height = turned ? w : ht, info->rotation = h->rotation;
    info->fps = st->avg_frame_rate.den ? av_q2d(st->avg_frame_rate) : 0;
    info->frame_count = (long)st->nb_frames;
    for (int c = 0; c < 65536; c++) h->lin[c] = (float)signal_to_linear(h->pq, c / 65535.0);
    for (int i = 0; i <= ENC_N; i++) h->enc[i] = (unsigned char)(jm_linear_to_srgb((double)i / ENC_N) + 0.5);
    *out = h;
    return JM_OK;
}

/* The next decoded frame into h->fr; *got false at the end. */
static int decode_next(jm_hdr *h, bool *got)
{
    for (;;) {
        int r = avcodec_receive_frame(h->cc, h->fr);
        if (r == 0 || r == AVERROR_EOF) {
            *got = r == 0;
            return JM_OK;
        }
        if (r != AVERROR(EAGAIN) || h->flushed) return jm_fail(JM_ERR_INPUT, "%s: frame %ld: cannot decode the video", h->path, h->decoded + 1);
        while ((r = av_read_frame(h->fc, h->pkt)) >= 0 && h->pkt->stream_index != h->vs) av_packet_unref(h->pkt);
        if (r < 0) {
            h->flushed = 1;
            avcodec_send_packet(h->cc, NULL);
            continue;
        }
        r = avcodec_send_packet(h->cc, h->pkt);
        av_packet_unref(h->pkt);
        if (r < 0) return jm_fail(JM_ERR_INPUT, "%s: frame %ld: cannot decode the video (a corrupt packet)", h->path, h->decoded + 1);
    }
}

/* How the decoded frame's codes become R', G', B' signal values: its planar Y'CbCr of any depth and
 * subsampling (what software decoders of HEVC, VP9, AV1 and ProRes give), the stream's range and
 * matrix (BT.2020 non-constant or BT.709). Done here rather than by swscale, whose 16-bit RGB ends
 * at 65280 for a white of 65535 (0.4 % of signal, 2 % of PQ radiance). */
static int ycc_setup(jm_hdr *h)
{
    const AVFrame *f = h->fr;
    const AVPixFmtDescriptor *d = av_pix_fmt_desc_get((enum AVPixelFormat)f->format);
    if (!d || !(d->flags & AV_PIX_FMT_FLAG_PLANAR) || (d->flags & (AV_PIX_FMT_FLAG_RGB | AV_PIX_FMT_FLAG_BE | AV_PIX_FMT_FLAG_HWACCEL)) ||
        d->nb_components < 3 || d->comp[0].depth > 16)
        return jm_fail(JM_ERR_INPUT, "%s: frame %ld: HDR frames in pixel format %s: jolimas reads planar Y'CbCr", h->path, h->decoded + 1,
                       d ? d->name : "unknown");
    ycc_t *k = &h->ycc;
    const int depth = d->comp[0].depth;
    k->sx = d->log2_chroma_w, k->sy = d->log2_chroma_h, k->wide = depth > 8;
    k->cw = -((-f->width) >> k->sx), k->ch = -((-f->height) >> k->sy);
    const double top = (double)((1 << depth) - 1), unit = (double)(1 << (depth - 8));
    if (f->color_range == AVCOL_RANGE_JPEG) k->y0 = 0, k->ys = (float)(1 / top), k->c0 = (float)(1 << (depth - 1)), k->cs = (float)(1 / top);
    else k->y0 = (float)(16 * unit), k->ys = (float)(1 / (219 * unit)), k->c0 = (float)(128 * unit), k->cs = (float)(1 / (224 * unit));
    const double kr = f->colorspace == AVCOL_SPC_BT709 ? 0.2126 : 0.2627, kb = f->colorspace == AVCOL_SPC_BT709 ? 0.0722 : 0.0593, kg = 1 - kr - kb;
    k->cr_r = (float)(2 * (1 - kr)), k->cb_b = (float)(2 * (1 - kb)), k->cr_g = (float)(-2 * (1 - kr) * kr / kg), k->cb_g = (float)(-2 * (1 - kb) * kb / kg);
    free(h->rgb), free(h->chroma);
    h->rgb = malloc((size_t)f->width * 3 * sizeof *h->rgb), h->chroma = malloc((size_t)k->cw * 2 * sizeof *h->chroma);
    return h->rgb && h->chroma ? JM_OK : jm_nomem(h->path);
}

/* Row y's R', G', B' (0-65535) into h->rgb: chroma interpolated bilinearly, co-sited with the even
 * luma columns and between the rows of 4:2:0 (as MPEG and HEVC site it). */
static void rgb_row(jm_hdr *h, int y)
{
    const AVFrame *f = h->fr;
    const ycc_t *k = &h->ycc;
    const int w = f->width, cw = k->cw;
    const float fy = k->sy ? (y + 0.5f) / (float)(1 << k->sy) - 0.5f : (float)y;
    int r0 = (int)floorf(fy);
    float wy = fy - (float)r0;
    if (r0 < 0) r0 = 0, wy = 0;
    const int r1 = r0 + 1 < k->ch ? r0 + 1 : k->ch - 1;
    for (int p = 1; p <= 2; p++) { /* the chroma row at y, colour differences */
        const uint8_t *a = f->data[p] + (size_t)r0 * f->linesize[p], *b = f->data[p] + (size_t)r1 * f->linesize[p];
        float *c = h->chroma + (size_t)(p - 1) * cw;
        for (int q = 0; q < cw; q++) {
            const float va = k->wide ? ((const uint16_t *)a)[q] : a[q], vb = k->wide ? ((const uint16_t *)b)[q] : b[q];
            c[q] = (va + wy * (vb - va) - k->c0) * k->cs;
        }
    }
    const float *cb = h->chroma, *cr = h->chroma + cw, step = 1.0f / (float)(1 << k->sx);
    const uint8_t *yr = f->data[0] + (size_t)y * f->linesize[0];
    const int mask = (1 << k->sx) - 1;
    uint16_t *out = h->rgb;
    for (int x = 0; x < w; x++) {
        const int q0 = x >> k->sx, q1 = q0 + 1 < cw ? q0 + 1 : cw - 1;
        const float t = (float)(x & mask) * step, Cb = cb[q0] + t * (cb[q1] - cb[q0]), Cr = cr[q0] + t * (cr[q1] - cr[q0]);
        const float Y = ((k->wide ? ((const uint16_t *)yr)[x] : yr[x]) - k->y0) * k->ys;
        const float v[3] = {Y + k->cr_r * Cr, Y + k->cb_g * Cb + k->cr_g * Cr, Y + k->cb_b * Cb};
        for (int j = 0; j < 3; j++) out[3 * x + j] = (uint16_t)(v[j] <= 0 ? 0 : v[j] >= 1 ? 65535 : (int)(v[j] * 65535 + 0.5f));
    }
}

/* The 90th percentile of the histogram's n values, in reference whites (the upper edge of its bin). */
static double percentile90(const unsigned *hist, size_t n)
{
    size_t seen = 0, want = n - n / 10;
    int b = 0;
    while (b < BINS - 1 && (seen += hist[b]) < want) b++;
    const uint32_t bits = (uint32_t)(b + 1 + BIN_LO * 128) << 16;
    float v;
    memcpy(&v, &bits, sizeof v);
    return v;
}

int jm_hdr_read(jm_hdr *h, double exposure, jm_image *frame, double *bright, float **linear, bool *got)
{
    memset(frame, 0, sizeof *frame);
    if (linear) *linear = NULL;
    int rc = decode_next(h, got);
    if (rc || !*got) return rc;
    *got = false;
    const int w = h->fr->width, ht = h->fr->height, turned = h->rotation == 90 || h->rotation == 270;
    if ((!h->rgb || h->fr->format != h->format || w != h->width) && (rc = ycc_setup(h))) return rc;
    h->format = h->fr->format, h->width = w;
    if ((rc = jm_image_alloc(frame, turned ? ht : w, turned ? w : ht, 3))) return rc;
    const size_t N = (size_t)w * ht;
    float *lo = linear ? malloc(sizeof *lo * 3 * N) : NULL;
    if (linear && !lo) {
        jm_image_free(frame);
        return jm_nomem(h->path);
    }
    /* BT.2020 to BT.709 primaries, in linear light (ITU-R BT.2087) */
    static const float M[3][3] = {{1.660491f, -0.587641f, -0.072850f}, {-0.124550f, 1.132900f, -0.008349f}, {-0.018151f, -0.100579f, 1.118730f}};
    const ptrdiff_t S = (ptrdiff_t)frame->stride;
    memset(h->hist, 0, sizeof h->hist);
    const float e = (float)exposure;
    for (int y = 0; y < ht; y++) {
        /* where source pixel (0, y) lands in the upright frame, and the step from one x to the next */
        ptrdiff_t o, step;
        switch (h->rotation) {
        case 90: o = (ptrdiff_t)(ht - 1 - y) * 3, step = S; break;
        case 180: o = (ptrdiff_t)(ht - 1 - y) * S + (ptrdiff_t)(w - 1) * 3, step = -3; break;
        case 270: o = (ptrdiff_t)y * 3 + (ptrdiff_t)(w - 1) * S, step = -S; break;
        default: o = (ptrdiff_t)y * S, step = 3;
        }
        unsigned char *d = frame->data + o;
        rgb_row(h, y);
        const uint16_t *s = h->rgb;
        for (int x = 0; x < w; x++, s += 3, d += step) {
            const size_t px = (size_t)((d - frame->data) / 3); /* the upright pixel (the frame's stride is 3 x its width) */
            float l[3] = {h->lin[s[0]], h->lin[s[1]], h->lin[s[2]]}, m = 0;
            for (int c = 0; c < 3; c++) {
                float v = h->bt2020 ? M[c][0] * l[0] + M[c][1] * l[1] + M[c][2] * l[2] : l[c];
                v = v > 0 ? v : 0;
                m = v > m ? v : m;
                const float ev = v * e;
                d[2 - c] = h->enc[ev < 1 ? (int)(ev * ENC_N + 0.5f) : ENC_N];
                if (lo) lo[(size_t)(2 - c) * N + px] = v;
            }
            uint32_t bits;
            memcpy(&bits, &m, sizeof bits);
            const int b = (int)(bits >> 16) - BIN_LO * 128;
            h->hist[b < 0 ? 0 : b >= BINS ? BINS - 1 : b]++;
        }
    }
    if (bright) *bright = percentile90(h->hist, (size_t)w * ht);
    h->decoded++;
    if (linear) *linear = lo;
    *got = true;
    return JM_OK;
}
