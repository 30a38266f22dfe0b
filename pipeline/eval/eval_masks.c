#include "eval_masks.h"

#include "../../core/numeric.h"
#include "../../core/status.h"
#include "../../io/cv.h"
#include "../../io/fs.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

json_t *jm_median_json(double *v, int n)
{
    if (n <= 0) return json_null();
    return json_real(jm_median(v, (size_t)n));
}


int jm_mstats_init(jm_mstats *m, size_t n)
{
    memset(m, 0, sizeof *m);
    m->iou = malloc(5 * (n ? n : 1) * sizeof(double));
    if (!m->iou) return jm_nomem("eval");
    m->prec = m->iou + n, m->rec = m->prec + n, m->cov = m->rec + n, m->area = m->cov + n;
    return JM_OK;
}

/* strong (may be NULL): pixels whose true radiance is >= 1, for coverage. */
void jm_mstats_add(jm_mstats *m, const unsigned char *p, const unsigned char *g, const unsigned char *strong, size_t N)
{
    long tp = 0, np = 0, ng = 0, ns = 0, hs = 0;
    for (size_t q = 0; q < N; q++) {
        tp += p[q] && g[q], np += p[q] != 0, ng += g[q] != 0;
        if (strong) ns += strong[q] != 0, hs += strong[q] && p[q];
    }
    m->frames++;
    if (np + ng - tp == 0) m->empty_agree++;
    else m->iou[m->niou++] = (double)tp / (double)(np + ng - tp);
    if (np) m->prec[m->nprec++] = (double)tp / (double)np;
    if (ng) m->rec[m->nrec++] = (double)tp / (double)ng;
    if (ns) m->cov[m->ncov++] = (double)hs / (double)ns;
    if (ng >= 50) m->area[m->narea++] = (double)np / (double)ng;
}

json_t *jm_mstats_json(jm_mstats *m, int detector)
{
    json_t *o = json_object();
    json_object_set_new(o, "frames", json_integer(m->frames));
    json_object_set_new(o, "frames_both_empty", json_integer(m->empty_agree));
    json_object_set_new(o, "iou_median", jm_median_json(m->iou, m->niou));
    json_object_set_new(o, "precision_median", jm_median_json(m->prec, m->nprec));
    json_object_set_new(o, "recall_median", jm_median_json(m->rec, m->nrec));
    json_object_set_new(o, "area_ratio_median", jm_median_json(m->area, m->narea));
    if (m->ncov) json_object_set_new(o, "coverage_radiance1_median", jm_median_json(m->cov, m->ncov));
    if (detector) {
        json_object_set_new(o, "highlights_found", json_integer(m->found));
        json_object_set_new(o, "highlights_total", json_integer(m->total));
        json_object_set_new(o, "frames_with_false_blob", json_integer(m->false_frames));
    }
    free(m->iou);
    m->iou = NULL;
    return o;
}

/* Detector-style counts: true highlights >= FOUND_AREA px hit, and whether a blob hits no truth. */
int jm_mstats_add_blobs(jm_mstats *m, const jm_image *pred, unsigned char *const *gl, int ngl, const unsigned char *uni)
{
    size_t N = (size_t)pred->width * pred->height;
    for (int l = 0; l < ngl; l++) {
        long area = 0, hit = 0;
        for (size_t q = 0; q < N; q++) area += gl[l][q] != 0, hit += gl[l][q] && pred->data[q];
        if (area >= FOUND_AREA) m->total++, m->found += hit > 0;
    }
    int *lab, nlab, rc = jm_cv_components(pred, 8, &lab, &nlab);
    if (rc) return rc;
    unsigned char *hits = calloc((size_t)nlab + 1, 1);
    if (!hits) { free(lab); return jm_nomem("eval"); }
    for (size_t q = 0; q < N; q++)
        if (lab[q] && uni[q]) hits[lab[q]] = 1;
    int outside = 0;
    for (int k = 1; k < nlab; k++) outside |= !hits[k];
    m->false_frames += outside;
    free(hits);
    free(lab);
    return JM_OK;
}

/* The single-image baseline: whiteness (min of B, G, R) >= threshold, a closing of close_px,
 * components of at least min_area pixels; mask (width x height) gets 255 there. */
