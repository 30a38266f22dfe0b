#include "stream.h"

#include "../core/numeric.h"
#include "../core/status.h"

#include <libavformat/avformat.h>
#include <libavutil/pixdesc.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* JM_FOCAL_35MM_KEY in m: its leading number, 0 when absent or not a plausible length. */
static double focal_35mm(const AVDictionary *m)
{
    const AVDictionaryEntry *e = av_dict_get(m, JM_FOCAL_35MM_KEY, NULL, 0);
    char *end;
    double f = e ? strtod(e->value, &end) : 0;
    return e && end != e->value && f >= 1 && f <= 1000 ? f : 0;
}

void jm_stream_info_free(jm_stream_info *s)
{
    free(s->times);
    memset(s, 0, sizeof *s);
}

int jm_stream_probe(const char *path, jm_stream_info *s)
{
    memset(s, 0, sizeof *s);
    av_log_set_level(AV_LOG_QUIET);
    AVFormatContext *fc = NULL;
    if (avformat_open_input(&fc, path, NULL, NULL) < 0) return jm_fail(JM_ERR_INPUT, "%s: cannot open video (corrupt, empty or unsupported)", path);
    int rc = avformat_find_stream_info(fc, NULL) < 0 ? jm_fail(JM_ERR_INPUT, "%s: cannot read the video's streams", path) : JM_OK;
    const int vs = rc ? -1 : av_find_best_stream(fc, AVMEDIA_TYPE_VIDEO, -1, -1, NULL, 0);
    if (!rc && vs < 0) rc = jm_fail(JM_ERR_INPUT, "%s: no video stream", path);
    AVPacket *pkt = rc ? NULL : av_packet_alloc();
    if (!rc && !pkt) rc = jm_nomem(path);
    size_t cap = 0;
    int64_t *pts = NULL;
    while (!rc && av_read_frame(fc, pkt) >= 0) {
        if (pkt->stream_index == vs && !(pkt->flags & AV_PKT_FLAG_DISCARD)) {
            if (s->n == cap) {
                int64_t *np = realloc(pts, sizeof *pts * (cap = cap ? 2 * cap : 1024));
                if (!np) rc = jm_nomem(path);
                else pts = np;
            }
            if (!rc) pts[s->n++] = pkt->pts != AV_NOPTS_VALUE ? pkt->pts : pkt->dts;
        }
        av_packet_unref(pkt);
    }
    if (!rc) {
        const AVStream *st = fc->streams[vs];
        const AVCodecParameters *cp = st->codecpar;
        const AVPixFmtDescriptor *d = av_pix_fmt_desc_get((enum AVPixelFormat)cp->format);
        snprintf(s->pix_fmt, sizeof s->pix_fmt, "%s", d ? d->name : "unknown");
        s->bits = d ? d->comp[0].depth : 8;
        const char *trc = av_color_transfer_name(cp->color_trc);
        snprintf(s->transfer, sizeof s->transfer, "%s", trc && cp->color_trc != AVCOL_TRC_UNSPECIFIED ? trc : "unknown");
        s->hdr = cp->color_trc == AVCOL_TRC_SMPTE2084 || cp->color_trc == AVCOL_TRC_ARIB_STD_B67;
        s->focal_35mm = focal_35mm(st->metadata);
        if (!s->focal_35mm) s->focal_35mm = focal_35mm(fc->metadata);
        /* presentation order; a missing timestamp (AV_NOPTS_VALUE, the smallest int64) sorts first and
         * makes the times unusable */
        qsort(pts, s->n, sizeof *pts, jm_cmp_int64);
        if (s->n && pts[0] == AV_NOPTS_VALUE) s->n = 0;
        s->times = malloc(sizeof *s->times * (s->n ? s->n : 1));
        if (!s->times) rc = jm_nomem(path);
        const double tb = av_q2d(st->time_base);
        for (size_t i = 0; i < s->n && !rc; i++) s->times[i] = (double)(pts[i] - pts[0]) * tb;
    }
    free(pts);
    av_packet_free(&pkt);
    avformat_close_input(&fc);
    if (rc) jm_stream_info_free(s);
    return rc;
}
