#include "localise.h"

#include "../core/log.h"
#include "../core/numeric.h"
#include "../core/status.h"
#include "../io/cv.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Lucas-Kanade's pyramid: 3 levels above the frame up to 2048 px, one more per doubling beyond, so
 * the coarsest level stays about 240 px wide and its 21 px window covers the same share of a
 * handheld step. A 3840x2160 walk (bench_video 600) with 3 levels lost 15 of 540 frames, their
 * tracks cut to 23-29 points by steps the window could not span; with 4 none. */
#define FLOW_LEVELS 3
#define FLOW_LEVEL_PX 2048

static int flow_levels(const jm_image *img)
{
    int levels = FLOW_LEVELS;
    for (long side = img->width > img->height ? img->width : img->height; side > FLOW_LEVEL_PX; side /= 2) levels++;
    return levels;
}

#define MIN_PLANE_POINTS 8
/* Keypoints tracked from a keyframe: PnP's pose saturates long before 1500 (the 1920x1080
 * generator video: 1500 -> 500 moved the 60 localised poses by 0.0003 deg median, 0.02 max, and
 * test_everyframe's errors stayed 0.22 mm / 0.08-0.09 deg) and Lucas-Kanade's cost does not:
 * 160 -> 121 ms a frame on one core (bench_localise) */
#define MAX_TRACKED 500

void jm_localise_opts_init(jm_localise_opts *o)
{
    *o = (jm_localise_opts){30, 0.5, 2.0, 3.0, 0, 1.0, 1};
}

/* A keyframe's triangulated keypoint tracked into a frame: where (OpenCV's pixel convention), where
 * it was in its keyframe, its point (index into the model) and which keyframe (0: before, 1: after). */
typedef struct {
    float x, y, kx, ky;
    size_t pt;
    int side;
} obs_t;

typedef struct {
    obs_t *v;
    size_t n, cap;
} obs_list;

static int push(obs_list *l, obs_t o)
{
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 256;
        obs_t *v = realloc(l->v, cap * sizeof *v);
        if (!v) return jm_nomem("localise");
        l->v = v, l->cap = cap;
    }
    l->v[l->n++] = o;
    return JM_OK;
}

typedef struct {
    long long id;
    size_t idx;
} idmap_t;

static int cmp_id(const void *a, const void *b)
{
    long long x = ((const idmap_t *)a)->id, y = ((const idmap_t *)b)->id;
    return (x > y) - (x < y);
}

/* The tracks flagged in ok kept (their new positions pb into pa, with their key positions pk and
 * points pt); returns their count. */
static int keep(float *pa, const float *pb, float *pk, size_t *pt, const unsigned char *ok, int n)
{
    int k = 0;
    for (int i = 0; i < n; i++)
        if (ok[i]) pa[2 * k] = pb[2 * i], pa[2 * k + 1] = pb[2 * i + 1], pk[2 * k] = pk[2 * i], pk[2 * k + 1] = pk[2 * i + 1], pt[k++] = pt[i];
    return k;
}

/* Frames of a handheld walk turn by several degrees: a patch of the keyframe no longer looks like
 * its image a few frames on, and Lucas-Kanade's shifted window settles up to a pixel off. So the
 * keyframe is warped by the homography its tracks pk -> pa imply (the plane's, where most points
 * lie) and each point tracked again from there, straight from the keyframe, starting at pa: pb and
 * ok get the result. Without a homography (too few tracks) the tracks are kept as they are. */
