/* jolimas eval: poses, plane, lights, masks and cleaned images of a workspace against ground truth. */
#include "eval.h"

#include "../core/numeric.h"
#include "../io/cv.h"
#include "../io/fs.h"
#include "../io/json.h"
#include "../sfm/align.h"
#include "../sfm/camera.h"
#include "../specular/quadric.h"
#include "scene.h"
#include "../core/status.h"
#include "lightsfile.h"
#include "workspace.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define BASELINE_T 230   /* whiteness threshold of the single-image baseline */
#define BASELINE_CLOSE 3
#define BASELINE_MIN_AREA 100
#define FOUND_AREA 200   /* a true highlight this large must be hit by the detector */
#define CLEAN_GROW 3     /* the hole of the inpainting baseline: the predicted mask grown like cleaned/ */

static json_t *median_json(double *v, int n)
{
    if (n <= 0) return json_null();
    return json_real(jm_median(v, (size_t)n));
}

/* Per-frame agreement of a predicted (or detected) mask with a true one. */
typedef struct {
    double *iou, *prec, *rec, *cov;
    int niou, nprec, nrec, ncov, frames, empty_agree;
    int found, total, false_frames; /* detector-style counts (union masks only) */
} mstats;

static int ms_init(mstats *m, size_t n)
{
    memset(m, 0, sizeof *m);
    m->iou = malloc(4 * (n ? n : 1) * sizeof(double));
    if (!m->iou) return jm_fail(JM_ERR_NOMEM, "eval: out of memory");
    m->prec = m->iou + n, m->rec = m->prec + n, m->cov = m->rec + n;
    return JM_OK;
}

/* strong (may be NULL): pixels whose true radiance is >= 1, for coverage. */
static void ms_add(mstats *m, const unsigned char *p, const unsigned char *g, const unsigned char *strong, size_t N)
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
}

