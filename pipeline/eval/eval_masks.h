/* The measures behind jolimas eval: mask agreement statistics, the single-image threshold baseline,
 * and the PSNR of cleaned frames inside the true highlights. Private to eval.c. */
#ifndef JM_EVAL_MASKS_H
#define JM_EVAL_MASKS_H

#include "../../io/image.h"

#include <jansson.h>
#include <stddef.h>

#define BASELINE_T 230   /* whiteness threshold of the single-image baseline */
#define BASELINE_CLOSE 3
#define BASELINE_MIN_AREA 100
#define FOUND_AREA 200   /* a true highlight this large must be hit by the detector */
#define CLEAN_GROW 3     /* the hole of the inpainting baseline: the predicted mask grown like cleaned/ */

/* Per-frame agreement of a predicted (or detected) mask with a true one. */
typedef struct {
    double *iou, *prec, *rec, *cov, *area; /* area: predicted over true pixels, where the truth has >= 50 */
    int niou, nprec, nrec, ncov, narea, frames, empty_agree;
    int found, total, false_frames; /* detector-style counts (union masks only) */
} jm_mstats;

/* Squared errors inside the true highlights: [0] cleaned, [1] untouched, [2] plain inpainting;
 * n values (3 per pixel). */
typedef struct {
    double sse[3];
    long n;
} jm_psnr;

/* The median of v[0..n-1] (sorted in place), or JSON null for n = 0. */
json_t *jm_median_json(double *v, int n);

/* Room for n frames. */
int jm_mstats_init(jm_mstats *m, size_t n);

/* strong (may be NULL): pixels whose true radiance is >= 1, for coverage. */
void jm_mstats_add(jm_mstats *m, const unsigned char *p, const unsigned char *g, const unsigned char *strong, size_t N);

/* The medians and counts (with the detector counts if `detector`); frees m's arrays. */
json_t *jm_mstats_json(jm_mstats *m, int detector);

/* Detector-style counts: true highlights >= FOUND_AREA px hit, and whether a blob hits no truth. */
int jm_mstats_add_blobs(jm_mstats *m, const jm_image *pred, unsigned char *const *gl, int ngl, const unsigned char *uni);

/* The single-image baseline: whiteness (min of B, G, R) >= threshold, a closing of close_px,
 * components of at least min_area pixels; mask (width x height) gets 255 there. */
int jm_baseline_mask(const unsigned char *bgr, int width, int height, size_t stride, int threshold, int close_px, int min_area,
                     unsigned char *mask);

/* A mask file, or an all-zero mask when it is absent; NULL on a read error or a size mismatch. */
unsigned char *jm_eval_load_mask(const char *path, int W, int H, int required, int *rc);

/* Adds the squared differences of a and b inside `inside` to p->sse[which]. */
void jm_psnr_add(jm_psnr *p, int which, const jm_image *a, const jm_image *b, const unsigned char *inside);

/* PSNR in dB of 8-bit values, or JSON null. */
json_t *jm_psnr_json(double sse, long n);

/* Cleaned frames against the diffuse-only ground truth, inside the true highlight; the frame
 * itself and plain inpainting of the same hole as references. */
int jm_eval_cleaned(const char *ws, const char *gdir, const char *name, int gi, const unsigned char *uni, const unsigned char *pred,
                    int W, int H, jm_psnr *ps, int *nframes);

#endif