static int refine(const jm_image *key, const jm_flow_pyr *img, const float *pk, const float *pa, int n, double fb, float *pb, unsigned char *ok)
{
    double H[9];
    size_t m = n > 0 ? (size_t)n : 1;
    unsigned char *inl = malloc(m);
    float *q = malloc(2 * m * sizeof *q);
    int rc = inl && q ? JM_OK : jm_nomem("localise");
    if (n <= 0) n = 0;
    memcpy(pb, pa, 2 * (size_t)n * sizeof *pb);
    memset(ok, 1, (size_t)n);
    if (!rc && n >= MIN_PLANE_POINTS && !jm_cv_ransac(pk, pa, n, false, 3.0, H, inl)) {
        jm_image w;
        for (int i = 0; i < n; i++) {
            double u, v;
            jm_homography_apply(H, pk[2 * i], pk[2 * i + 1], &u, &v);
            q[2 * i] = (float)u, q[2 * i + 1] = (float)v;
        }
        jm_flow_pyr *wp = NULL;
        if (!(rc = jm_cv_warp(key, H, &w)) && !(rc = jm_cv_flow_pyr(&w, 1, &wp))) rc = jm_cv_flow_pyrs(wp, img, q, n, pb, true, 1, fb, ok);
        jm_cv_flow_pyr_free(wp);
        jm_image_free(&w);
    } else if (!rc) {
        jm_clear_error(); /* no homography: not an error */
    }
    free(inl), free(q);
    return rc;
}

/* Tracks the key's observations (imgs[0] = the keyframe) through imgs[1..cnt-1] in turn; what
 * survives each step is pushed to lists[s - 1]. */
static int track_chain(const jm_colmap_image *key, const idmap_t *map, size_t np, jm_image *const *imgs, size_t cnt, int side, double fb,
                       obs_list *const *lists)
{
    size_t cap = key->npoints2d ? key->npoints2d : 1;
    float *pa = malloc(6 * cap * sizeof(float)), *pb = pa ? pa + 2 * cap : NULL, *pk = pa ? pb + 2 * cap : NULL;
    size_t *pt = malloc(cap * sizeof *pt);
    unsigned char *ok = malloc(cap);
    int rc = pa && pt && ok ? JM_OK : jm_nomem("localise"), n = 0;
    size_t tri = 0, taken = 0;
    for (size_t i = 0; i < key->npoints2d; i++) tri += key->points2d[i].point3d_id >= 0;
    for (size_t i = 0; i < key->npoints2d && !rc; i++) {
        idmap_t q = {key->points2d[i].point3d_id, 0}, *hit = q.id >= 0 ? bsearch(&q, map, np, sizeof q, cmp_id) : NULL;
        if (!hit) continue;
        /* at most MAX_TRACKED of them, evenly through the keypoints (SIFT's order: by scale) */
        if (tri > MAX_TRACKED && (taken++ * MAX_TRACKED) % tri >= MAX_TRACKED) continue;
        pa[2 * n] = pk[2 * n] = (float)(key->points2d[i].x - 0.5), pa[2 * n + 1] = pk[2 * n + 1] = (float)(key->points2d[i].y - 0.5);
        pt[n++] = hit->idx;
    }
    /* each image's pyramid built once: the step before's next image is this step's previous one */
    jm_flow_pyr *prev = NULL, *cur = NULL;
    const int levels = cnt > 1 ? flow_levels(imgs[1]) : 0;
    if (!rc && cnt > 1 && n > 0) rc = jm_cv_flow_pyr(imgs[0], levels, &prev);
    for (size_t s = 1; s < cnt && !rc && n > 0; s++) {
        if ((rc = jm_cv_flow_pyr(imgs[s], levels, &cur)) || (rc = jm_cv_flow_pyrs(prev, cur, pa, n, pb, false, levels, fb, ok))) break;
        n = keep(pa, pb, pk, pt, ok, n);
        if ((rc = refine(imgs[0], cur, pk, pa, n, fb, pb, ok))) break;
        n = keep(pa, pb, pk, pt, ok, n);
        for (int i = 0; i < n && !rc; i++) rc = push(lists[s - 1], (obs_t){pa[2 * i], pa[2 * i + 1], pk[2 * i], pk[2 * i + 1], pt[i], side});
        jm_cv_flow_pyr_free(prev), prev = cur, cur = NULL;
    }
    jm_cv_flow_pyr_free(prev), jm_cv_flow_pyr_free(cur);
    free(pa), free(pt), free(ok);
    return rc;
}

