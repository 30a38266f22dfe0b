/* Part of the detect stage: the views' judgement of each frame's highlights (detect_views.h). */
#include "detect_views.h"
#include "../../core/log.h"
#include "../../core/numeric.h"
#include "../../core/status.h"
#include "../../specular/tracks.h"
#include "../workspace/lights_file.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* The sharp-edged blobs (rejected as white objects) that are a light's highlight, by the views'
 * evidence. With the frames' fitted highlights (obs[i], nobs[i] per frame, JM_OBS_DOUBLES each),
 * their mirrored rays are grouped into lights as the tracks stage groups highlights
 * (jm_tracks_find with its tolerance, views and spread; a light at least tracks.min_height above
 * the plane), and the sharp blobs' direct rays the same way into lit surfaces (a point on or
 * above the plane, within tracks.min_height: the top of a white box, whose mirrored rays meet
 * below the plane where its mirror image is, or a white patch on the plane). A sharp blob is kept
 * (keep[i], nkeep[i]: the centroids, in frame pixels) when its mirrored ray joins a light whose
 * point it images (vouched), and the light holds at least tracks.min_views such blobs over
 * tracks.min_spread_deg, as a track must: a sharp highlight (a panel on a glossy top, its edge as
 * sharp as a white box's). A light where a lit surface is (the glossy top's reflection of a white
 * box: the reflection's mirrored rays meet at the box's top) vouches for nothing. What each rule
 * stopped: without the surfaces, blobs of different white boxes met as "lights" 0.15-0.22 m above
 * a generator's plane; without the light's own blobs, a light of 5 fitted highlights 0.12 m above
 * a Blender capture's plane caught 2 box tops; without their spread, a white patch in a tube's
 * glow, sharp in 3 frames over 8 degrees, joined a "light" 0.27 m above the plane. Returns how
 * many frames keep one. */
typedef struct {
    const jm_scene *s;
    int n, nl, ns;
    jm_ray *rays, *direct;      /* mirrored rays of every blob; direct rays of the sharp ones */
    const double **xy;          /* each ray's blob (JM_OBS_DOUBLES) */
    int *assign, *surf, *of;    /* its light, the surface of its direct ray, that ray's index (-1: none) */
    jm_light_hyp *lights, *surfaces;
} sharp_views;

/* How far (pixels) X projects by camera P from the undistorted point (u, v); INFINITY behind it. */
static double reprojection(const double P[12], const double X[3], double u, double v)
{
    double x[3];
    for (int k = 0; k < 3; k++) x[k] = P[4 * k] * X[0] + P[4 * k + 1] * X[1] + P[4 * k + 2] * X[2] + P[4 * k + 3];
    return x[2] > 0 ? hypot(x[0] / x[2] - u, x[1] / x[2] - v) : INFINITY;
}

/* A fixed light's sharp highlight is the image of its mirror image up to perspective: its
 * centroid lies within this share of its major semi-axis of where the light's point is seen (0.7-3.7 %
 * in the median frame on four captures with sharp panels), while blobs of box faces turning from
 * view to view meet the tracks' ray tolerance loosely (40 % in the median on dev_checker_floor). */
#define SHARP_REPROJECTION 0.1

/* Whether ray r is a sharp blob that light l (its point X, refitted) vouches for: X seen there (by
 * the mirrored camera) lies within SHARP_REPROJECTION of the blob's major semi-axis of its centroid,
 * nearer it than the point of the lit surface its direct ray joins, if any, seen directly. */
static int vouched(const sharp_views *v, int r, int l, const double X[3])
{
    if (v->assign[r] != l || v->xy[r][5] == 0) return 0;
    const jm_frame *f = &v->s->frames[v->rays[r].frame];
    const double *g = v->xy[r], el = reprojection(f->Pm, X, g[2], g[3]);
    const int d = v->of[r], q = d >= 0 ? v->surf[d] : -1;
    return el <= SHARP_REPROJECTION * g[4] && (q < 0 || el < reprojection(f->P, v->surfaces[q].X, g[2], g[3]));
}

