/* jolimas eval: poses, plane, lights, masks and cleaned images of a workspace against ground truth. */
#include "eval.h"
#include "eval_masks.h"

#include "../../core/numeric.h"
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../sfm/align.h"
#include "../../sfm/camera.h"
#include "../../specular/quadric.h"
#include "../workspace/scene.h"
#include "../../core/status.h"
#include "../workspace/lights_file.h"
#include "../workspace/workspace.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* The ground truth's frame for workspace frame i: same image name, else its source index. */
static int gt_frame(const json_t *gframes, const jm_frame *f)
{
    for (size_t k = 0; k < json_array_size(gframes); k++) {
        const char *gn = json_string_value(json_object_get(json_array_get(gframes, k), "name"));
        if (gn && !strcmp(gn, f->name)) return (int)k;
    }
    long v = f->source_index;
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

/* What the steps of jm_eval share. */
typedef struct {
    const char *ws;
    char gdir[4096];
    json_t *gs, *gframes, *glights, *r;
    jm_scene s;
    jm_lights L;
    int ngl, W, H, has_lights;
    size_t N, n;
    int *gi;                     /* per workspace frame: its ground-truth frame, or -1 */
    double *B;                   /* true centres of the registered frames (3 per frame) */
    size_t m;                    /* registered frames with a true frame */
    double sc, Ra[9], ta[3];     /* similarity COLMAP -> truth */
    int match[JM_MAX_LIGHTS];    /* per true light: the reconstructed light, or -1 */
    double err[JM_MAX_LIGHTS];   /* its centre error */
} eval_t;

static void eval_close(eval_t *e)
{
    free(e->gi), free(e->B);
    jm_lights_free(&e->L);
    json_decref(e->gs);
    jm_scene_free(&e->s);
}

/* The ground truth's scene.json, the workspace's scene, frames and lights. */
static int eval_open(eval_t *e, const char *ws, const char *gt)
{
    char p[4200];
    memset(e, 0, sizeof *e);
    e->ws = ws;
    /* GT/gt/scene.json (a capture folder), or GT/scene.json (its gt folder itself) */
    int rc = jm_path_join(e->gdir, sizeof e->gdir, gt, "gt");
    if (!rc) rc = jm_path_join(p, sizeof p, e->gdir, "scene.json");
    if (!rc && !jm_is_file(p) && !(rc = jm_path_fmt(e->gdir, sizeof e->gdir, "%s", gt))) rc = jm_path_join(p, sizeof p, e->gdir, "scene.json");
    if (!rc && !jm_is_file(p))
        return jm_fail(JM_ERR_INPUT, "%s: no gt/scene.json (nor scene.json): not a ground-truth folder in the layout of ../shared/dev-data", gt);
    if (rc || (rc = jm_json_load(p, &e->gs))) return rc;
    e->gframes = json_object_get(e->gs, "frames"), e->glights = json_object_get(e->gs, "lights");
    e->ngl = (int)json_array_size(e->glights);
    if (!json_is_array(e->gframes) || !json_array_size(e->gframes) || e->ngl > JM_MAX_LIGHTS)
        return jm_fail(JM_ERR_INPUT, "%s: no frames, or more than %d lights", p, JM_MAX_LIGHTS);
    if ((rc = jm_scene_load(ws, 0, &e->s))) return rc;
    e->W = e->s.width, e->H = e->s.height, e->N = (size_t)e->W * e->H, e->n = e->s.n;
    e->gi = malloc((e->n ? e->n : 1) * sizeof *e->gi);
    e->B = malloc(3 * (e->n ? e->n : 1) * sizeof(double));
    if (!e->gi || !e->B) return jm_nomem("eval");
    if (!jm_lights_file_present(ws)) return JM_OK; /* a workspace made with --until plane: poses and plane only */
    e->has_lights = 1;
    return jm_lights_load(ws, e->n, &e->L);
}

/* The pose errors (ce, re: m centre and rotation errors) of the keyframes (want = 1) or of the
 * other frames (want = 0), key[i] saying which frame i is; tmp has room for 2 m. */
static json_t *pose_split(const double *ce, const double *re, const int *key, size_t m, int want, double *tmp)
{
    int k = 0;
    for (size_t i = 0; i < m; i++)
        if (key[i] == want) tmp[k] = ce[i], tmp[m + (size_t)k] = re[i], k++;
    json_t *o = json_object();
    json_object_set_new(o, "registered", json_integer(k));
    json_object_set_new(o, "centre_error_median_m", jm_median_json(tmp, k));
    json_object_set_new(o, "centre_error_max_m", k ? json_real(tmp[k - 1]) : json_null());
    json_object_set_new(o, "rotation_error_median_deg", jm_median_json(tmp + m, k));
    json_object_set_new(o, "rotation_error_max_deg", k ? json_real(tmp[m + (size_t)k - 1]) : json_null());
    return o;
}

/* Poses: the similarity from the COLMAP camera centres to the true ones, then centre and
 * rotation errors. */
static int eval_poses(eval_t *e)
{
    size_t n = e->n, nmatched = 0, m = 0;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double *A = malloc(3 * (n ? n : 1) * sizeof(double)), *ce = malloc(4 * (n ? n : 1) * sizeof(double)), *re = ce ? ce + n : NULL;
    int rc = A && ce ? JM_OK : jm_nomem("eval");
    for (size_t i = 0; i < n && !rc; i++) {
        e->gi[i] = gt_frame(e->gframes, &e->s.frames[i]);
        if (e->gi[i] < 0) continue;
        nmatched++;
        double C[3];
        if (jm_json_get_darray(json_object_get(json_array_get(e->gframes, (size_t)e->gi[i]), "C"), C, 3)) {
            rc = jm_fail(JM_ERR_INPUT, "%s/scene.json: frame %d: no camera centre C", e->gdir, e->gi[i] + 1);
            break;
        }
        for (int k = 0; k < 3; k++) lo[k] = fmin(lo[k], C[k]), hi[k] = fmax(hi[k], C[k]);
        if (!e->s.frames[i].registered) continue;
        memcpy(A + 3 * m, e->s.frames[i].C, sizeof C);
        memcpy(e->B + 3 * m, C, sizeof C);
        m++;
    }
    e->m = m, e->sc = 1;
    double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(e->Ra, I, sizeof I);
    if (!rc && (m < 3 || jm_similarity_align(A, e->B, m, &e->sc, e->Ra, e->ta)))
        rc = jm_fail(JM_ERR_GEOMETRY, "%s: %zu registered frames match the ground truth; need 3 to align", e->ws, m);
    int *key = malloc((n ? n : 1) * sizeof *key);
    if (!rc && !key) rc = jm_nomem("eval");
    for (size_t i = 0, k = 0; i < n && !rc; i++) {
        if (e->gi[i] < 0 || !e->s.frames[i].registered) continue;
        key[k] = e->s.frames[i].key;
        const json_t *Rj = json_object_get(json_array_get(e->gframes, (size_t)e->gi[i]), "R_w2c");
        double y[3], Rg[9];
        jm_similarity_apply(e->sc, e->Ra, e->ta, e->s.frames[i].C, y);
        ce[k] = sqrt(pow(y[0] - e->B[3 * k], 2) + pow(y[1] - e->B[3 * k + 1], 2) + pow(y[2] - e->B[3 * k + 2], 2));
        for (int row = 0; row < 3 && !rc; row++)
            if (jm_json_get_darray(json_array_get(Rj, (size_t)row), Rg + 3 * row, 3))
                rc = jm_fail(JM_ERR_INPUT, "%s/scene.json: frame %d: no rotation R_w2c", e->gdir, e->gi[i] + 1);
        re[k++] = rot_err_deg(e->s.frames[i].R, e->Ra, Rg);
    }
    if (!rc) {
        double extent = sqrt(pow(hi[0] - lo[0], 2) + pow(hi[1] - lo[1], 2) + pow(hi[2] - lo[2], 2));
        memcpy(ce + 2 * n, ce, m * sizeof *ce), memcpy(ce + 3 * n, re, m * sizeof *re);
        json_t *po = json_object(), *cm = jm_median_json(ce, (int)m);
        json_object_set_new(po, "registered", json_integer((json_int_t)m));
        json_object_set_new(po, "frames", json_integer((json_int_t)nmatched));
        json_object_set_new(po, "scale", json_real(e->sc));
        json_object_set_new(po, "extent_m", json_real(extent));
        json_object_set_new(po, "centre_error_pct_of_extent", json_real(100 * json_real_value(cm) / extent));
        json_object_set_new(po, "centre_error_median_m", cm);
        json_object_set_new(po, "rotation_error_median_deg", jm_median_json(re, (int)m));
        json_object_set_new(po, "centre_error_max_m", json_real(ce[m - 1]));
        json_object_set_new(po, "rotation_error_max_deg", json_real(re[m - 1]));
        json_object_set_new(po, "keyframes", pose_split(ce + 2 * n, ce + 3 * n, key, m, 1, A));
        json_object_set_new(po, "others", pose_split(ce + 2 * n, ce + 3 * n, key, m, 0, A));
        json_object_set_new(e->r, "poses", po);
    }
    free(A), free(ce), free(key);
    return rc;
}

/* The plane normal against the truth's, oriented towards the true cameras. */
static void eval_plane(eval_t *e)
{
    double gp[4] = {0, 0, 1, 0}, nw[3];
    const double *n = e->s.plane.n;
    jm_json_get_darray(json_object_get(e->gs, "plane"), gp, 4);
    double gn = sqrt(gp[0] * gp[0] + gp[1] * gp[1] + gp[2] * gp[2]), side = 0;
    for (size_t k = 0; k < e->m; k++) side += gp[0] * e->B[3 * k] + gp[1] * e->B[3 * k + 1] + gp[2] * e->B[3 * k + 2] + gp[3];
    for (int row = 0; row < 3; row++) nw[row] = e->Ra[3 * row] * n[0] + e->Ra[3 * row + 1] * n[1] + e->Ra[3 * row + 2] * n[2];
    double dot = (nw[0] * gp[0] + nw[1] * gp[1] + nw[2] * gp[2]) / gn * (side < 0 ? -1 : 1);
    json_object_set_new(e->r, "plane_normal_error_deg", json_real(acos(fmax(-1, fmin(1, dot))) * 180 / M_PI));
    /* intrinsics: the focal length against the truth's, and the largest displacement the model's
     * distortion makes in the frame (the truth has none) */
    double gK[3] = {0, 0, 0};
    jm_json_get_darray(json_array_get(json_object_get(e->gs, "K"), 0), gK, 3);
    double f = e->s.K[0], dmax = jm_camera_distortion_px(&e->s.cam);
    json_object_set_new(e->r, "focal_px", json_real(f));
    json_object_set_new(e->r, "focal_error_pct", json_real(gK[0] > 0 ? 100 * (f - gK[0]) / gK[0] : NAN));
    json_object_set_new(e->r, "distortion_max_px", json_real(dmax));
}

/* A "detected" light (no centre) is the true light left unmatched whose masks hold most of its
 * detections' centres, at least half of them (the largest shares first); e->err NAN. */
static int eval_match_detected(eval_t *e, int *taken)
{
    int hits[JM_MAX_LIGHTS][JM_MAX_LIGHTS] = {{0}}, held[JM_MAX_LIGHTS] = {0}, rc = JM_OK;
    for (size_t i = 0; i < e->n && !rc; i++) { /* each true mask read once per frame, for every detected light there */
        size_t at[JM_MAX_LIGHTS]; /* detected light k's centre pixel in frame i; SIZE_MAX: none */
        int any = 0;
        for (int k = 0; k < e->L.n; k++) {
            const jm_ellipse *d = e->L.seen[k] ? &e->L.seen[k][i] : NULL;
            const int x = d ? (int)floor(d->cx) : -1, y = d ? (int)floor(d->cy) : -1;
            at[k] = SIZE_MAX;
            if (!d || !(d->a > 0) || e->gi[i] < 0) continue;
            held[k]++;
            if (x >= 0 && y >= 0 && x < e->W && y < e->H) at[k] = (size_t)y * e->W + x, any = 1;
        }
        for (int l = 0; l < e->ngl && !rc && any; l++) {
            char p[4200];
            unsigned char *m = NULL;
            if (e->match[l] >= 0 || (rc = jm_path_fmt(p, sizeof p, "%s/mask_L%d_%04d.png", e->gdir, l, e->gi[i] + 1)) || !(m = jm_eval_load_mask(p, e->W, e->H, 1, &rc))) continue;
            for (int k = 0; k < e->L.n; k++) hits[k][l] += at[k] != SIZE_MAX && m[at[k]] != 0;
            free(m);
        }
    }
    for (int round = 0; round < e->ngl && !rc; round++) {
        double best = 0.5;
        int bl = -1, bk = -1;
        for (int k = 0; k < e->L.n; k++)
            for (int l = 0; l < e->ngl && !taken[k] && held[k]; l++)
                if (e->match[l] < 0 && (double)hits[k][l] / held[k] >= best) best = (double)hits[k][l] / held[k], bl = l, bk = k;
        if (bl < 0) break;
        e->match[bl] = bk, e->err[bl] = NAN, taken[bk] = 1;
    }
    return rc;
}

/* Each true light takes the nearest free reconstructed one (closest pairs first); then the
 * detected lights (eval_match_detected). */
static int eval_match_lights(eval_t *e)
{
    int taken[JM_MAX_LIGHTS] = {0};
    for (int l = 0; l < e->ngl; l++) e->match[l] = -1, e->err[l] = INFINITY;
    for (int round = 0; round < e->ngl; round++) {
        double best = INFINITY;
        int bl = -1, bk = -1;
        for (int l = 0; l < e->ngl; l++) {
            if (e->match[l] >= 0) continue;
            double tl[3];
            if (jm_json_get_darray(json_object_get(json_array_get(e->glights, (size_t)l), "position"), tl, 3))
                return jm_fail(JM_ERR_INPUT, "%s/scene.json: light %d: no position", e->gdir, l);
            for (int k = 0; k < e->L.n; k++) {
                double y[3];
                jm_ellipsoid el;
                if (taken[k] || e->L.seen[k] || jm_dual_to_ellipsoid(e->L.Q + 16 * k, &el)) continue; /* a detected light has no centre */
                jm_similarity_apply(e->sc, e->Ra, e->ta, el.center, y);
                double d = sqrt(pow(y[0] - tl[0], 2) + pow(y[1] - tl[1], 2) + pow(y[2] - tl[2], 2));
                if (d < best) best = d, bl = l, bk = k;
            }
        }
        if (bl < 0) break;
        e->match[bl] = bk, e->err[bl] = best, taken[bk] = 1;
    }
    return eval_match_detected(e, taken);
}

/* The mask measures accumulated over the frames. */
typedef struct {
    jm_mstats det, pu, pk[2], base;                    /* pk: pu over [0] the keyframes, [1] the other frames */
    jm_mstats light[JM_MAX_LIGHTS][2];                 /* per true light: [0] fit frames, [1] the others */
    jm_mstats ldet[JM_MAX_LIGHTS];                     /* per true light: the detected pixels nearest its mask */
    int state_ok[JM_MAX_LIGHTS], state_n[JM_MAX_LIGHTS], nclean;
    int core_n[JM_MAX_LIGHTS], core_missed[JM_MAX_LIGHTS]; /* lit frames with a core; those less than half covered */
    jm_psnr ps;
    unsigned char *gl[JM_MAX_LIGHTS], *sp[JM_MAX_LIGHTS], *uni, *pu_mask, *base_mask;
} eval_acc;

static void acc_free(eval_acc *a)
{
    free(a->det.iou), free(a->pu.iou), free(a->pk[0].iou), free(a->pk[1].iou), free(a->base.iou);
    for (int l = 0; l < JM_MAX_LIGHTS; l++)
        free(a->light[l][0].iou), free(a->light[l][1].iou), free(a->ldet[l].iou), free(a->gl[l]), free(a->sp[l]);
    free(a->uni), free(a->pu_mask), free(a->base_mask);
}

static int acc_init(const eval_t *e, eval_acc *a)
{
    memset(a, 0, sizeof *a);
    a->uni = malloc(e->N), a->base_mask = malloc(e->N);
    int rc = a->uni && a->base_mask ? JM_OK : jm_nomem("eval");
    if (!rc && !(rc = jm_mstats_init(&a->det, e->n)) && !(rc = jm_mstats_init(&a->pu, e->n)) && !(rc = jm_mstats_init(&a->pk[0], e->n)) &&
        !(rc = jm_mstats_init(&a->pk[1], e->n)))
        rc = jm_mstats_init(&a->base, e->n);
    for (int l = 0; l < e->ngl && !rc; l++)
        if (!(rc = jm_mstats_init(&a->light[l][0], e->n)) && !(rc = jm_mstats_init(&a->light[l][1], e->n))) rc = jm_mstats_init(&a->ldet[l], e->n);
    return rc;
}

/* Frame i's true masks (and their union) against each matched light's predicted mask and state. */
static int eval_frame_lights(const eval_t *e, size_t i, const char *stem, eval_acc *a)
{
    char p[4200];
    int rc = JM_OK, g = e->gi[i];
    const json_t *on = json_object_get(json_array_get(e->gframes, (size_t)g), "lights_on");
    memset(a->uni, 0, e->N);
    for (int l = 0; l < e->ngl && !rc; l++) {
        free(a->gl[l]), free(a->sp[l]);
        a->gl[l] = a->sp[l] = NULL;
        if ((rc = jm_path_fmt(p, sizeof p, "%s/mask_L%d_%04d.png", e->gdir, l, g + 1)) || !(a->gl[l] = jm_eval_load_mask(p, e->W, e->H, 1, &rc))) break;
        if ((rc = jm_path_fmt(p, sizeof p, "%s/spec_L%d_%04d.png", e->gdir, l, g + 1)) || !(a->sp[l] = jm_eval_load_mask(p, e->W, e->H, 0, &rc))) break;
        for (size_t q = 0; q < e->N; q++) a->uni[q] |= a->gl[l][q], a->sp[l][q] = a->sp[l][q] >= 4; /* 16-bit read as 8: >= 4 is radiance >= 1.024 */
        if (e->match[l] < 0) continue;
        int k = e->match[l];
        unsigned char *pm = NULL;
        if ((rc = jm_path_fmt(p, sizeof p, "%s/masks/light_%d/%s.png", e->ws, k, stem)) || !(pm = jm_eval_load_mask(p, e->W, e->H, 1, &rc))) break;
        jm_mstats_add(&a->light[l][isnan(e->L.fit_iou[k][i]) ? 1 : 0], pm, a->gl[l], a->sp[l], e->N);
        free(pm);
        int truth = on ? json_is_true(json_array_get(on, (size_t)l)) : 1;
        a->state_ok[l] += truth == (e->L.state[k][i] == JM_LIGHT_ON), a->state_n[l]++;
    }
    return rc;
}

/* Each lit true light's highlight core (radiance >= 1) of at least 50 pixels in frame i: is at
 * least half of it in the union mask? */
static void eval_cores(const eval_t *e, size_t i, eval_acc *a)
{
    const json_t *on = json_object_get(json_array_get(e->gframes, (size_t)e->gi[i]), "lights_on");
    for (int l = 0; l < e->ngl; l++) {
        size_t core = 0, hit = 0;
        if (on && !json_is_true(json_array_get(on, (size_t)l))) continue;
        for (size_t q = 0; q < e->N; q++) core += a->sp[l][q], hit += a->sp[l][q] && a->pu_mask[q];
        if (core < 50) continue;
        a->core_n[l]++;
        a->core_missed[l] += 2 * hit < core;
    }
}

/* Each true light's share of the detected mask dm: the detected pixels nearer its true mask than
 * any other light's (a pixel inside a mask is at distance 0), against that mask. */
static int eval_detected_lights(const eval_t *e, const unsigned char *dm, eval_acc *a)
{
    float *d = malloc((size_t)e->ngl * e->N * sizeof *d);
    signed char *owner = malloc(e->N);
    unsigned char *own = malloc(e->N);
    int rc = d && owner && own ? JM_OK : jm_nomem("eval");
    for (int l = 0; l < e->ngl && !rc; l++) {
        jm_image m = {e->W, e->H, 1, (size_t)e->W, a->gl[l]};
        rc = jm_cv_distance_to(&m, d + (size_t)l * e->N);
    }
    for (size_t q = 0; q < e->N && !rc; q++) {
        int best = -1;
        for (int k = 0; k < e->ngl && dm[q]; k++)
            if (best < 0 || d[(size_t)k * e->N + q] < d[(size_t)best * e->N + q]) best = k;
        owner[q] = (signed char)best;
    }
    for (int l = 0; l < e->ngl && !rc; l++) {
        for (size_t q = 0; q < e->N; q++) own[q] = owner[q] == l ? 255 : 0;
        jm_mstats_add(&a->ldet[l], own, a->gl[l], NULL, e->N);
    }
    free(d), free(owner), free(own);
    return rc;
}

/* Frame i's union masks: detected, predicted and the baseline's against the true union; and the
 * cleaned frame. */
static int eval_frame_unions(const eval_t *e, size_t i, const char *stem, eval_acc *a)
{
    char p[4200];
    const int W = e->W, H = e->H;
    int rc = JM_OK;
    unsigned char *dm = NULL;
    if ((rc = jm_path_fmt(p, sizeof p, "%s/detect/%s.png", e->ws, stem)) || !(dm = jm_eval_load_mask(p, W, H, 1, &rc))) return rc;
    jm_image dim = {W, H, 1, (size_t)W, dm};
    jm_mstats_add(&a->det, dm, a->uni, NULL, e->N);
    rc = jm_mstats_add_blobs(&a->det, &dim, a->gl, e->ngl, a->uni);
    if (!rc) rc = eval_detected_lights(e, dm, a);
    free(dm);
    free(a->pu_mask);
    a->pu_mask = NULL;
    if (!rc) rc = jm_path_fmt(p, sizeof p, "%s/masks/%s.png", e->ws, stem);
    if (!rc && (a->pu_mask = jm_eval_load_mask(p, W, H, 1, &rc))) {
        jm_mstats_add(&a->pu, a->pu_mask, a->uni, NULL, e->N);
        jm_mstats_add(&a->pk[e->s.frames[i].key ? 0 : 1], a->pu_mask, a->uni, NULL, e->N);
        eval_cores(e, i, a);
    }
    jm_image im = {0};
    if (!rc) rc = jm_path_fmt(p, sizeof p, "%s/images/%s", e->ws, e->s.frames[i].name);
    if (!rc) rc = jm_image_read(p, 3, 0, &im);
    if (!rc && (im.width != W || im.height != H)) rc = jm_fail(JM_ERR_INPUT, "%s: not %dx%d", p, W, H);
    if (!rc) rc = jm_baseline_mask(im.data, W, H, im.stride, BASELINE_T, BASELINE_CLOSE, BASELINE_MIN_AREA, a->base_mask);
    jm_image_free(&im);
    if (!rc) {
        jm_image bim = {W, H, 1, (size_t)W, a->base_mask};
        jm_mstats_add(&a->base, a->base_mask, a->uni, NULL, e->N);
        rc = jm_mstats_add_blobs(&a->base, &bim, a->gl, e->ngl, a->uni);
    }
    if (!rc) rc = jm_eval_cleaned(e->ws, e->gdir, e->s.frames[i].name, e->gi[i], a->uni, a->pu_mask, W, H, &a->ps, &a->nclean);
    return rc;
}

/* A segment light's end points against a true tube's (position +- length/2 along rotation_z),
 * taken in either order: the larger of the two distances; NAN when either is not a segment. */
static double ends_error(const eval_t *e, int l)
{
    const json_t *g = json_array_get(e->glights, (size_t)l);
    const char *kind = json_string_value(json_object_get(g, "kind"));
    jm_segment sg;
    double pos[3], ta[3], tb[3], a[3], b[3], ya[3], yb[3];
    if (e->match[l] < 0 || !kind || strcmp(kind, "tube") || jm_json_get_darray(json_object_get(g, "position"), pos, 3)) return NAN;
    jm_lights_segment(&e->L, e->match[l], &sg);
    if (jm_segment_is_compact(&sg)) return NAN;
    double len = json_number_value(json_array_get(json_object_get(g, "size"), 0)), rz = jm_json_num(g, "rotation_z");
    for (int i = 0; i < 3; i++) {
        double u = i == 0 ? cos(rz) : i == 1 ? sin(rz) : 0;
        ta[i] = pos[i] - 0.5 * len * u, tb[i] = pos[i] + 0.5 * len * u;
    }
    jm_segment_ends(&sg, NULL, a, b);
    jm_similarity_apply(e->sc, e->Ra, e->ta, a, ya);
    jm_similarity_apply(e->sc, e->Ra, e->ta, b, yb);
    double d[4] = {0, 0, 0, 0};
    for (int i = 0; i < 3; i++) {
        d[0] += pow(ya[i] - ta[i], 2), d[1] += pow(yb[i] - tb[i], 2);
        d[2] += pow(ya[i] - tb[i], 2), d[3] += pow(yb[i] - ta[i], 2);
    }
    return sqrt(fmin(fmax(d[0], d[1]), fmax(d[2], d[3])));
}

static void eval_results(eval_t *e, eval_acc *a)
{
    json_t *lo = json_object(), *per = json_array(), *cl = json_object();
    int nd = 0;
    for (int k = 0; k < e->L.n; k++) nd += e->L.seen[k] != NULL;
    json_object_set_new(lo, "reconstructed", json_integer(e->L.n - nd)); /* with a place in space */
    json_object_set_new(lo, "detected", json_integer(nd));             /* kind "detected": masked where seen */
    json_object_set_new(lo, "truth", json_integer(e->ngl));
    for (int l = 0; l < e->ngl; l++) {
        json_t *o = json_object();
        json_object_set_new(o, "truth", json_integer(l));
        json_object_set_new(o, "kind", json_copy(json_object_get(json_array_get(e->glights, (size_t)l), "kind")));
        json_object_set_new(o, "light", e->match[l] >= 0 ? json_integer(e->match[l]) : json_null());
        json_object_set_new(o, "centre_error_m", e->match[l] >= 0 && !isnan(e->err[l]) ? json_real(e->err[l]) : json_null());
        json_object_set_new(o, "light_kind", e->match[l] >= 0 ? json_string(jm_lights_kind(&e->L, e->match[l])) : json_null());
        double ee = ends_error(e, l);
        if (!isnan(ee)) json_object_set_new(o, "ends_error_m", json_real(ee));
        json_object_set_new(o, "state_correct", json_integer(a->state_ok[l]));
        json_object_set_new(o, "state_frames", json_integer(a->state_n[l]));
        json_object_set_new(o, "core_frames", json_integer(a->core_n[l]));
        json_object_set_new(o, "core_half_missed_frames", json_integer(a->core_missed[l]));
        json_object_set_new(o, "detected", jm_mstats_json(&a->ldet[l], 0));
        json_object_set_new(o, "fit", jm_mstats_json(&a->light[l][0], 0));
        json_object_set_new(o, "unfitted", jm_mstats_json(&a->light[l][1], 0));
        json_array_append_new(per, o);
    }
    json_object_set_new(lo, "per_light", per);
    json_object_set_new(e->r, "lights", lo);
    json_object_set_new(e->r, "detect", jm_mstats_json(&a->det, 1));
    json_object_set_new(e->r, "predict", jm_mstats_json(&a->pu, 0));
    json_object_set_new(e->r, "predict_keyframes", jm_mstats_json(&a->pk[0], 0));
    json_object_set_new(e->r, "predict_others", jm_mstats_json(&a->pk[1], 0));
    json_object_set_new(e->r, "baseline", jm_mstats_json(&a->base, 1));
    json_object_set_new(cl, "frames", json_integer(a->nclean));
    json_object_set_new(cl, "psnr_cleaned_db", jm_psnr_json(a->ps.sse[0], a->ps.n));
    json_object_set_new(cl, "psnr_untouched_db", jm_psnr_json(a->ps.sse[1], a->ps.n));
    json_object_set_new(cl, "psnr_inpaint_db", jm_psnr_json(a->ps.sse[2], a->ps.n));
    json_object_set_new(e->r, "cleaned", cl);
}

int jm_eval(const char *ws, const char *gt, json_t **out)
{
    *out = NULL;
    eval_t e;
    eval_acc a;
    int rc = eval_open(&e, ws, gt);
    if (!rc && !(e.r = json_object())) rc = jm_nomem("eval");
    if (!rc) rc = eval_poses(&e);
    if (!rc) eval_plane(&e);
    if (!rc && !e.has_lights) {
        *out = e.r;
        eval_close(&e);
        return JM_OK;
    }
    if (!rc) rc = eval_match_lights(&e);
    int acc = !rc && !(rc = acc_init(&e, &a));
    for (size_t i = 0; i < e.n && !rc; i++) {
        if (e.gi[i] < 0) continue;
        char stem[1024];
        jm_path_stem(stem, sizeof stem, e.s.frames[i].name);
        if (!(rc = eval_frame_lights(&e, i, stem, &a))) rc = eval_frame_unions(&e, i, stem, &a);
    }
    if (!rc) eval_results(&e, &a);
    if (acc) acc_free(&a);
    if (rc) json_decref(e.r);
    else *out = e.r;
    eval_close(&e);
    return rc;
}

static void print_masks(FILE *f, const char *label, const json_t *o)
{
    fprintf(f, "  %-22s IoU %.3f  precision %.3f  recall %.3f  (%d frames, %d both empty)", label, jm_json_num(o, "iou_median"), jm_json_num(o, "precision_median"),
            jm_json_num(o, "recall_median"), (int)jm_json_num(o, "frames"), (int)jm_json_num(o, "frames_both_empty"));
    if (json_object_get(o, "coverage_radiance1_median")) fprintf(f, "  coverage(radiance>=1) %.3f", jm_json_num(o, "coverage_radiance1_median"));
    if (json_is_number(json_object_get(o, "area_ratio_median"))) fprintf(f, "  area/true %.2f", jm_json_num(o, "area_ratio_median"));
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
    if (jm_json_num(r, "poses.others.registered") > 0)
        fprintf(f, "  keyframes %d: centre error median %.2f mm, rotation median %.3f deg; others %d: centre median %.2f mm (max %.2f), "
                   "rotation median %.3f deg (max %.3f)\n",
                (int)jm_json_num(r, "poses.keyframes.registered"), 1000 * jm_json_num(r, "poses.keyframes.centre_error_median_m"),
                jm_json_num(r, "poses.keyframes.rotation_error_median_deg"), (int)jm_json_num(r, "poses.others.registered"),
                1000 * jm_json_num(r, "poses.others.centre_error_median_m"), 1000 * jm_json_num(r, "poses.others.centre_error_max_m"),
                jm_json_num(r, "poses.others.rotation_error_median_deg"), jm_json_num(r, "poses.others.rotation_error_max_deg"));
    fprintf(f, "plane      normal error %.3f deg\n", jm_json_num(r, "plane_normal_error_deg"));
    fprintf(f, "camera     focal %.1f px (%+.2f%% of the truth), distortion up to %.1f px\n", jm_json_num(r, "focal_px"),
            jm_json_num(r, "focal_error_pct"), jm_json_num(r, "distortion_max_px"));
    if (!json_object_get(r, "lights")) return; /* poses and plane only */
    fprintf(f, "lights     %d reconstructed, %d detected, %d true\n", (int)jm_json_num(r, "lights.reconstructed"), (int)jm_json_num(r, "lights.detected"),
            (int)jm_json_num(r, "lights.truth"));
    const json_t *per = json_object_get(json_object_get(r, "lights"), "per_light");
    for (size_t l = 0; l < json_array_size(per); l++) {
        const json_t *o = json_array_get(per, l);
        const char *kind = json_string_value(json_object_get(o, "kind"));
        char core[128];
        snprintf(core, sizeof core, "; lit frames whose core (radiance >= 1) is less than half masked: %d/%d", (int)jm_json_num(o, "core_half_missed_frames"),
                 (int)jm_json_num(o, "core_frames"));
        if (json_is_null(json_object_get(o, "light"))) {
            fprintf(f, "  true light %zu (%s): not reconstructed%s\n", l, kind ? kind : "?", core);
            continue;
        }
        char ends[64] = "";
        if (json_is_number(json_object_get(o, "ends_error_m"))) snprintf(ends, sizeof ends, " (a segment: ends %.1f cm)", 100 * jm_json_num(o, "ends_error_m"));
        char centre[64] = "a detected light, no centre";
        if (json_is_number(json_object_get(o, "centre_error_m"))) snprintf(centre, sizeof centre, "centre error %.1f cm", 100 * jm_json_num(o, "centre_error_m"));
        fprintf(f, "  true light %zu (%s) = light %d: %s%s, state %d/%d%s\n", l, kind ? kind : "?", (int)jm_json_num(o, "light"), centre, ends,
                (int)jm_json_num(o, "state_correct"), (int)jm_json_num(o, "state_frames"), core);
        print_masks(f, "detected", json_object_get(o, "detected"));
        if (jm_json_num(o, "fit.frames") > 0) print_masks(f, "predicted, fitted", json_object_get(o, "fit"));
        if (jm_json_num(o, "unfitted.frames") > 0) print_masks(f, "predicted, not fitted", json_object_get(o, "unfitted"));
    }
    fprintf(f, "masks (union of the lights)\n");
    print_masks(f, "detected", json_object_get(r, "detect"));
    print_masks(f, "predicted", json_object_get(r, "predict"));
    if (jm_json_num(r, "predict_others.frames") > 0) {
        print_masks(f, "predicted, keyframes", json_object_get(r, "predict_keyframes"));
        print_masks(f, "predicted, others", json_object_get(r, "predict_others"));
    }
    print_masks(f, "baseline threshold", json_object_get(r, "baseline"));
    if (jm_json_num(r, "cleaned.frames") > 0)
        fprintf(f, "cleaned    %d frames; PSNR inside the true highlight: cleaned %.1f dB, plain inpainting %.1f dB, untouched %.1f dB\n",
                (int)jm_json_num(r, "cleaned.frames"), jm_json_num(r, "cleaned.psnr_cleaned_db"), jm_json_num(r, "cleaned.psnr_inpaint_db"),
                jm_json_num(r, "cleaned.psnr_untouched_db"));
}