/* The plane check from keyframe key (on `side` of the frame): the homography RANSAC fits to its
 * tracked plane points (from the images alone) against the one the plane and the two poses induce: the median distance
 * between where the two put those points (undistorted pixels; NAN: too few points or no fit). */
static double plane_check(const jm_colmap_model *m, const jm_camera *cam, const double K[9], const jm_plane *pl, const obs_list *l,
                          const jm_colmap_image *key, int side, const double R[9], const double t[3], const jm_localise_opts *o)
{
    double Rk[9], Hk[9], Hki[9], Hf[9], H[9], Hi[9];
    jm_quat_to_R(key->q, Rk);
    jm_plane_homography(pl, K, Rk, key->t, Hk);
    jm_plane_homography(pl, K, R, t, Hf);
    if (jm_mat3_inverse(Hk, Hki)) return NAN;
    jm_mat3_mul(Hf, Hki, H);
    float *pa = malloc((l->n ? l->n : 1) * 4 * sizeof(float)), *pb = pa ? pa + 2 * l->n : NULL;
    unsigned char *inl = malloc(l->n ? l->n : 1);
    double *d = malloc((l->n ? l->n : 1) * sizeof *d), res = NAN;
    int on = 0;
    for (size_t i = 0; pa && inl && d && i < l->n; i++) {
        const obs_t *ob = &l->v[i];
        if (ob->side != side || fabs(jm_plane_distance(pl, m->points[ob->pt].xyz)) > o->plane_px) continue;
        double ku, kv, fu, fv;
        jm_camera_undistort_pixel(cam, ob->kx + 0.5, ob->ky + 0.5, &ku, &kv);
        jm_camera_undistort_pixel(cam, ob->x + 0.5, ob->y + 0.5, &fu, &fv);
        pa[2 * on] = (float)ku, pa[2 * on + 1] = (float)kv, pb[2 * on] = (float)fu, pb[2 * on + 1] = (float)fv;
        on++;
    }
    if (pa && inl && d && on >= MIN_PLANE_POINTS && !jm_cv_ransac(pa, pb, on, false, o->ransac_px, Hi, inl)) {
        for (int i = 0; i < on; i++) {
            double u, v, ui, vi;
            jm_homography_apply(H, pa[2 * i], pa[2 * i + 1], &u, &v);
            jm_homography_apply(Hi, pa[2 * i], pa[2 * i + 1], &ui, &vi);
            d[i] = hypot(u - ui, v - vi);
        }
        res = jm_median(d, (size_t)on);
    }
    jm_clear_error();
    free(pa), free(inl), free(d);
    return res;
}

/* A pose for one frame from its tracked pairs l, started from the nearer keyframe's (keys[side]; a
 * missing neighbour is NULL); r says how it went, inl (l->n) flags the inliers. The plane check is
 * made from each neighbour with enough tracked plane points, the worse counts. 1 if the pose passes
 * every check. */
