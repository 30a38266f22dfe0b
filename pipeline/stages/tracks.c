/* Stage tracks: lights found where the mirrored rays through the detections meet; bright marks
 * fixed to the plane are set apart. */
#include "../../specular/tracks.h"
#include "stages.h"
#include "../../core/log.h"
#include "../workspace/scene.h"
#include "../../core/status.h"
#include "../workspace/lights_file.h"
#include "../workspace/tracks_file.h"
#include "../workspace/workspace.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int in_front_of_plane(const double X[3], void *u) { return jm_plane_distance((const jm_plane *)u, X) > 0; }

/* Track k: light hypothesis h, its height, and the (frame, detection) pairs of the rays assigned to it. */
static int make_track(const jm_light_hyp *h, double height, const jm_ray *rays, int n, const int *assign, int light, jm_track *k)
{
    memcpy(k->point, h->X, sizeof k->point);
    k->views = h->nviews, k->spread_deg = h->spread_deg, k->rms = h->rms, k->height = height;
    k->n = 0;
    for (int i = 0; i < n; i++) k->n += assign[i] == light;
    if (!(k->dets = malloc(sizeof *k->dets * (size_t)(k->n ? k->n : 1)))) return jm_nomem(NULL);
    for (int i = 0, j = 0; i < n; i++)
        if (assign[i] == light) k->dets[j][0] = rays[i].frame, k->dets[j][1] = rays[i].det, j++;
    return JM_OK;
}

int jm_stage_tracks(jm_ctx *ctx)
{
    if (ctx->model_ws[0]) { /* jolimas predict: the lights come from the fitted workspace */
        jm_tracks t = {0};
        snprintf(t.model, sizeof t.model, "%s", ctx->model_ws);
        return jm_tracks_save(ctx->ws, &t);
    }
    jm_scene s;
    int rc = jm_scene_load(ctx->ws, 1, &s);
    if (rc) return rc;
    unsigned char *allowed = malloc(s.n ? s.n : 1);
    jm_ray *rays = NULL;
    int *assign = NULL, nr = 0, nl = 0;
    jm_light_hyp *lights = NULL;
    if (!allowed) { rc = jm_nomem(NULL); goto out; }
    if ((rc = jm_parse_frame_ranges(ctx->cfg.quadrics.fit_frames, s.n, allowed))) goto out;
    int total = 0;
    for (size_t i = 0; i < s.n; i++) total += s.frames[i].ndet;
    rays = malloc(sizeof *rays * (size_t)(total ? total : 1));
    assign = malloc(sizeof *assign * (size_t)(total ? total : 1));
    if (!rays || !assign) { rc = jm_nomem(NULL); goto out; }
    for (size_t i = 0; i < s.n; i++) {
        const jm_frame *f = &s.frames[i];
        if (!f->registered || !allowed[i]) continue;
        for (int k = 0; k < f->ndet; k++) {
            /* only fitted detections: the quadrics fit nothing else, and the centroid of a blob cut by
             * the border or a split lies off its highlight's centre */
            if (!f->dets[k].fit_ok || jm_ray_from_pixel(f->Pm, f->dets[k].u, f->dets[k].v, &rays[nr])) continue;
            rays[nr].frame = (int)i;
            rays[nr].det = k;
            nr++;
        }
    }
    double tol = ctx->cfg.tracks.ray_tolerance * s.scale;
    jm_tracks_opts o = {tol, ctx->cfg.tracks.min_views, ctx->cfg.tracks.min_spread_deg, ctx->cfg.tracks.ransac_iterations,
                        (unsigned long long)ctx->cfg.run.seed, JM_MAX_LIGHTS};
    if ((rc = jm_tracks_find(rays, nr, &o, in_front_of_plane, &s.plane, assign, &lights, &nl))) goto out;
    jm_tracks t = {.tolerance = tol, .rays = nr};
    t.lights = calloc((size_t)(nl ? nl : 1), sizeof *t.lights);
    t.objects = calloc((size_t)(nl ? nl : 1), sizeof *t.objects);
    if (!t.lights || !t.objects) rc = jm_nomem(NULL);
    for (int l = 0; l < nl && !rc; l++) {
        /* a mark fixed to the plane (a white fleck, a sticker), not a reflection: its mirrored rays
         * meet on the plane, where a light would have to touch the surface */
        double height = jm_plane_distance(&s.plane, lights[l].X);
        int object = height < ctx->cfg.tracks.min_height * s.scale;
        if ((rc = make_track(&lights[l], height, rays, nr, assign, l, object ? &t.objects[t.nobjects++] : &t.lights[t.nlights++]))) break;
        if (object)
            jm_info("tracks: a bright mark at (%.3f, %.3f, %.3f) seen in %d frames is fixed to the plane, not a reflection",
                    lights[l].X[0], lights[l].X[1], lights[l].X[2], lights[l].nviews);
        else
            jm_info("tracks: light %d near (%.3f, %.3f, %.3f): %d views over %.0f deg, rays within %.3g RMS", t.nlights - 1,
                    lights[l].X[0], lights[l].X[1], lights[l].X[2], lights[l].nviews, lights[l].spread_deg, lights[l].rms);
    }
    if (!rc && !t.nlights) jm_warn("tracks: no light found (%d highlights); masks will be empty", nr);
    if (!rc) rc = jm_tracks_save(ctx->ws, &t);
    jm_tracks_free(&t);
out:
    free(allowed);
    free(rays);
    free(assign);
    free(lights);
    jm_scene_free(&s);
    return rc;
}