/* Light l's point from its rays whose blobs hold it (the point seen within their major semi-axis):
 * the RANSAC's least-squares point also takes the rays of blobs that only pass near it (a white box
 * beside a panel's highlight). Its own point when fewer than 2 do. */
static void refit_light(const sharp_views *v, int l, double X[3])
{
    memcpy(X, v->lights[l].X, 3 * sizeof *X);
    const jm_ray **in = malloc(sizeof *in * (size_t)(v->n ? v->n : 1));
    int m = 0;
    for (int r = 0; in && r < v->n; r++)
        if (v->assign[r] == l && reprojection(v->s->frames[v->rays[r].frame].Pm, v->lights[l].X, v->xy[r][2], v->xy[r][3]) <= v->xy[r][4]) in[m++] = &v->rays[r];
    double Y[3];
    if (m >= 2 && jm_rays_meet(in, m, Y) == JM_OK) memcpy(X, Y, sizeof Y);
    free(in);
}

static int above_plane(const double X[3], void *u)
{
    const double *hp = u; /* the plane n.X + d = 0 and the least height */
    return hp[0] * X[0] + hp[1] * X[1] + hp[2] * X[2] + hp[3] >= hp[4];
}

size_t jm_views_sharp_highlights(const jm_ctx *ctx, const jm_scene *s, double *const *obs, const int *nobs, double **keep, int *nkeep)
{
    size_t total = 0, frames = 0, sharp = 0;
    for (size_t i = 0; i < s->n; i++)
        for (int k = 0; s->frames[i].registered && k < nobs[i]; k++) total++, sharp += obs[i][JM_OBS_DOUBLES * k + 5] != 0;
    if (total < 3 || !sharp) return 0;
    sharp_views v = {s, 0, 0, 0, malloc(sizeof *v.rays * total), malloc(sizeof *v.direct * total), malloc(sizeof *v.xy * total),
                     malloc(sizeof *v.assign * total), malloc(sizeof *v.surf * total), malloc(sizeof *v.of * total), NULL, NULL};
    int nd = 0;
    if (!v.rays || !v.direct || !v.xy || !v.assign || !v.surf || !v.of) goto done;
    for (size_t i = 0; i < s->n; i++)
        for (int k = 0; s->frames[i].registered && k < nobs[i]; k++) {
            const double *g = obs[i] + JM_OBS_DOUBLES * k;
            if (jm_ray_from_pixel(s->frames[i].Pm, g[2], g[3], &v.rays[v.n])) continue;
            v.rays[v.n].frame = (int)i, v.rays[v.n].det = k, v.xy[v.n] = g, v.of[v.n] = -1;
            if (g[5] != 0 && !jm_ray_from_pixel(s->frames[i].P, g[2], g[3], &v.direct[nd])) v.direct[nd].frame = (int)i, v.of[v.n] = nd++;
            v.n++;
        }
    const double light_h[5] = {s->plane.n[0], s->plane.n[1], s->plane.n[2], s->plane.d, ctx->cfg.tracks.min_height * s->scale};
    /* a surface is on or above the plane: a white patch on it meets it within the noise */
    const double surf_h[5] = {s->plane.n[0], s->plane.n[1], s->plane.n[2], s->plane.d, -ctx->cfg.tracks.min_height * s->scale};
    jm_tracks_opts o = {ctx->cfg.tracks.ray_tolerance * s->scale, ctx->cfg.tracks.min_views, ctx->cfg.tracks.min_spread_deg,
                        ctx->cfg.tracks.ransac_iterations, (unsigned long long)ctx->cfg.run.seed, JM_MAX_LIGHTS};
    if (jm_tracks_find(v.rays, v.n, &o, above_plane, (void *)light_h, v.assign, &v.lights, &v.nl) ||
        jm_tracks_find(v.direct, nd, &o, above_plane, (void *)surf_h, v.surf, &v.surfaces, &v.ns))
        goto done;
    for (int l = 0; l < v.nl; l++) {
        int nsh = 0, f0 = INT32_MAX, f1 = -1;
        double X[3];
        refit_light(&v, l, X);
        const double h = jm_plane_distance(&s->plane, v.lights[l].X);
        int q = 0; /* a "light" where a lit surface is, is that surface's reflection in the glossy top */
        while (q < v.ns && !(hypot(hypot(X[0] - v.surfaces[q].X[0], X[1] - v.surfaces[q].X[1]), X[2] - v.surfaces[q].X[2]) < o.tolerance)) q++;
        if (q < v.ns) {
            jm_debug("detect: a light %.2g above the plane is where a lit surface is (its reflection in the surface): its sharp-edged blobs rejected", h);
            continue;
        }
        double cmin = 1; /* the cosine of the widest angle between those blobs' rays */
        for (int r = 0; r < v.n; r++) {
            if (!vouched(&v, r, l, X)) continue;
            nsh++;
            for (int r2 = 0; r2 < r; r2++)
                if (vouched(&v, r2, l, X)) cmin = fmin(cmin, jm_vec3_dot(v.rays[r].dir, v.rays[r2].dir));
        }
        const double spread = acos(fmax(-1, fmin(1, cmin))) * 180 / M_PI;
        if (nsh < ctx->cfg.tracks.min_views || spread < ctx->cfg.tracks.min_spread_deg) {
            if (nsh) jm_debug("detect: %d sharp-edged blobs over %.1f deg join a light %.2g above the plane, too few to be its own: rejected", nsh, spread, h);
            continue;
        }
        for (int r = 0; r < v.n; r++) {
            const size_t i = (size_t)v.rays[r].frame;
            if (!vouched(&v, r, l, X) || (!keep[i] && !(keep[i] = malloc(sizeof **keep * 2 * (size_t)nobs[i])))) continue;
            frames += nkeep[i] == 0;
            keep[i][2 * nkeep[i]] = v.xy[r][0], keep[i][2 * nkeep[i] + 1] = v.xy[r][1], nkeep[i]++;
            f0 = (int)i < f0 ? (int)i : f0, f1 = (int)i > f1 ? (int)i : f1;
        }
        jm_info("detect: %d sharp-edged highlights of frames %d-%d are, with %d others, a light's (%.2g above the plane, its mirrored rays "
                "within %.2g RMS): kept",
                nsh, f0 + 1, f1 + 1, v.lights[l].nviews - nsh, h, v.lights[l].rms);
    }
done:
    free(v.rays), free(v.direct), free(v.xy), free(v.assign), free(v.surf), free(v.of), free(v.lights), free(v.surfaces);
    return frames;
}