static int solve(const jm_colmap_model *m, const jm_camera *cam, const jm_plane *pl, const obs_list *l, const jm_colmap_image *const keys[2],
                 int side, const jm_localise_opts *o, double R[9], double t[3], unsigned char *inl, jm_localise_result *r)
{
    const jm_colmap_image *near = keys[side];
    double K[9];
    jm_camera_K(cam, K);
    r->pairs = (int)l->n;
    double *X = malloc((l->n ? l->n : 1) * 5 * sizeof(double)), *x = X ? X + 3 * l->n : NULL;
    if (!X) return snprintf(r->why, sizeof r->why, "out of memory"), 0;
    for (size_t i = 0; i < l->n; i++) {
        memcpy(X + 3 * i, m->points[l->v[i].pt].xyz, 3 * sizeof(double));
        jm_camera_undistort_pixel(cam, l->v[i].x + 0.5, l->v[i].y + 0.5, &x[2 * i], &x[2 * i + 1]);
    }
    jm_quat_to_R(near->q, R);
    memcpy(t, near->t, 3 * sizeof(double));
    int ninl = 0, good = 0;
    if ((int)l->n < o->min_inliers) {
        snprintf(r->why, sizeof r->why, "only %zu keyframe points tracked into it (need %d)", l->n, o->min_inliers);
    } else if (jm_cv_pnp(X, x, (int)l->n, K, o->ransac_px, R, t, inl, &ninl)) {
        snprintf(r->why, sizeof r->why, "%s", jm_last_error());
        jm_clear_error();
    } else {
        double ss = 0;
        for (size_t i = 0; i < l->n; i++) {
            if (!inl[i]) continue;
            double Xc[3], u, v;
            for (int k = 0; k < 3; k++) Xc[k] = R[3 * k] * X[3 * i] + R[3 * k + 1] * X[3 * i + 1] + R[3 * k + 2] * X[3 * i + 2] + t[k];
            u = K[0] * Xc[0] / Xc[2] + K[2] - x[2 * i], v = K[4] * Xc[1] / Xc[2] + K[5] - x[2 * i + 1];
            ss += u * u + v * v;
        }
        r->inliers = ninl;
        r->rms_px = ninl ? sqrt(ss / ninl) : 0;
        for (int sd = 0; sd < 2; sd++) {
            double v = keys[sd] ? plane_check(m, cam, K, pl, l, keys[sd], sd, R, t, o) : NAN;
            if (!isnan(v) && !(v <= r->plane_px)) r->plane_px = v, near = keys[sd];
        }
        if (ninl < o->min_inliers || ninl < o->min_inlier_share * (double)l->n)
            snprintf(r->why, sizeof r->why, "%d of %zu tracked points fit its pose (need %d and %.0f%%)", ninl, l->n, o->min_inliers,
                     100 * o->min_inlier_share);
        else if (isnan(r->plane_px))
            snprintf(r->why, sizeof r->why, "no plane homography from its keyframes' tracked plane points to check its pose");
        else if (r->plane_px > o->agree_px)
            snprintf(r->why, sizeof r->why, "its pose and the plane put %s's plane points %.1f px from where the images' homography does (allowed %.0f px)",
                     near->name, r->plane_px, o->agree_px);
        else
            good = 1;
    }
    free(X);
    return good;
}

/* What jm_localise carries from gap to gap. */
typedef struct {
    jm_colmap_model *m;
    const jm_plane *pl;
    const jm_localise_opts *o;
    idmap_t *map;      /* the model's points by id */
    long *kidx;        /* per frame: its keyframe image's index in m->images, or -1 */
    unsigned cam_id, next_id;
    unsigned *stamp;   /* per point: the last image that observes it */
    size_t *add_pt;    /* new observations: point, image id, index among its points2d */
    unsigned *add_im, *add_ix;
    size_t nadd, capadd;
    jm_progress pr;
} loc_t;