int jm_baseline_mask(const unsigned char *bgr, int width, int height, size_t stride, int threshold, int close_px, int min_area,
                         unsigned char *mask)
{
    jm_image m = {width, height, 1, (size_t)width, mask};
    for (int y = 0; y < height; y++)
        for (int x = 0; x < width; x++) {
            const unsigned char *p = bgr + (size_t)y * stride + 3 * (size_t)x;
            int mn = p[0] < p[1] ? p[0] : p[1];
            if (p[2] < mn) mn = p[2];
            mask[(size_t)y * width + x] = mn >= threshold ? 255 : 0;
        }
    int *lab, n, rc = jm_cv_close(&m, close_px);
    if (!rc) rc = jm_cv_components(&m, 8, &lab, &n);
    if (rc) return rc;
    long *area = calloc((size_t)n + 1, sizeof *area);
    if (!area) { free(lab); return jm_nomem("eval"); }
    size_t N = (size_t)width * height;
    for (size_t q = 0; q < N; q++) area[lab[q]]++;
    for (size_t q = 0; q < N; q++) mask[q] = lab[q] && area[lab[q]] >= min_area ? 255 : 0;
    free(area);
    free(lab);
    return JM_OK;
}

/* A mask file, or an all-zero mask when it is absent; NULL on a read error or a size mismatch. */
unsigned char *jm_eval_load_mask(const char *path, int W, int H, int required, int *rc)
{
    unsigned char *m = calloc((size_t)W * H, 1);
    if (!m) { *rc = jm_nomem("eval"); return NULL; }
    if (!jm_is_file(path)) {
        if (required) { free(m); m = NULL, *rc = jm_fail(JM_ERR_INPUT, "%s: missing", path); }
        return m;
    }
    jm_image im;
    if ((*rc = jm_image_read(path, 1, 0, &im))) { free(m); return NULL; }
    if (im.width != W || im.height != H) {
        *rc = jm_fail(JM_ERR_INPUT, "%s: %dx%d, expected %dx%d", path, im.width, im.height, W, H);
        free(m), m = NULL;
    } else {
        for (int y = 0; y < H; y++) memcpy(m + (size_t)y * W, im.data + (size_t)y * im.stride, (size_t)W);
    }
    jm_image_free(&im);
    return m;
}


void jm_psnr_add(jm_psnr *p, int which, const jm_image *a, const jm_image *b, const unsigned char *inside)
{
    for (size_t q = 0; q < (size_t)a->width * a->height; q++) {
        if (!inside[q]) continue;
        for (int c = 0; c < 3; c++) {
            double d = (double)a->data[3 * q + c] - (double)b->data[3 * q + c];
            p->sse[which] += d * d;
        }
        if (which == 0) p->n += 3;
    }
}

json_t *jm_psnr_json(double sse, long n)
{
    return n && sse > 0 ? json_real(10 * log10(255.0 * 255.0 * (double)n / sse)) : json_null();
}

/* Cleaned frames against the diffuse-only ground truth, inside the true highlight; the frame
 * itself and plain inpainting of the same hole as references. */
int jm_eval_cleaned(const char *ws, const char *gdir, const char *name, int gi, const unsigned char *uni, const unsigned char *pred,
                    int W, int H, jm_psnr *ps, int *nframes)
{
    char p[4200], cp[4200], stem[1024];
    jm_path_stem(stem, sizeof stem, name);
    int rc = jm_path_fmt(p, sizeof p, "%s/diffuse_%04d.png", gdir, gi + 1);
    if (!rc) rc = jm_path_fmt(cp, sizeof cp, "%s/cleaned/%s.png", ws, stem);
    if (rc || !jm_is_file(p) || !jm_is_file(cp)) return rc;
    jm_image dif = {0}, cl = {0}, im = {0}, ip = {0}, hole = {0};
    rc = jm_image_read(p, 3, 0, &dif);
    if (!rc) rc = jm_image_read(cp, 3, 0, &cl);
    if (!rc) rc = jm_path_fmt(p, sizeof p, "%s/images/%s", ws, name);
    if (!rc) rc = jm_image_read(p, 3, 0, &im);
    if (!rc && (dif.width != W || dif.height != H || cl.width != W || cl.height != H || im.width != W || im.height != H))
        rc = jm_fail(JM_ERR_INPUT, "%s: frame %d: diffuse, cleaned and frame sizes differ", gdir, gi + 1);
    if (!rc) rc = jm_image_alloc(&hole, W, H, 1);
    if (!rc) {
        memcpy(hole.data, pred, (size_t)W * H);
        rc = jm_cv_dilate(&hole, CLEAN_GROW);
    }
    if (!rc) rc = jm_cv_inpaint(&im, &hole, 5, &ip);
    if (!rc) {
        jm_psnr_add(ps, 0, &cl, &dif, uni);
        jm_psnr_add(ps, 1, &im, &dif, uni);
        jm_psnr_add(ps, 2, &ip, &dif, uni);
        (*nframes)++;
    }
    jm_image_free(&dif), jm_image_free(&cl), jm_image_free(&im), jm_image_free(&ip), jm_image_free(&hole);
    return rc;
}