static json_t *ms_json(mstats *m, int detector)
{
    json_t *o = json_object();
    json_object_set_new(o, "frames", json_integer(m->frames));
    json_object_set_new(o, "frames_both_empty", json_integer(m->empty_agree));
    json_object_set_new(o, "iou_median", median_json(m->iou, m->niou));
    json_object_set_new(o, "precision_median", median_json(m->prec, m->nprec));
    json_object_set_new(o, "recall_median", median_json(m->rec, m->nrec));
    if (m->ncov) json_object_set_new(o, "coverage_radiance1_median", median_json(m->cov, m->ncov));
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
static int ms_add_blobs(mstats *m, const jm_image *pred, unsigned char *const *gl, int ngl, const unsigned char *uni)
{
    size_t N = (size_t)pred->width * pred->height;
    for (int l = 0; l < ngl; l++) {
        long area = 0, hit = 0;
        for (size_t q = 0; q < N; q++) area += gl[l][q] != 0, hit += gl[l][q] && pred->data[q];
        if (area >= FOUND_AREA) m->total++, m->found += hit > 0;
    }
    int *lab, nlab, rc = jm_cv_components(pred, &lab, &nlab);
    if (rc) return rc;
    unsigned char *hits = calloc((size_t)nlab + 1, 1);
    if (!hits) { free(lab); return jm_fail(JM_ERR_NOMEM, "eval: out of memory"); }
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
static int baseline_mask(const unsigned char *bgr, int width, int height, size_t stride, int threshold, int close_px, int min_area,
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
    if (!rc) rc = jm_cv_components(&m, &lab, &n);
    if (rc) return rc;
    long *area = calloc((size_t)n + 1, sizeof *area);
    if (!area) { free(lab); return jm_fail(JM_ERR_NOMEM, "eval: out of memory"); }
    size_t N = (size_t)width * height;
    for (size_t q = 0; q < N; q++) area[lab[q]]++;
    for (size_t q = 0; q < N; q++) mask[q] = lab[q] && area[lab[q]] >= min_area ? 255 : 0;
    free(area);
    free(lab);
    return JM_OK;
}

/* A mask file, or an all-zero mask when it is absent; NULL on a read error or a size mismatch. */
static unsigned char *load_mask(const char *path, int W, int H, int required, int *rc)
{
    unsigned char *m = calloc((size_t)W * H, 1);
    if (!m) { *rc = jm_fail(JM_ERR_NOMEM, "eval: out of memory"); return NULL; }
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

typedef struct {
    double sse[3];
    long n;
} psnr_t;

static void psnr_add(psnr_t *p, int which, const jm_image *a, const jm_image *b, const unsigned char *inside)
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

static json_t *psnr_json(double sse, long n)
{
    return n && sse > 0 ? json_real(10 * log10(255.0 * 255.0 * (double)n / sse)) : json_null();
}

/* Cleaned frames against the diffuse-only ground truth, inside the true highlight; the frame
 * itself and plain inpainting of the same hole as references. */
static int eval_cleaned(const char *ws, const char *gdir, const char *name, int gi, const unsigned char *uni, const unsigned char *pred,
                        int W, int H, psnr_t *ps, int *nframes)
{
    char p[4200], stem[1024];
    jm_path_stem(stem, sizeof stem, name);
    snprintf(p, sizeof p, "%s/diffuse_%04d.png", gdir, gi + 1);
    char cp[4200];
    snprintf(cp, sizeof cp, "%s/cleaned/%s.png", ws, stem);
    if (!jm_is_file(p) || !jm_is_file(cp)) return JM_OK;
    jm_image dif = {0}, cl = {0}, im = {0}, ip = {0}, hole = {0};
    int rc = jm_image_read(p, 3, 0, &dif);
    if (!rc) rc = jm_image_read(cp, 3, 0, &cl);
    snprintf(p, sizeof p, "%s/images/%s", ws, name);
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
        psnr_add(ps, 0, &cl, &dif, uni);
        psnr_add(ps, 1, &im, &dif, uni);
        psnr_add(ps, 2, &ip, &dif, uni);
        (*nframes)++;
    }
    jm_image_free(&dif), jm_image_free(&cl), jm_image_free(&im), jm_image_free(&ip), jm_image_free(&hole);
    return rc;
}

/* The ground truth's frame for workspace frame i: same image name, else its source index. */
static int gt_frame(json_t *gframes, json_t *wsframe, const char *name)
{
    for (size_t k = 0; k < json_array_size(gframes); k++) {
        const char *gn = json_string_value(json_object_get(json_array_get(gframes, k), "name"));
        if (gn && !strcmp(gn, name)) return (int)k;
    }
    json_t *si = json_object_get(wsframe, "source_index");
    long v = json_is_integer(si) ? (long)json_integer_value(si) : -1;
    return v >= 0 && (size_t)v < json_array_size(gframes) ? (int)v : -1;
}

static double rot_err_deg(const double Rc[9], const double A[9], const double Rg[9])
{
    /* Rg ~ Rc A^T (world rotation A maps COLMAP to truth): angle of Rg^T Rc A^T */
    double tr = 0;
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) {
            double v = 0;
            for (int k = 0; k < 3; k++) v += Rc[3 * a + k] * A[3 * b + k];
            tr += Rg[3 * a + b] * v;
        }
    return acos(fmax(-1, fmin(1, (tr - 1) / 2))) * 180 / M_PI;
}

int jm_eval(const char *ws, const char *gt, json_t **out)
{
    *out = NULL;
    char gdir[4096], p[4200];
    snprintf(gdir, sizeof gdir, "%s/gt", gt);
    snprintf(p, sizeof p, "%s/scene.json", gdir);
    if (!jm_is_file(p)) snprintf(gdir, sizeof gdir, "%s", gt), snprintf(p, sizeof p, "%s/scene.json", gdir);
    json_t *gs = NULL, *wf = NULL, *r = NULL;
    jm_scene s;
    int rc = jm_json_load(p, &gs);
    if (rc) return rc;
    json_t *gframes = json_object_get(gs, "frames"), *glights = json_object_get(gs, "lights");
    const int ngl = (int)json_array_size(glights);
    if (!json_is_array(gframes) || !json_array_size(gframes) || ngl > JM_MAX_LIGHTS) {
        json_decref(gs);
        return jm_fail(JM_ERR_INPUT, "%s: no frames, or more than %d lights", p, JM_MAX_LIGHTS);
    }
    if ((rc = jm_scene_load(ws, 0, &s))) { json_decref(gs); return rc; }
    const int W = s.width, H = s.height;
    const size_t N = (size_t)W * H, n = s.n;
    int *gi = malloc((n ? n : 1) * sizeof *gi);
    double *A = malloc(6 * (n ? n : 1) * sizeof(double)), *B = A ? A + 3 * n : NULL, *ce = malloc(2 * (n ? n : 1) * sizeof(double));
    double *re = ce ? ce + n : NULL;
    jm_lights L = {0};
    unsigned char *gl[JM_MAX_LIGHTS] = {0}, *sp[JM_MAX_LIGHTS] = {0}, *uni = malloc(N), *pu = NULL, *base = malloc(N);
    mstats ms_det = {0}, ms_pu = {0}, ms_base = {0}, ms_l[JM_MAX_LIGHTS][2];
    memset(ms_l, 0, sizeof ms_l);
    if (!gi || !A || !ce || !uni || !base) { rc = jm_fail(JM_ERR_NOMEM, "eval: out of memory"); goto out; }
    jm_ws_path(p, sizeof p, ws, "frames.json");
    if ((rc = jm_json_load(p, &wf))) goto out;
    jm_ws_path(p, sizeof p, ws, "lights.json");
    if ((rc = jm_lights_load(p, n, &L))) goto out;
    r = json_object();

    /* poses: similarity from the COLMAP camera centres to the true ones */
    size_t m = 0, nmatched = 0;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < n; i++) {
        gi[i] = gt_frame(gframes, json_array_get(json_object_get(wf, "frames"), i), s.frames[i].name);
        if (gi[i] < 0) continue;
        nmatched++;
        double C[3];
        if (jm_json_get_darray(json_object_get(json_array_get(gframes, (size_t)gi[i]), "C"), C, 3)) {
            rc = jm_fail(JM_ERR_INPUT, "%s/scene.json: frame %d: no camera centre C", gdir, gi[i] + 1);
            goto out;
        }
        for (int k = 0; k < 3; k++) lo[k] = fmin(lo[k], C[k]), hi[k] = fmax(hi[k], C[k]);
        if (!s.frames[i].registered) continue;
        memcpy(A + 3 * m, s.frames[i].C, sizeof C);
        memcpy(B + 3 * m, C, sizeof C);
        m++;
    }
    double sc = 1, Ra[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, ta[3] = {0};
    if (m < 3 || jm_similarity_align(A, B, m, &sc, Ra, ta)) {
        rc = jm_fail(JM_ERR_GEOMETRY, "%s: %zu registered frames match the ground truth; need 3 to align", ws, m);
        goto out;
    }
    size_t k2 = 0;
    for (size_t i = 0; i < n; i++) {
        if (gi[i] < 0 || !s.frames[i].registered) continue;
        json_t *gf = json_array_get(gframes, (size_t)gi[i]), *Rj = json_object_get(gf, "R_w2c");
        double y[3], Rg[9];
        jm_similarity_apply(sc, Ra, ta, s.frames[i].C, y);
        ce[k2] = sqrt(pow(y[0] - B[3 * k2], 2) + pow(y[1] - B[3 * k2 + 1], 2) + pow(y[2] - B[3 * k2 + 2], 2));
        for (int row = 0; row < 3; row++)
            if (jm_json_get_darray(json_array_get(Rj, (size_t)row), Rg + 3 * row, 3)) {
                rc = jm_fail(JM_ERR_INPUT, "%s/scene.json: frame %d: no rotation R_w2c", gdir, gi[i] + 1);
                goto out;
            }
        re[k2] = rot_err_deg(s.frames[i].R, Ra, Rg);
        k2++;
    }
    double extent = sqrt(pow(hi[0] - lo[0], 2) + pow(hi[1] - lo[1], 2) + pow(hi[2] - lo[2], 2));
    json_t *po = json_object();
    json_object_set_new(po, "registered", json_integer((json_int_t)m));
    json_object_set_new(po, "frames", json_integer((json_int_t)nmatched));
    json_object_set_new(po, "scale", json_real(sc));
    json_object_set_new(po, "extent_m", json_real(extent));
    json_t *cm = median_json(ce, (int)m);
    json_object_set_new(po, "centre_error_pct_of_extent", json_real(100 * json_real_value(cm) / extent));
    json_object_set_new(po, "centre_error_median_m", cm);
    json_object_set_new(po, "rotation_error_median_deg", median_json(re, (int)m));
    json_object_set_new(po, "centre_error_max_m", json_real(ce[m - 1]));
    json_object_set_new(po, "rotation_error_max_deg", json_real(re[m - 1]));
    json_object_set_new(r, "poses", po);

    /* plane normal, the truth's oriented towards its cameras */
    double gp[4] = {0, 0, 1, 0}, nw[3];
    jm_json_get_darray(json_object_get(gs, "plane"), gp, 4);
    double gn = sqrt(gp[0] * gp[0] + gp[1] * gp[1] + gp[2] * gp[2]), side = 0;
    for (size_t k = 0; k < m; k++) side += gp[0] * B[3 * k] + gp[1] * B[3 * k + 1] + gp[2] * B[3 * k + 2] + gp[3];
    for (int row = 0; row < 3; row++) nw[row] = Ra[3 * row] * s.plane.n[0] + Ra[3 * row + 1] * s.plane.n[1] + Ra[3 * row + 2] * s.plane.n[2];
    double dot = (nw[0] * gp[0] + nw[1] * gp[1] + nw[2] * gp[2]) / gn * (side < 0 ? -1 : 1);
    json_object_set_new(r, "plane_normal_error_deg", json_real(acos(fmax(-1, fmin(1, dot))) * 180 / M_PI));

    /* lights: each true light takes the nearest free reconstructed one (closest pairs first) */
    int match[JM_MAX_LIGHTS], taken[JM_MAX_LIGHTS] = {0};
    double err[JM_MAX_LIGHTS];
    for (int l = 0; l < ngl; l++) match[l] = -1, err[l] = INFINITY;
    for (int round = 0; round < ngl; round++) {
        double best = INFINITY;
        int bl = -1, bk = -1;
        for (int l = 0; l < ngl; l++) {
            if (match[l] >= 0) continue;
            double tl[3];
            if (jm_json_get_darray(json_object_get(json_array_get(glights, (size_t)l), "position"), tl, 3)) {
                rc = jm_fail(JM_ERR_INPUT, "%s/scene.json: light %d: no position", gdir, l);
                goto out;
            }
            for (int k = 0; k < L.n; k++) {
                double y[3];
                jm_ellipsoid el;
                if (taken[k] || jm_dual_to_ellipsoid(L.Q + 16 * k, &el)) continue;
                jm_similarity_apply(sc, Ra, ta, el.center, y);
                double e = sqrt(pow(y[0] - tl[0], 2) + pow(y[1] - tl[1], 2) + pow(y[2] - tl[2], 2));
                if (e < best) best = e, bl = l, bk = k;
            }
        }
        if (bl < 0) break;
        match[bl] = bk, err[bl] = best, taken[bk] = 1;
    }

    /* masks, frame by frame */
    if ((rc = ms_init(&ms_det, n)) || (rc = ms_init(&ms_pu, n)) || (rc = ms_init(&ms_base, n))) goto out;
    for (int l = 0; l < ngl; l++)
        if ((rc = ms_init(&ms_l[l][0], n)) || (rc = ms_init(&ms_l[l][1], n))) goto out;
    int state_ok[JM_MAX_LIGHTS] = {0}, state_n[JM_MAX_LIGHTS] = {0}, nclean = 0;
    psnr_t ps = {{0}, 0};
    for (size_t i = 0; i < n && !rc; i++) {
        if (gi[i] < 0) continue;
        const char *name = s.frames[i].name;
        char stem[1024];
        jm_path_stem(stem, sizeof stem, name);
        json_t *on = json_object_get(json_array_get(gframes, (size_t)gi[i]), "lights_on");
        memset(uni, 0, N);
        for (int l = 0; l < ngl && !rc; l++) {
            free(gl[l]), free(sp[l]);
            gl[l] = sp[l] = NULL;
            snprintf(p, sizeof p, "%s/mask_L%d_%04d.png", gdir, l, gi[i] + 1);
            if (!(gl[l] = load_mask(p, W, H, 1, &rc))) break;
            snprintf(p, sizeof p, "%s/spec_L%d_%04d.png", gdir, l, gi[i] + 1);
            if (!(sp[l] = load_mask(p, W, H, 0, &rc))) break;
            for (size_t q = 0; q < N; q++) uni[q] |= gl[l][q], sp[l][q] = sp[l][q] >= 4; /* 16-bit read as 8: >= 4 is radiance >= 1.024 */
            if (match[l] < 0) continue;
            int k = match[l];
            snprintf(p, sizeof p, "%s/masks/light_%d/%s.png", ws, k, stem);
            unsigned char *pm = load_mask(p, W, H, 1, &rc);
            if (!pm) break;
            ms_add(&ms_l[l][isnan(L.fit_iou[k][i]) ? 1 : 0], pm, gl[l], sp[l], N);
            free(pm);
            int truth = on ? json_is_true(json_array_get(on, (size_t)l)) : 1;
            state_ok[l] += truth == (L.state[k][i] == JM_LIGHT_ON), state_n[l]++;
        }
        if (rc) break;
        jm_image im = {0};
        snprintf(p, sizeof p, "%s/detect/%s.png", ws, stem);
        unsigned char *dm = load_mask(p, W, H, 1, &rc);
        if (!dm) break;
        jm_image dim = {W, H, 1, (size_t)W, dm};
        ms_add(&ms_det, dm, uni, NULL, N);
        rc = ms_add_blobs(&ms_det, &dim, gl, ngl, uni);
        free(dm);
        free(pu);
        pu = NULL;
        snprintf(p, sizeof p, "%s/masks/%s.png", ws, stem);
        if (!rc && (pu = load_mask(p, W, H, 1, &rc))) ms_add(&ms_pu, pu, uni, NULL, N);
        snprintf(p, sizeof p, "%s/images/%s", ws, name);
        if (!rc) rc = jm_image_read(p, 3, 0, &im);
        if (!rc && (im.width != W || im.height != H)) rc = jm_fail(JM_ERR_INPUT, "%s: not %dx%d", p, W, H);
        if (!rc) rc = baseline_mask(im.data, W, H, im.stride, BASELINE_T, BASELINE_CLOSE, BASELINE_MIN_AREA, base);
        jm_image_free(&im);
        if (!rc) {
            jm_image bim = {W, H, 1, (size_t)W, base};
            ms_add(&ms_base, base, uni, NULL, N);
            rc = ms_add_blobs(&ms_base, &bim, gl, ngl, uni);
        }
        if (!rc) rc = eval_cleaned(ws, gdir, name, gi[i], uni, pu, W, H, &ps, &nclean);
    }
    if (rc) goto out;
    json_t *lo_ = json_object(), *per = json_array();
    json_object_set_new(lo_, "reconstructed", json_integer(L.n));
    json_object_set_new(lo_, "truth", json_integer(ngl));
    for (int l = 0; l < ngl; l++) {
        json_t *o = json_object();
        json_object_set_new(o, "truth", json_integer(l));
        json_object_set_new(o, "kind", json_copy(json_object_get(json_array_get(glights, (size_t)l), "kind")));
        json_object_set_new(o, "light", match[l] >= 0 ? json_integer(match[l]) : json_null());
        json_object_set_new(o, "centre_error_m", match[l] >= 0 ? json_real(err[l]) : json_null());
        json_object_set_new(o, "state_correct", json_integer(state_ok[l]));
        json_object_set_new(o, "state_frames", json_integer(state_n[l]));
        json_object_set_new(o, "fit", ms_json(&ms_l[l][0], 0));
        json_object_set_new(o, "unfitted", ms_json(&ms_l[l][1], 0));
        json_array_append_new(per, o);
    }
    json_object_set_new(lo_, "per_light", per);
    json_object_set_new(r, "lights", lo_);
    json_object_set_new(r, "detect", ms_json(&ms_det, 1));
    json_object_set_new(r, "predict", ms_json(&ms_pu, 0));
    json_object_set_new(r, "baseline", ms_json(&ms_base, 1));
    json_t *cl = json_object();
    json_object_set_new(cl, "frames", json_integer(nclean));
    json_object_set_new(cl, "psnr_cleaned_db", psnr_json(ps.sse[0], ps.n));
    json_object_set_new(cl, "psnr_untouched_db", psnr_json(ps.sse[1], ps.n));
    json_object_set_new(cl, "psnr_inpaint_db", psnr_json(ps.sse[2], ps.n));
    json_object_set_new(r, "cleaned", cl);
out:
    free(ms_det.iou), free(ms_pu.iou), free(ms_base.iou);
    for (int l = 0; l < JM_MAX_LIGHTS; l++) free(ms_l[l][0].iou), free(ms_l[l][1].iou);
    for (int l = 0; l < JM_MAX_LIGHTS; l++) free(gl[l]), free(sp[l]);
    free(uni), free(pu), free(base), free(gi), free(A), free(ce);
    jm_lights_free(&L);
    json_decref(wf), json_decref(gs);
    jm_scene_free(&s);
    if (rc) json_decref(r);
    else *out = r;
    return rc;
}

static void print_masks(FILE *f, const char *label, const json_t *o)
{
    fprintf(f, "  %-22s IoU %.3f  precision %.3f  recall %.3f  (%d frames, %d both empty)", label, jm_json_num(o, "iou_median"), jm_json_num(o, "precision_median"),
            jm_json_num(o, "recall_median"), (int)jm_json_num(o, "frames"), (int)jm_json_num(o, "frames_both_empty"));
    if (json_object_get(o, "coverage_radiance1_median")) fprintf(f, "  coverage(radiance>=1) %.3f", jm_json_num(o, "coverage_radiance1_median"));
    if (json_object_get(o, "highlights_total"))
        fprintf(f, "  found %d/%d  frames with a false blob %d", (int)jm_json_num(o, "highlights_found"), (int)jm_json_num(o, "highlights_total"),
                (int)jm_json_num(o, "frames_with_false_blob"));
    fputc('\n', f);
}

void jm_eval_print(FILE *f, const json_t *r)
{
    fprintf(f, "poses      %d/%d registered; centre error median %.2f mm (%.3f%% of %.2f m); rotation median %.3f deg, max %.3f deg\n",
            (int)jm_json_num(r, "poses.registered"), (int)jm_json_num(r, "poses.frames"), 1000 * jm_json_num(r, "poses.centre_error_median_m"),
            jm_json_num(r, "poses.centre_error_pct_of_extent"), jm_json_num(r, "poses.extent_m"), jm_json_num(r, "poses.rotation_error_median_deg"),
            jm_json_num(r, "poses.rotation_error_max_deg"));
    fprintf(f, "plane      normal error %.3f deg\n", jm_json_num(r, "plane_normal_error_deg"));
    fprintf(f, "lights     %d reconstructed, %d true\n", (int)jm_json_num(r, "lights.reconstructed"), (int)jm_json_num(r, "lights.truth"));
    const json_t *per = json_object_get(json_object_get(r, "lights"), "per_light");
    for (size_t l = 0; l < json_array_size(per); l++) {
        const json_t *o = json_array_get(per, l);
        const char *kind = json_string_value(json_object_get(o, "kind"));
        if (json_is_null(json_object_get(o, "light"))) {
            fprintf(f, "  true light %zu (%s): not reconstructed\n", l, kind ? kind : "?");
            continue;
        }
        fprintf(f, "  true light %zu (%s) = light %d: centre error %.1f cm, state %d/%d\n", l, kind ? kind : "?", (int)jm_json_num(o, "light"),
                100 * jm_json_num(o, "centre_error_m"), (int)jm_json_num(o, "state_correct"), (int)jm_json_num(o, "state_frames"));
        if (jm_json_num(o, "fit.frames") > 0) print_masks(f, "predicted, fitted", json_object_get(o, "fit"));
        if (jm_json_num(o, "unfitted.frames") > 0) print_masks(f, "predicted, not fitted", json_object_get(o, "unfitted"));
    }
    fprintf(f, "masks (union of the lights)\n");
    print_masks(f, "detected", json_object_get(r, "detect"));
    print_masks(f, "predicted", json_object_get(r, "predict"));
    print_masks(f, "baseline threshold", json_object_get(r, "baseline"));
    if (jm_json_num(r, "cleaned.frames") > 0)
        fprintf(f, "cleaned    %d frames; PSNR inside the true highlight: cleaned %.1f dB, plain inpainting %.1f dB, untouched %.1f dB\n",
                (int)jm_json_num(r, "cleaned.frames"), jm_json_num(r, "cleaned.psnr_cleaned_db"), jm_json_num(r, "cleaned.psnr_inpaint_db"),
                jm_json_num(r, "cleaned.psnr_untouched_db"));
}