/* Frame `name` added to the model with pose R, t and its inlier observations (one per point). */
static int add_image(loc_t *c, const char *name, const double R[9], const double t[3], const obs_list *l, const unsigned char *inl)
{
    jm_colmap_model *m = c->m;
    jm_colmap_image *im = realloc(m->images, (m->nimages + 1) * sizeof *im);
    if (!im) return jm_nomem("localise");
    m->images = im;
    im = &m->images[m->nimages];
    memset(im, 0, sizeof *im);
    im->id = c->next_id++, im->camera_id = c->cam_id;
    jm_R_to_quat(R, im->q);
    memcpy(im->t, t, sizeof im->t);
    im->name = strdup(name);
    im->points2d = malloc((l->n ? l->n : 1) * sizeof *im->points2d);
    if (!im->name || !im->points2d) {
        free(im->name), free(im->points2d);
        return jm_nomem("localise");
    }
    m->nimages++;
    for (size_t i = 0; i < l->n; i++) {
        const obs_t *ob = &l->v[i];
        if (!inl[i] || c->stamp[ob->pt] == im->id) continue;
        c->stamp[ob->pt] = im->id;
        if (c->nadd == c->capadd) {
            size_t cap = c->capadd ? 2 * c->capadd : 4096;
            size_t *p = realloc(c->add_pt, cap * sizeof *p);
            if (p) c->add_pt = p;
            unsigned *a = realloc(c->add_im, cap * sizeof *a);
            if (a) c->add_im = a;
            unsigned *b = realloc(c->add_ix, cap * sizeof *b);
            if (b) c->add_ix = b;
            if (!p || !a || !b) return jm_nomem("localise");
            c->capadd = cap;
        }
        c->add_pt[c->nadd] = ob->pt, c->add_im[c->nadd] = im->id, c->add_ix[c->nadd] = (unsigned)im->npoints2d, c->nadd++;
        im->points2d[im->npoints2d++] = (jm_point2d){ob->x + 0.5, ob->y + 0.5, m->points[ob->pt].id};
    }
    return JM_OK;
}

/* The frames g0..g1-1 between keyframe frames L and R (-1: none on that side): tracked and posed
 * by gap_track, which reads the model and never changes it (gaps are tracked side by side), then
 * added to the model in frame order by gap_commit. */
typedef struct {
    size_t g0, g1;
    long L, R;
    obs_list *lists;    /* per frame of the gap: its tracked pairs, */
    unsigned char **inl; /* their PnP inliers */
    double (*pose)[12]; /* and its pose R, t where res[f].posed */
} gap_t;

/* carry (NULL: none): the image of a keyframe a gap before read, and which frame it is (-1: none);
 * it is taken for this gap's left keyframe and gets its right one. */
static int gap_track(const loc_t *c, char *const *names, char *const *paths, gap_t *g, jm_image *carry, long *carry_f, jm_localise_result *res)
{
    const size_t cnt = g->g1 - g->g0, np = c->m->npoints;
    const long L = g->L, R = g->R;
    jm_image *img = calloc(cnt + 2, sizeof *img);
    jm_image **chain = calloc(cnt + 1, sizeof *chain);
    obs_list **lp = calloc(cnt, sizeof *lp);
    g->lists = calloc(cnt, sizeof *g->lists), g->inl = calloc(cnt, sizeof *g->inl), g->pose = calloc(cnt, sizeof *g->pose);
    int rc = img && chain && lp && g->lists && g->inl && g->pose ? JM_OK : jm_nomem("localise");
    for (size_t k = 0; k < cnt + 2 && !rc; k++) {
        long f = k == 0 ? L : k == cnt + 1 ? R : (long)(g->g0 + k - 1);
        if (k == 0 && carry && f >= 0 && f == *carry_f) img[0] = *carry, *carry = (jm_image){0}, *carry_f = -1;
        else if (f >= 0) rc = jm_image_read(paths[f], 1, 0, &img[k]);
    }
    const jm_camera *cam = jm_colmap_camera_by_id(c->m, c->cam_id);
    if (!rc && L >= 0) { /* forward from L */
        for (size_t k = 0; k <= cnt; k++) chain[k] = &img[k];
        for (size_t k = 0; k < cnt; k++) lp[k] = &g->lists[k];
        rc = track_chain(&c->m->images[c->kidx[L]], c->map, np, chain, cnt + 1, 0, c->o->fb_px, lp);
    }
    if (!rc && R >= 0) { /* backward from R */
        chain[0] = &img[cnt + 1];
        for (size_t k = 0; k < cnt; k++) chain[k + 1] = &img[cnt - k], lp[k] = &g->lists[cnt - 1 - k];
        rc = track_chain(&c->m->images[c->kidx[R]], c->map, np, chain, cnt + 1, 1, c->o->fb_px, lp);
    }
    for (size_t k = 0; k < cnt && !rc; k++) {
        const size_t f = g->g0 + k;
        const int side = R >= 0 && (L < 0 || (long)f - L > R - (long)f);
        if (!(g->inl[k] = malloc(g->lists[k].n ? g->lists[k].n : 1))) { rc = jm_nomem("localise"); break; }
        res[f].plane_px = NAN;
        const jm_colmap_image *keys[2] = {L >= 0 ? &c->m->images[c->kidx[L]] : NULL, R >= 0 ? &c->m->images[c->kidx[R]] : NULL};
        res[f].posed = solve(c->m, cam, c->pl, &g->lists[k], keys, side, c->o, g->pose[k], g->pose[k] + 9, g->inl[k], &res[f]);
        jm_debug("localise: %s: %d pairs, %d inliers, RMS %.2f px, plane check %.2f px%s%s", names[f], res[f].pairs, res[f].inliers,
                 res[f].rms_px, res[f].plane_px, res[f].posed ? "" : ": ", res[f].why);
    }
    if (!rc && R >= 0 && carry) jm_image_free(carry), *carry = img[cnt + 1], *carry_f = R, img[cnt + 1] = (jm_image){0};
    for (size_t k = 0; img && k < cnt + 2; k++) jm_image_free(&img[k]);
    free(img), free(chain), free(lp);
    return rc;
}

