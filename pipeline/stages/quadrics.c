/* Stage quadrics: one dual quadric per light (linear solution, Ceres refinement), the
 * association of every frame's detections with the lights, and their on/off states. */
#include "../../core/numeric.h"
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../io/srgb.h"
#include "../../specular/detect.h"
#include "../../specular/predict.h"
#include "../../specular/quadric.h"
#include "../../specular/refine.h"
#include "../../specular/state.h"
#include "../../specular/tracks.h"
#include "stages.h"
#include "../run/parallel.h"
#include "../../core/log.h"
#include "../workspace/scene.h"
#include "../../core/status.h"
#include "../workspace/lights_file.h"
#include "../workspace/tracks_file.h"
#include "../workspace/workspace.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int id;
    int ok;
    double X[3]; /* where its mirrored rays meet (tracks) */
    double Q[16], Q_linear[16];
    double h[3];       /* a segment light's half segment (issue 17); 0: the paper's compact quadric */
    double bulge;      /* a segment light's bulge (jm_segment); 0 for a quadric */
    double g[3];       /* a panel light's second half axis (issue 37); 0 for the other kinds */
    int nfit;
    int *fit;          /* per frame: detection used for fitting, or -1 */
    int *track_fit;    /* per frame: the track's own detection there (fit before any association), or -1 */
    int segment_tried; /* a segment was started from the track's own views */
    char choice[512];  /* the kind chosen by evidence, and why (choose_kind) */
    int not_light;     /* dropped as no light at all (on the plane, or inside another light) */
    jm_ellipse *seen;  /* a "detected" light (keep_detected): its detection per frame (a = 0:
                          none); NULL for a fitted light */
    unsigned char *state, *detected; /* per frame: jm_light_state; its highlight detected there */
    double *evidence;  /* per frame: jm_profile_evidence, NAN where not measured */
    double profile[JM_STATE_RINGS], tau; /* its highlight's profile and evidence threshold (tau NAN: none yet) */
    double rms_linear, rms_refined;
    jm_lsq_summary summary;
} light_t;

/* Per-frame storage of a light over n frames: no fit view, OUT, nothing measured. */
static int light_alloc(light_t *L, size_t n)
{
    size_t k = n ? n : 1;
    L->fit = malloc(sizeof(int) * k);
    L->track_fit = malloc(sizeof(int) * k);
    L->state = calloc(k, 1);
    L->detected = calloc(k, 1);
    L->evidence = malloc(sizeof(double) * k);
    L->tau = NAN;
    if (!L->fit || !L->track_fit || !L->state || !L->detected || !L->evidence) return jm_nomem(NULL);
    for (size_t i = 0; i < n; i++) L->fit[i] = L->track_fit[i] = -1, L->evidence[i] = NAN;
    return JM_OK;
}

static void light_free(light_t *L) { free(L->fit), free(L->track_fit), free(L->state), free(L->detected), free(L->evidence), free(L->seen); }

/* L's shape as a jm_segment (h = 0: the compact quadric), and L given the shape sg. */
static void light_segment(const light_t *L, jm_segment *sg)
{
    memcpy(sg->Q, L->Q, sizeof sg->Q), memcpy(sg->h, L->h, sizeof sg->h), memcpy(sg->g, L->g, sizeof sg->g), sg->bulge = L->bulge;
}
static void set_segment(light_t *L, const jm_segment *sg)
{
    memcpy(L->Q, sg->Q, sizeof sg->Q), memcpy(L->h, sg->h, sizeof sg->h), memcpy(L->g, sg->g, sizeof sg->g), L->bulge = sg->bulge;
}

/* The light's predicted shape in view Pm (false: not predictable there). */
static bool light_shape(const double Pm[12], const light_t *L, jm_shape *sh)
{
    jm_segment sg;
    light_segment(L, &sg);
    return jm_segment_shape(Pm, &sg, 0, sh);
}

/* A detection whose conic can enter the linear solution: a good ellipse, mostly real edges (or
 * clipped parts, which leave its measured edge unbiased), at least 40 % of it measured. Other
 * fitted detections (cut by the border or by a split) still give the refinement their real edge
 * samples. */
static int linear_ok(const jm_det *d) { return d->fit_ok && d->free_frac + d->clip_frac >= 0.75 && d->free_frac >= 0.4; }

/* Collects the fit views of a light and solves linearly. */
static int fit_linear(const jm_scene *s, light_t *L)
{
    int n = 0;
    double *Ps = malloc(sizeof(double) * 12 * s->n), *Cs = malloc(sizeof(double) * 9 * s->n);
    if (!Ps || !Cs) { free(Ps); free(Cs); return jm_nomem(NULL); }
    for (size_t i = 0; i < s->n; i++) {
        if (L->fit[i] < 0 || !linear_ok(&s->frames[i].dets[L->fit[i]])) continue;
        memcpy(Ps + 12 * n, s->frames[i].Pm, 12 * sizeof(double));
        memcpy(Cs + 9 * n, s->frames[i].dets[L->fit[i]].Cs, 9 * sizeof(double));
        n++;
    }
    /* alpha-sign check: a view whose scale is not positive, or that has the centre behind it,
     * sees a crossing quadric or is an outlier: drop such views and solve again */
    double *alpha = malloc(sizeof(double) * (s->n ? s->n : 1));
    int rc = alpha ? JM_OK : jm_nomem(NULL);
    for (int round = 0; round < 2 && !rc; round++) {
        if ((rc = jm_quadric_linear(Ps, Cs, n, 1, L->Q, alpha))) break;
        jm_ellipsoid e;
        int kept = 0;
        if (jm_dual_to_ellipsoid(L->Q, &e)) break; /* reported below */
        for (int v = 0; v < n; v++) {
            if (!(alpha[v] > 0) || jm_camera_depth(Ps + 12 * v, e.center) <= 0) continue;
            memmove(Ps + 12 * kept, Ps + 12 * v, 12 * sizeof(double));
            memmove(Cs + 9 * kept, Cs + 9 * v, 9 * sizeof(double));
            kept++;
        }
        if (kept == n || kept < 3) break;
        jm_debug("quadrics: track %d: %d of %d views fail the alpha-sign check; solving without them", L->id, n - kept, n);
        n = kept;
    }
    L->nfit = n;
    jm_ellipsoid e;
    if (!rc) rc = jm_dual_to_ellipsoid(L->Q, &e);
    free(alpha);
    free(Ps);
    free(Cs);
    return rc;
}

/* RMS Sampson distance (pixels) of the fit views' contour samples to the predicted conics. */
static double sampson_rms(const jm_scene *s, const light_t *L, const double Q[16])
{
    double ss = 0;
    long cnt = 0;
    jm_segment sg;
    light_segment(L, &sg);
    memcpy(sg.Q, Q, sizeof sg.Q);
    for (size_t i = 0; i < s->n; i++) {
        if (L->fit[i] < 0) continue;
        jm_ellipse e;
        double C[9];
        const int seg = !jm_segment_is_compact(&sg);
        if (!seg && !jm_predict_has_conic(s->frames[i].Pm, Q, &e, C)) continue;
        const jm_det *d = &s->frames[i].dets[L->fit[i]];
        if (seg) {
            jm_segment_ss(s->frames[i].Pm, &sg, d->samples, d->nsamples, &ss, &cnt);
            continue;
        }
        for (int k = 0; k < d->nsamples; k++) {
            double r = jm_conic_sampson(C, d->samples[2 * k], d->samples[2 * k + 1]);
            if (isfinite(r)) ss += r * r, cnt++;
        }
    }
    return cnt ? sqrt(ss / cnt) : NAN;
}

static void refine_opts_from_config(const jm_config *c, jm_refine_opts *ro)
{
    jm_refine_opts_init(ro);
    ro->max_iterations = c->quadrics.max_iterations;
    ro->loss = !strcmp(c->quadrics.loss, "huber") ? JM_LOSS_HUBER : !strcmp(c->quadrics.loss, "cauchy") ? JM_LOSS_CAUCHY : JM_LOSS_NONE;
    ro->loss_scale = c->quadrics.loss_scale;
}

/* Refines Q over the light's fit views (contour samples); Qr receives the result. */
static int refine_views(const jm_scene *s, light_t *L, const jm_config *c, const double Q[16], double Qr[16])
{
    jm_refine_opts ro;
    refine_opts_from_config(c, &ro);
    int nv = 0, rc;
    const double **Pv = malloc(sizeof *Pv * s->n), **Sv = malloc(sizeof *Sv * s->n);
    int *ns = malloc(sizeof *ns * s->n);
    if (!Pv || !Sv || !ns) {
        rc = jm_nomem(NULL);
    } else {
        for (size_t i = 0; i < s->n; i++) {
            if (L->fit[i] < 0) continue;
            Pv[nv] = s->frames[i].Pm;
            Sv[nv] = s->frames[i].dets[L->fit[i]].samples;
            ns[nv] = s->frames[i].dets[L->fit[i]].nsamples;
            nv++;
        }
        rc = jm_refine_quadric(Pv, Sv, ns, nv, Q, &ro, Qr, &L->summary);
    }
    free(Pv), free(Sv), free(ns);
    return rc;
}