/* Whether region r (of a chain) holds X's image: within its major semi-axis of its centroid, and
 * within a, the surface's own size. */
static int sees(const jm_chain_obs *r, const double X[3], double a)
{
    return reprojection(r->P, X, r->u, r->v) <= fmin(r->a, a);
}

/* The regions idx[0..m) of a lit surface into the frames' drop lists. */
static int drop_run(const jm_chain_obs *o, const double *const *xy, const int *idx, int m, double **drop, int *ndrop, size_t *frames)
{
    for (int k = 0; k < m; k++) {
        const size_t i = (size_t)o[idx[k]].frame;
        double *g = realloc(drop[i], sizeof *g * 2 * (size_t)(ndrop[i] + 1));
        if (!g) return jm_nomem("detect");
        *frames += ndrop[i] == 0;
        drop[i] = g, g[2 * ndrop[i]] = xy[idx[k]][0], g[2 * ndrop[i] + 1] = xy[idx[k]][1], ndrop[i]++;
    }
    return JM_OK;
}

/* The parts of the detected masks that are a lit surface, not a reflection (issue 37): a box's lit
 * face or top, a white mark on the plane. Whatever stays put in space is followed from frame to
 * frame along its camera ray (jm_chains_link, across one missed frame, as the quadrics stage
 * follows the highlights no light explains): here each frame's mask regions (reg[i], nreg[i],
 * jm_detection_regions), since a box top merged with a highlight's glow into one blob comes apart
 * in the mask. A chain of at least 3 whose direct rays meet at one point (within FIXED_PX, over at
 * least tracks.min_spread_deg) on or above the plane (less than tracks.min_height below it) is
 * jm_chain_classify's surface: a fixed light's highlight is seen where its mirror image is, below
 * the plane, and a moving one's rays meet nowhere. Its regions' centroids go to drop[i] (ndrop[i]
 * per frame), and *frames counts the frames that drop one. */
