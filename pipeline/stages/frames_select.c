/* The pure part of the frames stage: which decoded video frames to keep (no OpenCV). */
#include "frames.h"

#include "../../core/numeric.h"
#include "../../core/status.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int jm_frames_select(size_t n, const double *sharp, const unsigned char *thumbs, int tw, int th,
                     const jm_frames_opts *o, unsigned char *keep, size_t *kept_out)
{
    memset(keep, 0, n);
    *kept_out = 0;
    if (!n) return JM_OK;
    size_t stride = o->stride > 0 ? (size_t)o->stride : (size_t)fmax(1.0, floor((double)n / o->target_count));
    /* candidates: sharpest frame of each window */
    size_t *cand = malloc((n / stride + 1) * sizeof *cand), nc = 0;
    double *nb = malloc((2 * (size_t)o->sharpness_window + 1) * sizeof *nb);
    if (!cand || !nb) {
        free(cand), free(nb);
        return jm_nomem("frames");
    }
    for (size_t s = 0; s < n; s += stride) {
        size_t best = s;
        for (size_t i = s; i < s + stride && i < n; i++)
            if (sharp[i] > sharp[best]) best = i;
        cand[nc++] = best;
    }
    size_t kept = 0;
    const unsigned char *last = NULL;
    for (size_t c = 0; c < nc; c++) {
        size_t i = cand[c];
        if (o->sharpness_window > 0) {
            size_t m = 0;
            for (long k = (long)c - o->sharpness_window; k <= (long)c + o->sharpness_window; k++)
                if (k >= 0 && k < (long)nc && k != (long)c) nb[m++] = sharp[cand[k]];
            if (m) {
                double med = jm_median(nb, m);
                if (sharp[i] < o->min_sharpness * med) continue;
            }
        }
        const unsigned char *t = thumbs + i * (size_t)tw * th;
        if (last) {
            double diff = 0;
            for (int k = 0; k < tw * th; k++) diff += abs((int)t[k] - (int)last[k]);
            if (diff / (tw * th) < o->duplicate_diff) continue;
        }
        keep[i] = 1;
        last = t;
        kept++;
    }
    free(nb);
    free(cand);
    *kept_out = kept;
    return JM_OK;
}
