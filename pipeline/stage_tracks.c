/* Stage tracks: lights found where the mirrored rays through the detections meet; bright marks
 * fixed to the plane are set apart. */
#include "../io/json.h"
#include "../specular/tracks.h"
#include "context.h"
#include "../core/log.h"
#include "scene.h"
#include "../core/status.h"
#include "lightsfile.h"
#include "workspace.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int in_front_of_plane(const double X[3], void *u) { return jm_plane_distance((const jm_plane *)u, X) > 0; }

static json_t *pairs_json(const jm_ray *rays, int n, const int *assign, int light)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++)
        if (assign[i] == light) {
            json_t *p = json_array();
            json_array_append_new(p, json_integer(rays[i].frame));
            json_array_append_new(p, json_integer(rays[i].det));
            json_array_append_new(a, p);
        }
    return a;
}

int jm_stage_tracks(jm_ctx *ctx)
{
    if (ctx->model_ws[0]) { /* jolimas predict: the lights come from the fitted workspace */
        char path[4096];
        json_t *t = json_object();
        json_object_set_new(t, "model", json_string(ctx->model_ws));
        json_object_set_new(t, "lights", json_array());
        jm_ws_path(path, sizeof path, ctx->ws, "tracks.json");
        int rc = jm_json_save(t, path);
        json_decref(t);
        return rc;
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
    json_t *root = json_object(), *jl = json_array(), *jo = json_array();
    json_object_set_new(root, "tolerance", json_real(tol));
    json_object_set_new(root, "rays", json_integer(nr));
    int kept = 0;
    for (int l = 0; l < nl; l++) {
        /* a mark fixed to the plane (a white fleck, a sticker), not a reflection: its mirrored rays
         * meet on the plane, where a light would have to touch the surface */
        double height = jm_plane_distance(&s.plane, lights[l].X);
        int object = height < ctx->cfg.tracks.min_height * s.scale;
        json_t *o2 = json_object();
        json_object_set_new(o2, "point", jm_json_darray(lights[l].X, 3));
        json_object_set_new(o2, "views", json_integer(lights[l].nviews));
        json_object_set_new(o2, "spread_deg", json_real(lights[l].spread_deg));
        json_object_set_new(o2, "rms", json_real(lights[l].rms));
        json_object_set_new(o2, "height", json_real(height));
        json_object_set_new(o2, "detections", pairs_json(rays, nr, assign, l));
        if (object) {
            json_array_append_new(jo, o2);
            jm_info("tracks: a bright mark at (%.3f, %.3f, %.3f) seen in %d frames is fixed to the plane, not a reflection",
                    lights[l].X[0], lights[l].X[1], lights[l].X[2], lights[l].nviews);
        } else {
            json_object_set_new(o2, "id", json_integer(kept++));
            json_array_append_new(jl, o2);
            jm_info("tracks: light %d near (%.3f, %.3f, %.3f): %d views over %.0f deg, rays within %.3g RMS", kept - 1,
                    lights[l].X[0], lights[l].X[1], lights[l].X[2], lights[l].nviews, lights[l].spread_deg, lights[l].rms);
        }
    }
    json_object_set_new(root, "lights", jl);
    json_object_set_new(root, "objects", jo);
    if (!kept) jm_warn("tracks: no light found (%d highlights); masks will be empty", nr);
    char path[4096];
    jm_ws_path(path, sizeof path, ctx->ws, "tracks.json");
    rc = jm_json_save(root, path);
    json_decref(root);
out:
    free(allowed);
    free(rays);
    free(assign);
    free(lights);
    jm_scene_free(&s);
    return rc;
}