static int gap_commit(loc_t *c, char *const *names, const gap_t *g, const jm_localise_result *res)
{
    int rc = JM_OK;
    for (size_t k = 0; k < g->g1 - g->g0 && !rc; k++) {
        const size_t f = g->g0 + k;
        if (res[f].posed) rc = add_image(c, names[f], g->pose[k], g->pose[k] + 9, &g->lists[k], g->inl[k]);
        jm_progress_step(&c->pr);
    }
    return rc;
}

static void gap_free(gap_t *g)
{
    for (size_t k = 0; k < g->g1 - g->g0; k++) free(g->lists ? g->lists[k].v : NULL), free(g->inl ? g->inl[k] : NULL);
    free(g->lists), free(g->inl), free(g->pose);
    g->lists = NULL, g->inl = NULL, g->pose = NULL;
}

/* Gaps tracked per thread between two commits: each thread takes a run of GAP_RUN consecutive gaps
 * in turn, a gap's right keyframe image serving the next gap's left one. */
#define GAP_RUN 8

/* Gaps gs[0..n-1] tracked on `threads` threads, then committed in order; the first error in frame
 * order is returned. */
static int track_gaps(loc_t *c, char *const *names, char *const *paths, gap_t *gs, size_t n, int threads, jm_localise_result *res)
{
    jm_outcome *o = calloc((size_t)threads, sizeof *o);
    int rc = o ? JM_OK : jm_nomem("localise");
    const size_t batch = (size_t)threads * GAP_RUN;
    for (size_t b = 0; b < n && !rc; b += batch) {
        const size_t e = b + batch < n ? b + batch : n, run = (e - b + (size_t)threads - 1) / (size_t)threads;
#pragma omp parallel for num_threads(threads) schedule(static, 1)
        for (int t = 0; t < threads; t++) {
            jm_image carry = {0};
            long carry_f = -1;
            int trc = JM_OK;
            for (size_t k = b + (size_t)t * run; k < e && k < b + (size_t)(t + 1) * run && !trc; k++)
                trc = gap_track(c, names, paths, &gs[k], &carry, &carry_f, res);
            jm_outcome_set(&o[t], trc);
            jm_image_free(&carry);
        }
        rc = jm_outcome_raise(o, (size_t)threads, NULL);
        for (size_t k = b; k < e; k++) {
            if (!rc) rc = gap_commit(c, names, &gs[k], res);
            gap_free(&gs[k]);
        }
    }
    free(o);
    return rc;
}