/* Refines L's quadric on its fit views and keeps the result unless its contour RMS is worse than
 * *rms (L's now; the one kept on return). The refinement's error when it fails. */
static int refine_if_better(const jm_scene *s, light_t *L, const jm_config *c, double *rms)
{
    double Qr[16];
    int rc = refine_views(s, L, c, L->Q, Qr);
    if (rc) return rc;
    const double r1 = sampson_rms(s, L, Qr);
    if (r1 <= *rms) memcpy(L->Q, Qr, sizeof Qr), *rms = r1;
    return JM_OK;
}

/* Solves L again on its current fit views: linearly, else by refining its current quadric. On
 * failure its quadric stays as it was and the error is returned (its message set). */
static int resolve(const jm_scene *s, light_t *L, const jm_config *c)
{
    double keep[16];
    memcpy(keep, L->Q, sizeof keep);
    int rc = fit_linear(s, L);
    if (rc && (rc = refine_views(s, L, c, keep, L->Q))) memcpy(L->Q, keep, sizeof keep);
    return rc;
}

/* Fallback start when the linear solution is no ellipsoid: a sphere at the rays' meeting point,
 * its radius from the highlight sizes (a ~ f r / depth), refined on the contour samples. */
static int sphere_start(const jm_scene *s, light_t *L, const jm_config *c)
{
    double rs = 0;
    int n = 0;
    for (size_t i = 0; i < s->n; i++) {
        if (L->fit[i] < 0) continue;
        double depth = jm_camera_depth(s->frames[i].Pm, L->X);
        const jm_ellipse *e = &s->frames[i].dets[L->fit[i]].e;
        if (depth > 0) rs += sqrt(e->a * e->b) * depth / s->K[0], n++;
    }
    if (n < 3) return jm_fail(JM_ERR_GEOMETRY, "quadric: %d views, need at least 3", n);
    jm_ellipsoid e0 = {{L->X[0], L->X[1], L->X[2]}, {rs / n, rs / n, rs / n}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    double Q0[16];
    jm_ellipsoid_to_dual(&e0, Q0);
    return refine_views(s, L, c, Q0, L->Q);
}

/* The registered frames' detected masks (detect/<stem>.png), read once for every association pass
 * and kept as row runs (a highlight covers a few per cent of a frame): frame i's runs are
 * run[first[i] .. first[i + 1]), each (y, x0, x1) with x1 exclusive. */
typedef struct {
    int (*run)[3];
    size_t *first, nruns, cap;
    int loaded;
} det_masks;

static void det_masks_free(det_masks *m) { free(m->run), free(m->first), memset(m, 0, sizeof *m); }

static int det_masks_add(det_masks *m, int y, int x0, int x1)
{
    if (m->nruns == m->cap) {
        size_t cap = m->cap ? 2 * m->cap : 4096;
        int(*r)[3] = realloc(m->run, cap * sizeof *r);
        if (!r) return jm_nomem(NULL);
        m->run = r, m->cap = cap;
    }
    m->run[m->nruns][0] = y, m->run[m->nruns][1] = x0, m->run[m->nruns][2] = x1, m->nruns++;
    return JM_OK;
}

static int det_masks_load(const jm_ctx *ctx, const jm_scene *s, det_masks *m)
{
    const int W = s->width, H = s->height;
    char maskdir[4096];
    jm_ws_path(maskdir, sizeof maskdir, ctx->ws, "detect");
    if (!(m->first = calloc(s->n + 1, sizeof *m->first))) return jm_nomem(NULL);
    int rc = JM_OK;
    for (size_t i = 0; i < s->n && !rc; i++) {
        m->first[i] = m->nruns;
        if (!s->frames[i].registered) continue;
        char path[4096];
        jm_image dm;
        if ((rc = jm_ws_stem_path(path, sizeof path, maskdir, s->frames[i].name, ".png")) || (rc = jm_image_read(path, 1, 0, &dm))) break;
        if (dm.width != W || dm.height != H)
            rc = jm_fail(JM_ERR_INPUT, "%s: frame %zu: mask is %dx%d, the camera %dx%d", path, i + 1, dm.width, dm.height, W, H);
        for (int y = 0; y < H && !rc; y++) {
            const unsigned char *row = dm.data + (size_t)y * dm.stride;
            for (int x = 0; x < W && !rc; x++) {
                if (!row[x]) continue;
                int x0 = x;
                while (x < W && row[x]) x++;
                rc = det_masks_add(m, y, x0, x);
            }
        }
        jm_image_free(&dm);
    }
    m->first[s->n] = m->nruns;
    m->loaded = !rc;
    return rc;
}

/* Pixels of frame i's detected mask where pred is set. */
static size_t det_masks_hits(const det_masks *m, size_t i, const unsigned char *pred, int W)
{
    size_t hit = 0;
    for (size_t r = m->first[i]; r < m->first[i + 1]; r++)
        for (int x = m->run[r][1]; x < m->run[r][2]; x++) hit += pred[(size_t)m->run[r][0] * W + x] != 0;
    return hit;
}

/* Association of frame i: whether each light is in view (ON, decided later) or OUT, whether its
 * highlight is detected there, and the detection to fit with; pred is W x H scratch. */
static int associate_frame(const jm_ctx *ctx, const jm_scene *s, light_t *L, int nl, const unsigned char *allowed, const det_masks *dm,
                           size_t i, unsigned char *pred)
{
    const int W = s->width, H = s->height;
    const jm_frame *f = &s->frames[i];
    for (int l = 0; l < nl; l++) L[l].state[i] = JM_LIGHT_OUT, L[l].fit[i] = -1, L[l].detected[i] = 0;
    if (!f->registered) return JM_OK;
    /* detections to lights: the assignment with the largest total ellipse IoU (each >= 0.5) */
    double *score = calloc((size_t)nl * (size_t)(f->ndet ? f->ndet : 1), sizeof *score);
    int match[JM_MAX_LIGHTS];
    if (!score) return jm_nomem(NULL);
    for (int l = 0; l < nl; l++) {
        jm_shape sh;
        if (!L[l].ok || !light_shape(f->Pm, &L[l], &sh) || !jm_predict_is_in_view(&sh.equiv, W, H)) continue;
        const jm_ellipse e = sh.equiv;
        memset(pred, 0, (size_t)W * H);
        size_t np = jm_predict_shape_raster(&s->cam, &sh, pred, W, H, 1);
        if (!np) continue;
        size_t hit = det_masks_hits(dm, i, pred, W);
        L[l].detected[i] = (double)hit / (double)np >= ctx->cfg.tracks.match_coverage;
        L[l].state[i] = JM_LIGHT_ON;
        for (int k = 0; k < f->ndet; k++)
            if (f->dets[k].fit_ok) score[l * f->ndet + k] = jm_ellipse_iou(&e, &f->dets[k].e);
    }
    int rc = jm_assign_max(score, nl, f->ndet, 0.5, match);
    free(score);
    for (int l = 0; l < nl && !rc; l++)
        if (match[l] >= 0 && allowed[i] && L[l].detected[i]) L[l].fit[i] = match[l];
    return rc;
}

/* Every frame associated (above), on run.threads threads: each frame writes only its own entries. */
static int associate(jm_ctx *ctx, const jm_scene *s, light_t *L, int nl, const unsigned char *allowed, det_masks *dm)
{
    int rc = dm->loaded ? JM_OK : det_masks_load(ctx, s, dm), failed = 0;
    if (rc) return rc;
    const int threads = jm_threads(ctx->cfg.run.threads);
#pragma omp parallel num_threads(threads) reduction(| : failed)
    {
        unsigned char *pred = malloc((size_t)s->width * s->height);
        failed |= !pred;
#pragma omp for schedule(dynamic, 8)
        for (size_t i = 0; i < s->n; i++)
            if (pred && !failed) failed |= associate_frame(ctx, s, L, nl, allowed, dm, i, pred) != JM_OK;
        free(pred);
    }
    return failed ? jm_nomem(NULL) : JM_OK;
}

/* Frame i's profile around each lit light's predicted conic (prof[l * n + i]), from its image. */
typedef struct {
    const jm_scene *s;
    const light_t *L;
    int nl;
    const char *dir;
    const double *undist; /* the camera's undistortion of every pixel, NULL for a pinhole */
    jm_profile *prof;
} profile_job;

static int profile_one(void *user, size_t i)
{
    const profile_job *j = user;
    const jm_scene *s = j->s;
    const int W = s->width, H = s->height;
    int any = 0;
    for (int l = 0; l < j->nl; l++) any |= j->L[l].ok && j->L[l].state[i] == JM_LIGHT_ON;
    if (!any) return JM_OK;
    char path[4096];
    jm_image im;
    int rc = jm_path_join(path, sizeof path, j->dir, s->frames[i].name);
    if (rc || (rc = jm_image_read(path, 3, 0, &im))) return rc;
    unsigned char *white = im.width == W && im.height == H ? malloc((size_t)W * H) : NULL;
    if (im.width != W || im.height != H) rc = jm_fail(JM_ERR_INPUT, "%s: image is %dx%d, the camera %dx%d", path, im.width, im.height, W, H);
    else if (!white) rc = jm_nomem(NULL);
    const double base = jm_srgb_to_linear(s->frames[i].diffuse_w);
    const size_t n = s->n;
    for (int l = 0; l < j->nl && !rc; l++) { /* the whiteness only where the profile reads it */
        jm_shape sh;
        int box[4];
        if (!(j->L[l].ok && j->L[l].state[i] == JM_LIGHT_ON && light_shape(s->frames[i].Pm, &j->L[l], &sh))) continue;
        jm_profile_box(&s->cam, &sh.equiv, W, H, box);
        if (box[2] >= box[0] && box[3] >= box[1]) jm_whiteness_box(&im, box, white);
        jm_profile_measure(&s->cam, j->undist, &sh.equiv, white, NULL, W, H, base, &j->prof[(size_t)l * n + i]);
    }
    jm_image_free(&im);
    free(white);
    return rc;
}

/* Each light's on/off state in the frames where it is in view (issue 15): the profile of the
 * frame around its predicted conic against the profile it shows where its highlight is detected
 * (jm_profile_evidence), a detection matching the prediction counting at least half for ON,
 * decided over the whole sequence (jm_state_decide). The frames' images are read once, on
 * run.threads threads, and the camera's undistortion of each pixel computed once for all (it was
 * two thirds of the stage's time on a 300-frame 1080p walk). */
static int decide_states(jm_ctx *ctx, const jm_scene *s, light_t *L, int nl)
{
    const size_t n = s->n ? s->n : 1;
    jm_profile *prof = calloc(n * (size_t)(nl ? nl : 1), sizeof *prof); /* no pixel: no evidence */
    double *llr = malloc(sizeof *llr * n);
    unsigned char *on = malloc(n);
    int rc = prof && llr && on ? JM_OK : jm_nomem(NULL);
    char dir[4096];
    jm_ws_path(dir, sizeof dir, ctx->ws, "images");
    double *undist = NULL;
    if (!rc) rc = jm_camera_undistort_table_f64(&s->cam, s->width, s->height, &undist);
    profile_job job = {s, L, nl, dir, undist, prof};
    if (!rc) rc = jm_parallel_frames("states", s->n, ctx->cfg.run.threads, profile_one, &job);
    free(undist);
    jm_profile *det = malloc(sizeof *det * n);
    double *ev = malloc(sizeof *ev * n);
    if (!rc && (!det || !ev)) rc = jm_nomem(NULL);
    for (int l = 0; l < nl && !rc; l++) {
        if (!L[l].ok) continue;
        /* the light's own calibration (or the fitted model's, for jolimas predict): the profile
         * where its highlight is detected, and half its median evidence there */
        int nd = 0, ne = 0, calibrate = isnan(L[l].tau);
        for (size_t i = 0; i < s->n; i++)
            if (L[l].state[i] == JM_LIGHT_ON && L[l].detected[i]) det[nd++] = prof[(size_t)l * n + i];
        int have_t = !calibrate || jm_profile_template(det, nd, L[l].profile);
        for (size_t i = 0; i < s->n && have_t; i++) {
            L[l].evidence[i] = L[l].state[i] == JM_LIGHT_ON ? jm_profile_evidence(&prof[(size_t)l * n + i], L[l].profile) : NAN;
            if (L[l].state[i] == JM_LIGHT_ON && L[l].detected[i] && !isnan(L[l].evidence[i])) ev[ne++] = L[l].evidence[i];
        }
        if (calibrate && have_t) L[l].tau = 0.5 * (ne ? jm_median(ev, ne) : 1);
        const double tau = L[l].tau;
        size_t m = 0;
        for (size_t i = 0; i < s->n; i++) {
            if (L[l].state[i] != JM_LIGHT_ON) continue;
            double x = have_t ? L[l].evidence[i] : NAN;
            double r = isnan(x) ? NAN : fmax(-ctx->cfg.tracks.absent_weight, fmin(1, (x - tau) / ctx->cfg.tracks.evidence_scale));
            llr[m++] = L[l].detected[i] ? (isnan(r) ? 1 : fmax(r, 0.5)) : r; /* a detection speaks for ON */
            jm_debug("state: light %d frame %zu: %s evidence %.3f (threshold %.3f)", l, i + 1, L[l].detected[i] ? "detected" : "not detected", x, tau);
        }
        if ((rc = jm_state_decide(llr, m, ctx->cfg.tracks.switch_cost, on))) break;
        m = 0;
        for (size_t i = 0; i < s->n; i++) {
            if (L[l].state[i] != JM_LIGHT_ON) continue;
            if (!on[m++]) L[l].state[i] = JM_LIGHT_OFF, L[l].fit[i] = -1;
        }
    }
    free(det), free(ev), free(prof), free(llr), free(on);
    return rc;
}

/* lights.json: the lights that were reconstructed as ellipsoids, renumbered from 0. */
static int write_lights(jm_ctx *ctx, const jm_scene *s, light_t *L, int nl)
{
    int good = 0;
    jm_ellipsoid e;
    for (int l = 0; l < nl; l++) good += (L[l].ok && !jm_dual_to_ellipsoid(L[l].Q, &e)) || L[l].seen;
    jm_lights out;
    char **names = malloc((s->n ? s->n : 1) * sizeof *names);
    int rc = names ? jm_lights_alloc(&out, good, s->n) : jm_nomem(NULL);
    if (rc) {
        free(names);
        return rc;
    }
    for (size_t i = 0; i < s->n; i++) names[i] = s->frames[i].name;
    for (int l = 0, k = 0; l < nl && !rc; l++) {
        if (L[l].seen) { /* a detected light: its detections and states, nothing fitted */
            if ((rc = jm_lights_make_detected(&out, k))) break;
            memcpy(out.seen[k], L[l].seen, s->n * sizeof *L[l].seen);
            memcpy(out.state[k], L[l].state, s->n);
            int on = 0;
            for (size_t i = 0; i < s->n; i++) on += L[l].seen[i].a > 0;
            jm_info("quadrics: light %d is a detected light: masked in the %d frames it is detected in", k, on);
            k++;
            continue;
        }
        if (!L[l].ok || jm_dual_to_ellipsoid(L[l].Q, &e)) continue;
        memcpy(out.Q + 16 * k, L[l].Q, sizeof L[l].Q);
        memcpy(out.Q_linear + 16 * k, L[l].Q_linear, sizeof L[l].Q_linear);
        memcpy(out.half + 3 * k, L[l].h, sizeof L[l].h), memcpy(out.half2 + 3 * k, L[l].g, sizeof L[l].g);
        out.bulge[k] = L[l].bulge;
        memcpy(out.state[k], L[l].state, s->n);
        memcpy(out.evidence[k], L[l].evidence, s->n * sizeof(double));
        memcpy(out.profile[k], L[l].profile, sizeof L[l].profile);
        out.evidence_threshold[k] = L[l].tau;
        for (size_t i = 0; i < s->n; i++) {
            if (L[l].fit[i] < 0) continue;
            jm_shape sh;
            out.fit_iou[k][i] = light_shape(s->frames[i].Pm, &L[l], &sh) ? jm_ellipse_iou(&sh.equiv, &s->frames[i].dets[L[l].fit[i]].e) : 0;
        }
        out.rms_linear[k] = L[l].rms_linear;
        out.rms_refined[k] = L[l].rms_refined;
        snprintf(out.refinement[k], sizeof out.refinement[k], "%s", L[l].summary.brief);
        snprintf(out.kind_choice[k], sizeof out.kind_choice[k], "%s", L[l].choice);
        if (L[l].g[0] || L[l].g[1] || L[l].g[2]) {
            jm_info("quadrics: light %d, a panel %.3g x %.3g centred at (%.3f, %.3f, %.3f), bead %.3g %.3g %.3g, %d views, RMS %.2f px", k,
                    2 * sqrt(jm_vec3_dot(L[l].h, L[l].h)), 2 * sqrt(jm_vec3_dot(L[l].g, L[l].g)), e.center[0], e.center[1], e.center[2], e.axes[0],
                    e.axes[1], e.axes[2], L[l].nfit, L[l].rms_refined);
        } else if (L[l].h[0] || L[l].h[1] || L[l].h[2]) {
            char was[64] = "no quadric";
            if (isfinite(L[l].rms_linear)) snprintf(was, sizeof was, "RMS %.2f px as a quadric", L[l].rms_linear);
            jm_info("quadrics: light %d, a segment of length %.3g centred at (%.3f, %.3f, %.3f), bead %.3g %.3g %.3g, %d views, RMS %.2f px (%s)", k,
                    2 * sqrt(L[l].h[0] * L[l].h[0] + L[l].h[1] * L[l].h[1] + L[l].h[2] * L[l].h[2]), e.center[0], e.center[1], e.center[2], e.axes[0],
                    e.axes[1], e.axes[2], L[l].nfit, L[l].rms_refined, was);
        }
        else
            jm_info("quadrics: light %d at (%.3f, %.3f, %.3f), axes %.3g %.3g %.3g, %d views, RMS %.2f px linear, %.2f refined", k,
                    e.center[0], e.center[1], e.center[2], e.axes[0], e.axes[1], e.axes[2], L[l].nfit, L[l].rms_linear, L[l].rms_refined);
        k++;
    }
    if (nl && !good) jm_warn("quadrics: no light could be reconstructed; masks will be empty");
    if (!rc) rc = jm_lights_save(ctx->ws, &out, names, s->plane.n, s->plane.d);
    jm_lights_free(&out);
    free(names);
    return rc;
}

/* jolimas predict: the fitted workspace's lights, their states decided on the new frames. */
static int model_lights(jm_ctx *ctx, jm_scene *s)
{
    char path[4096];
    jm_lights ml;
    int rc = jm_lights_load(ctx->model_ws, 0, &ml);
    if (rc) return rc;
    int nl = ml.n;
    light_t *L = calloc((size_t)(nl ? nl : 1), sizeof *L);
    unsigned char *allowed = calloc(s->n ? s->n : 1, 1); /* nothing is fitted */
    if (!L || !allowed) rc = jm_nomem(NULL);
    for (int l = 0; l < nl && !rc; l++) {
        L[l].id = l, L[l].ok = !ml.seen[l];
        if ((rc = light_alloc(&L[l], s->n))) break;
        if (ml.seen[l]) { /* its shape is its detections in the model's own frames */
            jm_warn("quadrics: light %d of the model is a detected light: it predicts nothing in new frames and is left out", l);
            L[l].not_light = 1;
            continue;
        }
        memcpy(L[l].Q, ml.Q + 16 * l, sizeof L[l].Q);
        memcpy(L[l].Q_linear, ml.Q_linear + 16 * l, sizeof L[l].Q_linear);
        memcpy(L[l].h, ml.half + 3 * l, sizeof L[l].h), memcpy(L[l].g, ml.half2 + 3 * l, sizeof L[l].g);
        L[l].bulge = ml.bulge[l];
        L[l].rms_linear = ml.rms_linear[l];
        memcpy(L[l].profile, ml.profile[l], sizeof L[l].profile);
        L[l].tau = ml.evidence_threshold[l];
        L[l].rms_refined = ml.rms_refined[l];
        jm_lights_file_path(ctx->model_ws, path, sizeof path);
        snprintf(L[l].summary.brief, sizeof L[l].summary.brief, "from %s", path);
    }
    det_masks dm = {0};
    if (!rc) rc = associate(ctx, s, L, nl, allowed, &dm);
    det_masks_free(&dm);
    if (!rc) rc = decide_states(ctx, s, L, nl);
    if (!rc) rc = write_lights(ctx, s, L, nl);
    for (int l = 0; L && l < nl; l++) light_free(&L[l]);
    free(L);
    free(allowed);
    jm_lights_free(&ml);
    return rc;
}

/* Light l's predicted mask in frame i into pred (value 1; pred cleared): its pixel count, 0 when
 * it is not predictable or not in view there. */
static size_t light_raster(const jm_scene *s, const light_t *L, size_t i, unsigned char *pred)
{
    jm_shape sh;
    memset(pred, 0, (size_t)s->width * s->height);
    if (!s->frames[i].registered || !light_shape(s->frames[i].Pm, L, &sh) || !jm_predict_is_in_view(&sh.equiv, s->width, s->height)) return 0;
    return jm_predict_shape_raster(&s->cam, &sh, pred, s->width, s->height, 1);
}

/* A light is dropped when it lies on the plane (below), or when its predicted highlight lies
 * mostly inside another light's (on average over the frames where both are in view, more than
 * half of the smaller one's pixels are the other's): one light found twice, or a part of one,
 * e.g. from the two halves of a tube's streak split at a notch. Of the two, the one whose
 * predictions cover fewer detected pixels goes. (A flat quadric is no reason: a tube light
 * gives one.) */
static int drop_bad_lights(const jm_scene *s, light_t *L, int nl, const det_masks *dm, int *ndropped)
{
    int dropped = 0;
    *ndropped = 0;
    /* a "light" whose centre lies on the plane (within a tenth of the cameras' median height) is
     * a bright mark fixed to the surface: a light mirrored in the plane lies on the cameras' side,
     * far above it (the sharp generator tube's streak left one at 1 % of that height) */
    for (int a = 0; a < nl; a++) {
        if (!L[a].ok) continue;
        double c[3] = {L[a].Q[3] / L[a].Q[15], L[a].Q[7] / L[a].Q[15], L[a].Q[11] / L[a].Q[15]}, hgt = jm_plane_distance(&s->plane, c);
        if (hgt >= 0.1 * s->scale) continue;
        jm_warn("quadrics: track %d lies on the plane (%.2g above it, the cameras %.2g): a mark on the surface, not a light: dropped", a, hgt, s->scale);
        L[a].ok = 0, L[a].not_light = 1, dropped++;
    }
    /* per frame, each pixel's lights as bits: every light's predicted and detected-and-predicted
     * pixels, and every pair's shared pixels */
    const size_t N = (size_t)s->width * s->height, K = (size_t)(nl ? nl : 1);
    unsigned char *pred = malloc(N);
    uint16_t *bits = malloc(sizeof *bits * N);
    double *explained = calloc(K, sizeof *explained), *inside = calloc(K * K, sizeof *inside);
    size_t *area = calloc(K, sizeof *area), *both = calloc(K * K, sizeof *both);
    int *nboth = calloc(K * K, sizeof *nboth);
    if (!pred || !bits || !explained || !inside || !area || !both || !nboth) {
        free(pred), free(bits), free(explained), free(inside), free(area), free(both), free(nboth);
        return jm_nomem(NULL);
    }
    int lights = 0; /* with fewer than two, no light can be part of another */
    for (int a = 0; a < nl; a++) lights += L[a].ok;
    for (size_t i = 0; i < s->n && lights > 1; i++) {
        memset(bits, 0, sizeof *bits * N), memset(both, 0, sizeof *both * K * K);
        for (int a = 0; a < nl; a++) {
            if (!L[a].ok || !(area[a] = light_raster(s, &L[a], i, pred))) continue;
            explained[a] += (double)det_masks_hits(dm, i, pred, s->width);
            for (size_t p = 0; p < N; p++) bits[p] |= (uint16_t)(pred[p] << a);
        }
        for (size_t p = 0; p < N; p++)
            if (bits[p] & (bits[p] - 1))
                for (int a = 0; a < nl; a++)
                    for (int b = a + 1; b < nl && (bits[p] >> a & 1); b++) both[a * K + b] += bits[p] >> b & 1;
        for (int a = 0; a < nl; a++)
            for (int b = a + 1; b < nl; b++)
                if (L[a].ok && L[b].ok && area[a] && area[b])
                    inside[a * K + b] += (double)both[a * K + b] / (double)(area[a] < area[b] ? area[a] : area[b]), nboth[a * K + b]++;
    }
    for (int a = 0; a < nl; a++)
        for (int b = a + 1; b < nl; b++) {
            const int n = nboth[a * K + b];
            const double mean = n ? inside[a * K + b] / n : 0;
            if (!L[a].ok || !L[b].ok || mean <= 0.5) continue;
            const int worse = explained[a] >= explained[b] ? b : a, other = worse == a ? b : a;
            jm_warn("quadrics: track %d predicts a part of track %d's highlights (on average %.0f %% of the smaller inside the other, over %d "
                    "frames; it covers %.0f detected pixels, the other %.0f): dropped",
                    worse, other, 100 * mean, n, explained[worse], explained[other]);
            L[worse].ok = 0, L[worse].not_light = 1, dropped++;
        }
    free(pred), free(bits), free(explained), free(inside), free(area), free(both), free(nboth);
    *ndropped = dropped;
    return JM_OK;
}

/* A fit view whose detection the light's prediction matches far worse than it matches the others
 * (IoU more than 0.25 below their median) is a merged or cut blob that matched by chance: while
 * more than 4 views remain, the worst such view is dropped and the light solved again. (On
 * dev_pair_switch, fitted on 1-21, one such view of the bulb's 6 put it 11 cm off in some COLMAP
 * runs.) */
static void drop_outlier_views(const jm_scene *s, light_t *L, const jm_config *cfg)
{
    double *iou = malloc(sizeof *iou * (s->n ? s->n : 1)), *sorted = malloc(sizeof *sorted * (s->n ? s->n : 1));
    for (int round = 0; iou && sorted && round < 3; round++) {
        int nv = 0;
        size_t worst = 0;
        for (size_t i = 0; i < s->n; i++) {
            jm_shape sh;
            iou[i] = 1;
            if (L->fit[i] < 0) continue;
            iou[i] = light_shape(s->frames[i].Pm, L, &sh) ? jm_ellipse_iou(&sh.equiv, &s->frames[i].dets[L->fit[i]].e) : 0;
            sorted[nv++] = iou[i];
            if (iou[i] < iou[worst]) worst = i;
        }
        jm_debug("quadrics: track %d: %d views, worst IoU %.3f (frame %zu), median %.3f", L->id, nv, iou[worst], worst + 1, nv ? jm_median(sorted, (size_t)nv) : 0);
        if (nv <= 4 || !(iou[worst] < jm_median(sorted, (size_t)nv) - 0.25)) break;
        int kept_fit = L->fit[worst], kept_n = L->nfit;
        L->fit[worst] = -1;
        if (resolve(s, L, cfg)) { /* no solution without it: keep it */
            jm_debug("quadrics: track %d: no solution without frame %zu (%s)", L->id, worst + 1, jm_last_error());
            L->fit[worst] = kept_fit, L->nfit = kept_n;
            break;
        }
        jm_info("quadrics: track %d: frame %zu's detection matches the prediction with IoU %.2f only: solved without it", L->id, worst + 1,
                iou[worst]);
    }
    free(iou), free(sorted);
}

/* The segment fit of L on its current fit views into *sg, the solver's summary into *sum; its
 * contour RMS, NAN when it fails. It starts from L itself (from_current: a segment or a panel),
 * else from its highlights' axes, or (panel_at not NULL) as a panel whose bead is near panel_at. */
static double fit_segment(const jm_scene *s, const light_t *L, const jm_config *c, int from_current, const double *panel_at, jm_segment *sg,
                          jm_lsq_summary *sum)
{
    const double **Pv = malloc(sizeof *Pv * s->n), **Sv = malloc(sizeof *Sv * s->n);
    int *ns = malloc(sizeof *ns * s->n), nv = 0;
    jm_ellipse *ev = malloc(sizeof *ev * s->n);
    unsigned char *ends = malloc(s->n);
    double rms = NAN;
    if (Pv && Sv && ns && ev && ends) {
        for (size_t i = 0; i < s->n; i++) {
            if (L->fit[i] < 0) continue;
            const jm_det *d = &s->frames[i].dets[L->fit[i]];
            Pv[nv] = s->frames[i].Pm, Sv[nv] = d->samples, ns[nv] = d->nsamples, ev[nv] = d->e;
            ends[nv] = !d->border && !d->cut;
            nv++;
        }
        jm_segment s0;
        jm_refine_opts ro;
        refine_opts_from_config(c, &ro);
        light_segment(L, &s0);
        if ((from_current || (panel_at ? jm_panel_init(Pv, Sv, ns, nv, panel_at, s->plane.n, &s0) : jm_segment_init(Pv, ev, Sv, ns, ends, nv, s->K[0], &s0)) == JM_OK) &&
            jm_segment_refine(Pv, Sv, ns, nv, &s0, s->plane.n, ro.max_iterations, ro.loss, ro.loss_scale, sg, sum) == JM_OK)
            rms = jm_segment_rms(Pv, Sv, ns, nv, sg);
        else
            jm_debug("quadrics: track %d: no segment (%s)", L->id, jm_last_error());
    }
    free(Pv), free(Sv), free(ns), free(ev), free(ends);
    return rms;
}

static bool is_segment(const light_t *L) { return L->h[0] || L->h[1] || L->h[2]; }

/* L becomes the segment sg, fitted with contour RMS rms on its current fit views. */
static void adopt_segment(const jm_scene *s, light_t *L, const jm_segment *sg, double rms)
{
    set_segment(L, sg);
    L->rms_refined = rms;
    L->nfit = 0;
    for (size_t i = 0; i < s->n; i++) L->nfit += L->fit[i] >= 0;
}

/* How many of L's fit views its predicted shape matches as association does (ellipse IoU >= 0.5
 * with the view's detection). */
static int views_matched(const jm_scene *s, const light_t *L)
{
    int m = 0;
    for (size_t i = 0; i < s->n; i++) {
        jm_shape sh;
        m += L->fit[i] >= 0 && light_shape(s->frames[i].Pm, L, &sh) && jm_ellipse_iou(&sh.equiv, &s->frames[i].dets[L->fit[i]].e) >= 0.5;
    }
    return m;
}

/* Refits a segment light from itself on its current fit views; it stays as it was when that fails
 * or matches fewer of them (on a generator capture one such refit left a bead 0.37 m wide, RMS
 * 53246 px, matching none of its 21 views). */
static void refit_segment(const jm_scene *s, light_t *L, const jm_config *c)
{
    jm_segment sg;
    jm_lsq_summary sum;
    double rms = fit_segment(s, L, c, 1, NULL, &sg, &sum);
    if (!(rms < INFINITY)) return;
    light_t T = *L;
    set_segment(&T, &sg);
    const int now = views_matched(s, L), then = views_matched(s, &T);
    if (then >= now) adopt_segment(s, L, &sg, rms), L->summary = sum;
    else jm_debug("quadrics: track %d: its segment refitted matches %d of its views, %d before: kept as it was", L->id, then, now);
}

/* ---- the kind of each light, chosen by evidence (issue 37) ----
 *
 * A light is the paper's compact quadric or a segment (a bead swept along an axis, issue 17).
 * Which one is decided, before association, by how each predicts its track's own highlights in
 * views it was not fitted on. Both kinds are fitted on all the track's views by their own
 * procedures; its views are dealt into HELDOUT_FOLDS folds (round robin in frame order), each kind
 * is refined without one fold at a time and scored on that fold: per held-out view, the RMS
 * distance of its contour samples to the shape predicted there (INFINITY where the fit failed or
 * predicts nothing). The segment has more parameters, so it must earn them: it is taken only when
 * it predicts the held-out views better in significantly more of them than it predicts worse (a
 * one-sided sign test at 5 %, which 5 views of 5 can pass), or better by enough to pay for its
 * parameters (kind_wins); otherwise the quadric stays, as in the paper. A track of 3 or 4 views
 * has too few to hold out and is decided in-sample by the Bayesian information criterion. This replaces an axis-ratio gate (3.0, which dev_tube_laminate's 3.3 and
 * dev_checker_floor's 3.1 passed by little, and a 0.4 m generator tube did not) and a comparison
 * of in-sample RMS, which the more flexible model wins by construction (a generator ellipsoid
 * light became a segment by 0.36 px against 0.36). */
#define HELDOUT_FOLDS 5
/* A video's neighbouring frames repeat one another's evidence: the cross-validation uses at most
 * this many of a track's views, spread evenly over it in frame order (a video's keyframes by
 * default, frames.target_count). On the 1800-frame 1080p bench video all 1747 views of its one
 * track took the quadrics stage from 118 to 303 s. */
#define HELDOUT_MAX_VIEWS 60

enum { KIND_QUADRIC, KIND_SEGMENT, KIND_PANEL, KINDS };
static const char *const kind_names[KINDS] = {"quadric", "segment", "panel"};
/* Parameters, for the information criterion: a quadric 9; a segment its bead, half axis and
 * bulge; a panel its bead and two half axes. */
static const int kind_params[KINDS] = {9, 13, 15};

/* Fits light T as a kind on its fit views: a quadric linearly (that solution kept in T->Q_linear),
 * else refined from a sphere at its rays' meeting point (why the linear solution failed into
 * lin[nlin] when lin is given), then refined when the configuration says so; a segment from its
 * highlights' axes; a panel around T's own centre (the quadric's fit, or the rays' meeting
 * point). JM_OK when it worked. */
static int fit_kind(const jm_scene *s, light_t *T, const jm_config *c, int kind, char *lin, size_t nlin)
{
    if (kind != KIND_QUADRIC) {
        jm_segment sg;
        double at[3];
        memcpy(at, T->X, sizeof at);
        if (kind == KIND_PANEL && T->Q[15] != 0) at[0] = T->Q[3] / T->Q[15], at[1] = T->Q[7] / T->Q[15], at[2] = T->Q[11] / T->Q[15];
        if (!(fit_segment(s, T, c, 0, kind == KIND_PANEL ? at : NULL, &sg, &T->summary) < INFINITY)) return JM_ERR_GEOMETRY;
        set_segment(T, &sg);
        return JM_OK;
    }
    memset(T->h, 0, sizeof T->h), memset(T->g, 0, sizeof T->g), T->bulge = 0;
    if (fit_linear(s, T)) {
        if (lin) snprintf(lin, nlin, "its linear solution failed (%s)", jm_last_error());
        return sphere_start(s, T, c);
    }
    memcpy(T->Q_linear, T->Q, sizeof T->Q);
    jm_lsq_summary keep = T->summary;
    double rms = sampson_rms(s, T, T->Q);
    if (c->quadrics.refine) (void)refine_if_better(s, T, c, &rms); /* a failure keeps the linear solution */
    T->summary = keep; /* the start's summary is the linear solution's: none */
    return JM_OK;
}

/* The squared distances (pixels) of frame i's detection det's contour samples to T's predicted
 * shape, summed over the *cnt samples where it is predicted. */
static double view_ss(const jm_scene *s, const light_t *T, size_t i, int det, int *cnt)
{
    jm_segment sg;
    light_segment(T, &sg);
    const jm_det *d = &s->frames[i].dets[det];
    double ss = 0;
    long n = 0;
    jm_segment_ss(s->frames[i].Pm, &sg, d->samples, d->nsamples, &ss, &n);
    *cnt = (int)n;
    return ss;
}

/* Their RMS; INFINITY when it predicts nothing there. */
static double view_residual(const jm_scene *s, const light_t *T, size_t i, int det)
{
    int cnt;
    const double ss = view_ss(s, T, i, det, &cnt);
    return cnt ? sqrt(ss / cnt) : INFINITY;
}

/* Each of K's nv fit views' held-out residual, K a kind fitted on all of them, into res[nv] (views
 * in frame order): per fold, on its own thread, K refined without that fold's views, starting from
 * itself (a warm start, the same for every kind: a segment started afresh from 4 views' axes failed in 3 of
 * dev_checker_floor's 5 folds where the 5 views gave one; without refinement, the quadric's own
 * start on the remaining views). */
static int heldout_residuals(const jm_scene *s, const light_t *K, const jm_config *c, int kind, int nv, double *res)
{
    const int folds = nv < HELDOUT_FOLDS ? nv : HELDOUT_FOLDS;
    int failed = 0;
    /* the folds are independent: one thread each, up to run.threads */
#pragma omp parallel for schedule(dynamic, 1) num_threads(jm_threads(c->run.threads)) reduction(| : failed)
    for (int f = 0; f < folds; f++) {
        light_t T = *K;
        if (!(T.fit = malloc(sizeof *T.fit * s->n))) {
            failed = 1;
            continue;
        }
        int v = 0, ok;
        for (size_t i = 0; i < s->n; i++) T.fit[i] = K->fit[i] >= 0 && v++ % folds == f ? -1 : K->fit[i];
        if (kind != KIND_QUADRIC) {
            jm_segment sg;
            if ((ok = fit_segment(s, &T, c, 1, NULL, &sg, &T.summary) < INFINITY)) set_segment(&T, &sg);
        } else {
            ok = (c->quadrics.refine ? refine_views(s, &T, c, K->Q, T.Q) : fit_kind(s, &T, c, kind, NULL, 0)) == JM_OK;
        }
        v = 0;
        for (size_t i = 0; i < s->n; i++)
            if (K->fit[i] >= 0 && v++ % folds == f) res[v - 1] = ok ? view_residual(s, &T, i, K->fit[i]) : INFINITY;
        free(T.fit);
    }
    return failed ? jm_nomem(NULL) : JM_OK;
}

/* In-sample evidence where too few views can be held out: the Bayesian information criterion of
 * T's contour residuals over all its fit views' samples, N ln(RSS / N) + k ln N, k the kind's
 * parameters (kind_params); INFINITY when it predicts nothing in one of them. */
static double kind_bic(const jm_scene *s, const light_t *T, int kind)
{
    double rss = 0;
    long n = 0;
    for (size_t i = 0; i < s->n; i++) {
        if (T->fit[i] < 0) continue;
        int m;
        rss += view_ss(s, T, i, T->fit[i], &m);
        if (!m) return INFINITY;
        n += m;
    }
    return n ? n * log(rss / n + 1e-300) + kind_params[kind] * log((double)n) : INFINITY;
}

/* Whether kind b (held-out residuals rb over nv views) predicts them better than the simpler kind a
 * (ra): by count, in significantly more views than worse (the sign test above), or by size, where
 * the count cannot tell (a few views worse by little): taking each held-out view as one
 * observation whose RMS residual is its contour's scale, b's log-likelihood gain over a,
 * sum ln(ra / rb), exceeds the information criterion's price of b's extra parameters,
 * (kb - ka) / 2 ln nv (jm_heldout_prefers). A fresh COLMAP model of dev_pair_switch's video (10
 * keyframes): its tube better in 10 of 14 views, 4 worse (p = 0.09), held-out medians 1.16 px
 * against 2.67, gain 7.1 against 5.3: a segment. What the count decides stays as it was (a bulb
 * whose segment is better in 6 of 6 views by 0.3-24 %, gain 0.42 against 3.6). Appends the
 * evidence to why. */
static int kind_wins(int a, const double *ra, int b, const double *rb, int nv, char *why, size_t whylen)
{
    jm_heldout_evidence e;
    const int wins = jm_heldout_prefers(ra, rb, nv, kind_params[b] - kind_params[a], &e);
    const size_t used = strlen(why);
    snprintf(why + used, whylen - used, "%sthe %s predicts %d better, %d worse than the %s (sign test p = %.2g; log-likelihood gain %.3g for %.3g)",
             used ? "; " : "", kind_names[b], e.better, e.worse, kind_names[a], e.p, e.gain, e.price);
    return wins;
}

/* The kind the evidence picks among T's fitted kinds (ok[k]) over nv views, -1 for none: the one
 * that fits when only one does; else by cross-validation (5 views or more: the quadric, unless a
 * richer kind beats the kind kept so far, kind_wins) or by the information criterion (3-4 views).
 * why[whylen] receives the evidence. */
static int decide_kind(const jm_scene *s, const light_t *T, const int *ok, int nv, const jm_config *c, char *why, size_t whylen)
{
    int best = -1, nok = 0;
    for (int k = 0; k < KINDS; k++) nok += ok[k];
    if (nok <= 1) {
        for (int k = 0; k < KINDS; k++)
            if (ok[k]) best = k;
        snprintf(why, whylen, "%s", best < 0 ? "no quadric, segment or panel fits its views" : best == KIND_QUADRIC ? "no segment or panel fits its views"
                                      : best == KIND_SEGMENT                         ? "no quadric or panel fits its views"
                                                                                     : "no quadric or segment fits its views");
    } else if (nv >= 5) {
        double *r[KINDS] = {NULL};
        int rc = JM_OK;
        for (int k = 0; k < KINDS && !rc; k++)
            if (ok[k]) rc = (r[k] = malloc(sizeof *r[k] * (size_t)nv)) ? heldout_residuals(s, &T[k], c, k, nv, r[k]) : jm_nomem(NULL);
        snprintf(why, whylen, "%d-fold cross-validation over %d views: ", nv < HELDOUT_FOLDS ? nv : HELDOUT_FOLDS, nv);
        const size_t head = strlen(why);
        for (int k = 0; k < KINDS && !rc; k++) {
            if (!ok[k]) continue;
            if (best < 0) best = k;
            else if (kind_wins(best, r[best], k, r[k], nv, why + head, whylen - head)) best = k;
        }
        for (int k = 0; k < KINDS && !rc; k++) { /* each kind's median held-out residual */
            double *d = malloc(sizeof *d * (size_t)nv);
            int m = 0;
            for (int v = 0; d && r[k] && v < nv; v++)
                if (isfinite(r[k][v])) d[m++] = r[k][v];
            const size_t used = strlen(why);
            if (ok[k] && m) snprintf(why + used, whylen - used, "; %s median %.2f px over %d", kind_names[k], jm_median(d, (size_t)m), m);
            else if (ok[k]) snprintf(why + used, whylen - used, "; %s none predicted", kind_names[k]);
            free(d);
        }
        for (int k = 0; k < KINDS; k++) free(r[k]);
    } else {
        double bic[KINDS];
        snprintf(why, whylen, "%d views, too few to cross-validate: information criterion", nv);
        for (int k = 0, listed = 0; k < KINDS; k++) {
            bic[k] = ok[k] ? kind_bic(s, &T[k], k) : INFINITY;
            if (ok[k] && (best < 0 || bic[k] < bic[best])) best = k;
            const size_t used = strlen(why);
            if (ok[k]) snprintf(why + used, whylen - used, "%s %.1f as a %s", listed++ ? "," : "", bic[k], kind_names[k]);
        }
    }
    return best;
}

/* Track L's kind by the evidence of its own views (above; at most HELDOUT_MAX_VIEWS of them,
 * spread evenly): the quadric, unless the segment beats it, then the panel if it beats the kind
 * kept so far (a simpler kind is kept unless a richer one earns its parameters); its start on all
 * of them: the quadric's linear solution (or, when that is no ellipsoid, its refinement from a
 * sphere at the rays' meeting point), the segment from its highlights' axes, the panel around the
 * quadric's centre; another kind when one fails. */
static void choose_kind(const jm_scene *s, light_t *L, const jm_config *c)
{
    int all = 0, nv;
    for (size_t i = 0; i < s->n; i++) all += L->fit[i] >= 0;
    light_t T[KINDS] = {*L, *L, *L};
    int *sub = NULL;
    if ((nv = all) > HELDOUT_MAX_VIEWS && (sub = malloc(sizeof *sub * s->n))) {
        long v = 0; /* view v is kept where floor(v M / all) steps: exactly M of them */
        for (size_t i = 0; i < s->n; i++) {
            sub[i] = L->fit[i] >= 0 && v * HELDOUT_MAX_VIEWS / all != (v + 1) * HELDOUT_MAX_VIEWS / all ? L->fit[i] : -1;
            v += L->fit[i] >= 0;
        }
        for (int k = 0; k < KINDS; k++) T[k].fit = sub;
        nv = HELDOUT_MAX_VIEWS;
    }
    char lin[512] = "", why[512] = "", of[32] = "";
    int ok[KINDS];
    ok[KIND_QUADRIC] = fit_kind(s, &T[KIND_QUADRIC], c, KIND_QUADRIC, lin, sizeof lin) == JM_OK;
    if (ok[KIND_QUADRIC]) memcpy(T[KIND_PANEL].Q, T[KIND_QUADRIC].Q, sizeof T[KIND_PANEL].Q); /* the panel's centre */
    else memset(T[KIND_PANEL].Q, 0, sizeof T[KIND_PANEL].Q);
    /* a panel (two half axes) is tried only where views can be held out: on dev_tiles_fine a
     * 3-view fragment of the tube won the information criterion as a panel (260 against 292 as a
     * quadric), and association then left the tube's segment 5 fewer views (held-out IoU 0.902 ->
     * 0.875) */
    for (int k = KIND_SEGMENT; k < KINDS; k++) ok[k] = nv >= (k == KIND_PANEL ? HELDOUT_FOLDS : 3) && fit_kind(s, &T[k], c, k, NULL, 0) == JM_OK;
    if (sub) snprintf(of, sizeof of, " (of %d)", all);
    const int best = decide_kind(s, T, ok, nv, c, why, sizeof why);
    snprintf(L->choice, sizeof L->choice, "%s%s: %s", best < 0 ? "none" : kind_names[best], of, why);
    const int subsampled = sub != NULL;
    free(sub);
    for (int k = 0; k < KINDS; k++) T[k].fit = L->fit; /* all the views again */
    if (best == KIND_SEGMENT || best == KIND_PANEL) {
        light_t *Tb = &T[best];
        jm_segment sg, all_sg;
        jm_lsq_summary sum = Tb->summary, all_sum;
        light_segment(Tb, &sg);
        if (subsampled && fit_segment(s, Tb, c, 1, NULL, &all_sg, &all_sum) < INFINITY) /* on all the views, from the choice's */
            sg = all_sg, sum = all_sum, set_segment(Tb, &sg);
        adopt_segment(s, L, &sg, sampson_rms(s, Tb, Tb->Q));
        L->summary = sum;
        memcpy(L->Q_linear, sg.Q, sizeof sg.Q);
        /* a segment's or panel's "linear" RMS: the quadric's it was preferred to */
        L->rms_linear = ok[KIND_QUADRIC] && !lin[0] ? sampson_rms(s, &T[KIND_QUADRIC], T[KIND_QUADRIC].Q) : NAN;
        L->ok = 1, L->segment_tried = 1;
        jm_info("quadrics: track %d is a %s (RMS %.2f px%s%s)%s: %s", L->id, kind_names[best], L->rms_refined, lin[0] ? "; " : "", lin, of, why);
        return;
    }
    if (!(L->ok = best == KIND_QUADRIC)) {
        jm_warn("quadrics: track %d: %s%s%s: dropped", L->id, why, lin[0] ? "; " : "", lin);
        return;
    }
    /* the quadric starts as its linear solution, else as the sphere's refinement (on all its views) */
    light_t *Tq = &T[KIND_QUADRIC];
    if (subsampled) {
        lin[0] = 0;
        if (fit_linear(s, L)) snprintf(lin, sizeof lin, "its linear solution failed (%s)", jm_last_error()), L->ok = sphere_start(s, L, c) == JM_OK;
    } else {
        memcpy(L->Q, lin[0] ? Tq->Q : Tq->Q_linear, sizeof L->Q);
        L->nfit = Tq->nfit;
        if (lin[0]) L->summary = Tq->summary;
    }
    if (lin[0]) jm_warn("quadrics: track %d: %s; refined from a sphere at the rays' meeting point instead", L->id, lin);
    jm_debug("quadrics: track %d: %s", L->id, L->choice);
}

/* A quadric or a panel that explains fewer than 3 of its track's views after association (the
 * evidence that it is the wrong kind) started again as a segment from the track's own views,
 * once; 1 when that worked. On a generator tube a linear quadric from 4 views matched 1; on a CI
 * COLMAP model of dev_pair_switch's video with 10 keyframes its bulb's 6-view track won as a
 * panel, which matched 2: the bulb became two "detected" lights, its core less than half masked
 * in 8 of 23 frames. */
static int segment_from_track(const jm_scene *s, light_t *L, const jm_config *c, int views)
{
    const int panel = L->g[0] || L->g[1] || L->g[2]; /* restarted, it is a segment, which is never restarted */
    if (!panel && (is_segment(L) || L->segment_tried)) return 0;
    L->segment_tried = 1;
    int *now = malloc(sizeof *now * (s->n ? s->n : 1)), nt = 0;
    if (!now) return 0;
    memcpy(now, L->fit, sizeof *now * s->n);
    memcpy(L->fit, L->track_fit, sizeof *now * s->n);
    for (size_t i = 0; i < s->n; i++) nt += L->fit[i] >= 0;
    jm_segment sg;
    jm_lsq_summary sum;
    double rms = fit_segment(s, L, c, 0, NULL, &sg, &sum);
    if (rms < INFINITY) {
        L->summary = sum;
        adopt_segment(s, L, &sg, rms);
        memcpy(L->Q_linear, sg.Q, sizeof sg.Q);
        L->rms_linear = NAN;
        jm_warn("quadrics: track %d: its %s explains %d views after association: started as a segment from the track's own %d views "
                "instead, RMS %.2f px", L->id, panel ? "panel" : "quadric", views, nt, rms);
    } else {
        memcpy(L->fit, now, sizeof *now * s->n);
    }
    free(now);
    return rms < INFINITY;
}

/* Associates detections with the lights and refits them twice (three times when a light changed
 * kind in the second pass), then refines each. */
static int fit_lights(jm_ctx *ctx, jm_scene *s, light_t *L, int nl, const unsigned char *allowed, det_masks *dm)
{
    int rc = JM_OK;
    for (int pass = 0, passes = 2; pass < passes && !rc; pass++) {
        if ((rc = associate(ctx, s, L, nl, allowed, dm))) break;
        for (int l = 0; l < nl; l++) {
            if (!L[l].ok) continue;
            int views = 0;
            for (size_t i = 0; i < s->n; i++) views += L[l].fit[i] >= 0;
            if (views < 3 && segment_from_track(s, &L[l], &ctx->cfg, views)) {
                if (pass == passes - 1 && passes == 2) passes = 3; /* its views are associated once more */
                continue;
            }
            if (views < 3) { /* a light needs 3 views: the detections matching this one went to others */
                jm_warn("quadrics: track %d: %d views matched after association, need at least 3: dropped", l, views);
                L[l].ok = 0;
                continue;
            }
            if (is_segment(&L[l])) refit_segment(s, &L[l], &ctx->cfg);
            else if (resolve(s, &L[l], &ctx->cfg))
                jm_debug("quadrics: track %d: refit on %d views failed (%s); keeping the previous fit", l, L[l].nfit, jm_last_error());
        }
    }
    for (int l = 0; l < nl && !rc; l++) {
        if (!L[l].ok || is_segment(&L[l])) continue; /* a segment was refined with its refit */
        drop_outlier_views(s, &L[l], &ctx->cfg);
        memcpy(L[l].Q_linear, L[l].Q, sizeof L[l].Q);
        L[l].rms_linear = sampson_rms(s, &L[l], L[l].Q);
        L[l].rms_refined = L[l].rms_linear;
        if (ctx->cfg.quadrics.refine && refine_if_better(s, &L[l], &ctx->cfg, &L[l].rms_refined))
            jm_warn("quadrics: track %d: refinement failed (%s); keeping the linear solution", l, jm_last_error());
    }
    return rc;
}

/* The share of 25 points spread over ellipse e (its centre, and 8 on each of 3 rings) that lie
 * inside shape sh. */
static double share_inside(const jm_shape *sh, const jm_ellipse *e)
{
    int in = 0, n = 0;
    const double c = cos(e->theta), s = sin(e->theta);
    for (int ring = 0; ring <= 3; ring++)
        for (int k = 0; k < (ring ? 8 : 1); k++, n++) {
            const double r = ring / 3.5, phi = 2 * M_PI * k / 8, x = r * e->a * cos(phi), y = r * e->b * sin(phi);
            const double u = e->cx + c * x - s * y, v = e->cy + s * x + c * y;
            in += jm_shape_has_point(sh, u, v);
        }
    return (double)in / n;
}

/* The fitted light that explains detection e of frame i, or -1: its prediction there is e (ellipse
 * IoU >= 0.5, as association) or holds at least half of e (a part of its highlight, e.g. a tube's
 * split streak). */
static int claimed(const jm_scene *s, const light_t *L, int nl, size_t i, const jm_ellipse *e)
{
    for (int m = 0; m < nl; m++) {
        jm_shape sh;
        if (L[m].ok && L[m].state[i] == JM_LIGHT_ON && light_shape(s->frames[i].Pm, &L[m], &sh) &&
            (jm_ellipse_iou(&sh.equiv, e) >= 0.5 || share_inside(&sh, e) >= 0.5))
            return m;
    }
    return -1;
}

/* Nothing seen is dropped (issue 37). The fitted highlights that no fitted light's prediction
 * matches in its frame (every registered frame; not a plane mark's of tracks.json, nor a track's
 * dropped as no light) are followed frame to frame (jm_chains_link, across one missed frame); a
 * chain of at least 3 is a light of kind "detected", ON where it is detected, its shape there its
 * detection, OUT elsewhere (predicted nowhere else): a light that moves (a swinging pendant), a
 * track no kind explains, a light the tracks missed. Unless the chain's own rays say it is no
 * light at all (jm_chain_classify: a lit surface, on or above the plane, whose rays meet within
 * FIXED_PX over at least tracks.min_spread_deg). New lights are appended to *L, at most
 * JM_MAX_LIGHTS in all, the longest chains first. */
static int keep_detected(const jm_ctx *ctx, const jm_scene *s, light_t **Lp, int *nlp, const jm_tracks *tr)
{
    const double FIXED_PX = 2; /* a fixed point's rays reproject within the detections' centre noise */
    light_t *L = *Lp;
    const int nl = *nlp;
    size_t total = 0, *first = malloc(sizeof *first * (s->n + 1));
    if (!first) return jm_nomem(NULL);
    for (size_t i = 0; i < s->n; i++) first[i] = total, total += (size_t)s->frames[i].ndet;
    first[s->n] = total;
    const size_t T = total ? total : 1;
    unsigned char *skip = calloc(T, 1);
    jm_chain_obs *o = malloc(sizeof *o * T);
    int *det = malloc(sizeof *det * T), *next = malloc(sizeof *next * T), *prev = malloc(sizeof *prev * T), *idx = malloc(sizeof *idx * T);
    int *heads = malloc(sizeof *heads * T), *len = malloc(sizeof *len * T), n = 0, nh = 0, kept = 0;
    int rc = skip && o && det && next && prev && idx && heads && len ? JM_OK : jm_nomem(NULL);
    for (int q = 0; q < tr->nobjects + tr->nlights && !rc; q++) { /* plane marks, and tracks that are no light */
        const int l = q - tr->nobjects;
        const jm_track *k = l < 0 ? &tr->objects[q] : &tr->lights[l];
        if (l >= 0 && !(l < nl && L[l].not_light)) continue;
        for (int j = 0; j < k->n; j++)
            if (k->dets[j][0] >= 0 && (size_t)k->dets[j][0] < s->n && k->dets[j][1] >= 0 && k->dets[j][1] < s->frames[k->dets[j][0]].ndet)
                skip[first[k->dets[j][0]] + (size_t)k->dets[j][1]] = 1;
    }
    for (size_t i = 0; i < s->n && !rc; i++)
        for (int d = 0; d < s->frames[i].ndet && s->frames[i].registered; d++) {
            const jm_det *x = &s->frames[i].dets[d];
            const int by = x->fit_ok && !skip[first[i] + (size_t)d] ? claimed(s, L, nl, i, &x->e) : -2;
            if (by >= 0) jm_debug("quadrics: frame %zu: highlight %d is track %d's", i + 1, d, by);
            if (by == -1) det[n] = d, o[n++] = (jm_chain_obs){(int)i, s->frames[i].P, x->u, x->v, x->e.a};
        }
    if (!rc) jm_chains_link(o, n, &s->plane, 2, 0.5 * s->scale, 10 * s->scale, next, prev);
    for (int a = 0; a < n && !rc; a++) {
        int m = 0;
        for (int b = a; b >= 0 && prev[a] < 0; b = next[b]) m++;
        if (m >= 3) heads[nh] = a, len[nh++] = m;
    }
    for (int x = 1; x < nh; x++) /* longest first */
        for (int y = x; y > 0 && len[y] > len[y - 1]; y--) {
            int t = heads[y];
            heads[y] = heads[y - 1], heads[y - 1] = t, t = len[y], len[y] = len[y - 1], len[y - 1] = t;
        }
    for (int q = 0; q < nh && !rc; q++) {
        int m = 0;
        for (int b = heads[q]; b >= 0; b = next[b]) idx[m++] = b;
        double X[3], px;
        const jm_chain_kind kind = jm_chain_classify(o, idx, m, &s->plane, FIXED_PX, ctx->cfg.tracks.min_spread_deg, ctx->cfg.tracks.min_height * s->scale, X, &px);
        const int f0 = o[idx[0]].frame + 1, f1 = o[idx[m - 1]].frame + 1;
        if (kind == JM_CHAIN_SURFACE) {
            const double h = jm_plane_distance(&s->plane, X);
            jm_warn("quadrics: the %d highlights of frames %d-%d are a lit surface, not a reflection: the cameras' rays meet within %.2f px at "
                    "(%.3f, %.3f, %.3f), %.2g %s the plane (the cameras %.2g): no light",
                    m, f0, f1, px, X[0], X[1], X[2], fabs(h), h >= 0 ? "above" : "below", s->scale);
            continue;
        }
        if (nl + kept >= JM_MAX_LIGHTS) {
            jm_warn("quadrics: the %d highlights of frames %d-%d that no light explains are left out: %d lights already", m, f0, f1, JM_MAX_LIGHTS);
            continue;
        }
        light_t *grown = realloc(L, sizeof *L * (size_t)(nl + kept + 1));
        if (!grown) { rc = jm_nomem(NULL); break; }
        light_t *D = &(L = grown)[nl + kept++];
        memset(D, 0, sizeof *D);
        D->id = nl + kept - 1;
        if ((rc = light_alloc(D, s->n)) || (!(D->seen = calloc(s->n ? s->n : 1, sizeof *D->seen)) && (rc = jm_nomem(NULL)))) break;
        for (int k = 0; k < m; k++) D->seen[o[idx[k]].frame] = s->frames[o[idx[k]].frame].dets[det[idx[k]]].e, D->state[o[idx[k]].frame] = JM_LIGHT_ON;
        char why[160];
        if (kind == JM_CHAIN_MIRROR) snprintf(why, sizeof why, "their rays meet within %.2f px at a fixed light's mirror image, but no track holds them", px);
        else snprintf(why, sizeof why, "a light that moves, one the tracks missed or one no kind explains (their rays meet within %.1f px RMS at best)", px);
        jm_warn("quadrics: the %d highlights of frames %d-%d, that no fitted light explains, are kept as a light of kind \"detected\", masked "
                "where detected and predicted nowhere else: %s",
                m, f0, f1, why);
    }
    *Lp = L, *nlp = nl + kept;
    free(first), free(skip), free(o), free(det), free(next), free(prev), free(idx), free(heads), free(len);
    return rc;
}

int jm_stage_quadrics(jm_ctx *ctx)
{
    jm_scene s;
    int rc = jm_scene_load(ctx->ws, 1, &s);
    if (rc) return rc;
    if (ctx->model_ws[0]) {
        rc = model_lights(ctx, &s);
        jm_scene_free(&s);
        return rc;
    }
    jm_tracks tr;
    if ((rc = jm_tracks_load(ctx->ws, &tr))) { jm_scene_free(&s); return rc; }
    int nl = tr.nlights;
    if (nl > JM_MAX_LIGHTS) nl = JM_MAX_LIGHTS; /* tracks finds at most this many */
    light_t *L = calloc((size_t)(nl ? nl : 1), sizeof *L);
    unsigned char *allowed = malloc(s.n ? s.n : 1);
    if (!L || !allowed) { rc = jm_nomem(NULL); goto out; }
    if ((rc = jm_parse_frame_ranges(ctx->cfg.quadrics.fit_frames, s.n, allowed))) goto out;
    for (int l = 0; l < nl; l++) {
        L[l].id = l;
        if ((rc = light_alloc(&L[l], s.n))) goto out;
        const jm_track *k = &tr.lights[l];
        for (int j = 0; j < k->n; j++) {
            size_t fi = (size_t)k->dets[j][0];
            int di = k->dets[j][1];
            if (k->dets[j][0] >= 0 && fi < s.n && allowed[fi] && di >= 0 && di < s.frames[fi].ndet && s.frames[fi].dets[di].fit_ok)
                L[l].fit[fi] = L[l].track_fit[fi] = di;
        }
        memcpy(L[l].X, k->point, sizeof L[l].X);
        choose_kind(&s, &L[l], &ctx->cfg);
    }
    /* all once more when a duplicate light is dropped, so the survivor gets the detections the
     * duplicate had taken */
    det_masks dm = {0};
    for (int round = 0, dropped = 1; round < 2 && !rc && dropped; round++)
        if (!(rc = fit_lights(ctx, &s, L, nl, allowed, &dm))) rc = drop_bad_lights(&s, L, nl, &dm, &dropped);
    if (!rc) rc = keep_detected(ctx, &s, &L, &nl, &tr);
    det_masks_free(&dm);
    if (!rc) rc = decide_states(ctx, &s, L, nl);
    if (!rc) rc = write_lights(ctx, &s, L, nl);
out:
    for (int l = 0; L && l < nl; l++) light_free(&L[l]);
    free(L);
    free(allowed);
    jm_tracks_free(&tr);
    jm_scene_free(&s);
    return rc;
}