int jm_views_lit_surfaces(const jm_ctx *ctx, const jm_scene *s, double *const *reg, const int *nreg, double **drop, int *ndrop, size_t *frames)
{
    const double FIXED_PX = 2; /* a fixed point's rays reproject within the detections' centre noise */
    size_t total = 0;
    for (size_t i = 0; i < s->n; i++) total += (size_t)nreg[i];
    const size_t T = total ? total : 1;
    jm_chain_obs *o = calloc(T, sizeof *o);
    const double **xy = malloc(sizeof *xy * T);
    int *next = malloc(sizeof *next * T), *prev = malloc(sizeof *prev * T), *idx = malloc(sizeof *idx * T), n = 0;
    int rc = o && xy && next && prev && idx ? JM_OK : jm_nomem("detect");
    for (size_t i = 0; i < s->n && !rc; i++)
        for (int k = 0; k < nreg[i]; k++) {
            const double *g = reg[i] + 5 * k;
            xy[n] = g, o[n++] = (jm_chain_obs){(int)i, s->frames[i].P, g[2], g[3], g[4]};
        }
    if (!rc) jm_chains_link(o, n, &s->plane, 2, 0.5 * s->scale, 10 * s->scale, next, prev);
    for (int a = 0; a < n && !rc; a++) {
        int m = 0;
        for (int b = a; b >= 0 && prev[a] < 0; b = next[b]) idx[m++] = b;
        /* a chain runs on into whatever lies near the next frame's ray (a highlight beside the
         * box): its runs whose rays meet, each as long as they keep meeting */
        for (int r0 = 0, len, lo = 0; r0 + 3 <= m && !rc; r0 += len > 0 ? len : 1) {
            double X[3], px;
            len = 0;
            for (int e = 3; r0 + e <= m; e++) {
                jm_chain_classify(o, idx + r0, e, &s->plane, FIXED_PX, 0, 0, X, &px);
                if (!(px <= FIXED_PX)) break;
                len = e;
            }
            if (!len || jm_chain_classify(o, idx + r0, len, &s->plane, FIXED_PX, ctx->cfg.tracks.min_spread_deg, ctx->cfg.tracks.min_height * s->scale, X,
                                          &px) != JM_CHAIN_SURFACE)
                continue;
            /* and its chain's neighbours on either side that hold that point's image within the
             * run's own size: the part of a box top that is lit changes with the view
             * (dev_tiles_fine: the rays of 3 frames meet within 0.7 px, with a fourth's 4.9 px; that
             * one's centroid 16.7 px off, its major semi-axis 27.5 px, the run's 39); a region that
             * holds it only by being larger (the box merged with a tube's streak, 119 px) is not the
             * surface alone */
            int b0 = r0, b1 = r0 + len;
            double amax = 0; /* the largest of the run's regions */
            for (int k = r0; k < r0 + len; k++) amax = fmax(amax, o[idx[k]].a);
            while (b0 > lo && sees(&o[idx[b0 - 1]], X, amax)) b0--;
            while (b1 < m && sees(&o[idx[b1]], X, amax)) b1++;
            rc = drop_run(o, xy, idx + b0, b1 - b0, drop, ndrop, frames);
            const double h = jm_plane_distance(&s->plane, X);
            jm_info("detect: the highlights of %d frames, %d-%d, are a lit surface, not a reflection: the rays of %d meet within %.2f px at "
                    "(%.3f, %.3f, %.3f), %.2g %s the plane (the cameras %.2g): rejected",
                    b1 - b0, o[idx[b0]].frame + 1, o[idx[b1 - 1]].frame + 1, len, px, X[0], X[1], X[2], fabs(h), h >= 0 ? "above" : "below", s->scale);
            len = b1 - r0, lo = b1;
        }
    }
    free(o), free(xy), free(next), free(prev), free(idx);
    return rc;
}