/* The new observations appended to their points' tracks. */
static int add_tracks(loc_t *c)
{
    jm_colmap_model *m = c->m;
    size_t *cnt = calloc(m->npoints ? m->npoints : 1, sizeof *cnt);
    if (!cnt) return jm_nomem("localise");
    for (size_t i = 0; i < c->nadd; i++) cnt[c->add_pt[i]]++;
    for (size_t p = 0; p < m->npoints; p++) {
        if (!cnt[p]) continue;
        unsigned *tr = realloc(m->points[p].track, 2 * (m->points[p].track_len + cnt[p]) * sizeof *tr);
        if (!tr) { free(cnt); return jm_nomem("localise"); }
        m->points[p].track = tr;
    }
    for (size_t i = 0; i < c->nadd; i++) {
        jm_colmap_point *p = &m->points[c->add_pt[i]];
        p->track[2 * p->track_len] = c->add_im[i], p->track[2 * p->track_len + 1] = c->add_ix[i];
        p->track_len++;
    }
    free(cnt);
    return JM_OK;
}

int jm_localise(jm_colmap_model *m, const jm_plane *pl, char *const *names, char *const *paths, size_t n, const jm_localise_opts *o,
                jm_localise_result *res)
{
    loc_t c = {m, pl, o, NULL, NULL, 0, 1, NULL, NULL, NULL, NULL, 0, 0, {0}};
    memset(res, 0, n * sizeof *res);
    c.map = malloc((m->npoints ? m->npoints : 1) * sizeof *c.map);
    c.kidx = malloc((n ? n : 1) * sizeof *c.kidx);
    c.stamp = calloc(m->npoints ? m->npoints : 1, sizeof *c.stamp);
    int rc = c.map && c.kidx && c.stamp ? JM_OK : jm_nomem("localise");
    for (size_t i = 0; i < m->npoints && !rc; i++) c.map[i] = (idmap_t){m->points[i].id, i};
    if (!rc) qsort(c.map, m->npoints, sizeof *c.map, cmp_id);
    for (size_t i = 0; i < m->nimages; i++)
        if (m->images[i].id >= c.next_id) c.next_id = m->images[i].id + 1;
    size_t todo = 0;
    for (size_t i = 0; i < n && !rc; i++) {
        const jm_colmap_image *im = jm_colmap_image_by_name(m, names[i]);
        c.kidx[i] = im ? (long)(im - m->images) : -1;
        res[i].key = res[i].posed = im != NULL;
        if (im) c.cam_id = im->camera_id;
        else todo++;
    }
    if (!rc && todo == n) rc = jm_fail(JM_ERR_INPUT, "localise: no keyframe is in the model");
    if (!rc && todo) jm_progress_begin(&c.pr, "localise", (long)todo);
    gap_t *gs = calloc(n ? n : 1, sizeof *gs);
    size_t ng = 0;
    if (!rc && !gs) rc = jm_nomem("localise");
    for (size_t i = 0; i < n && !rc && todo;) {
        if (c.kidx[i] >= 0) { i++; continue; }
        size_t g0 = i;
        while (i < n && c.kidx[i] < 0) i++;
        gs[ng++] = (gap_t){g0, i, g0 > 0 ? (long)g0 - 1 : -1, i < n ? (long)i : -1, NULL, NULL, NULL};
    }
    if (!rc) rc = track_gaps(&c, names, paths, gs, ng, o->threads > 1 ? o->threads : 1, res);
    free(gs);
    if (!rc && todo) jm_progress_end(&c.pr);
    if (!rc) rc = add_tracks(&c);
    free(c.map), free(c.kidx), free(c.stamp), free(c.add_pt), free(c.add_im), free(c.add_ix);
    return rc;
}
