/* Stage predict: per frame and light, the predicted shape and its mask in the original image
 * (masks/, masks/light_<k>/), and predictions.json. */
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../specular/predict.h"
#include "stages.h"
#include "../../core/log.h"
#include "../workspace/scene.h"
#include "../../core/status.h"
#include "../workspace/lights_file.h"
#include "../run/parallel.h"
#include "../workspace/workspace.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int write_mask(const char *dir, const char *name, const unsigned char *m, int w, int h)
{
    char path[4096];
    int rc = jm_ws_stem_path(path, sizeof path, dir, name, ".png");
    jm_image img = {w, h, 1, (size_t)w, (unsigned char *)m};
    return rc ? rc : jm_image_write(path, &img);
}

/* A frame without a pose has no prediction: its mask is what the detector found (detect/). */
static int detected_mask(const jm_ctx *ctx, const char *name, unsigned char *m, int w, int h)
{
    char dir[4096], path[4200];
    jm_image d;
    int rc = jm_ws_path(dir, sizeof dir, ctx->ws, "detect");
    if (!rc) rc = jm_ws_stem_path(path, sizeof path, dir, name, ".png");
    if (!rc) rc = jm_image_read(path, 1, 0, &d);
    if (rc) return rc;
    if (d.width != w || d.height != h) rc = jm_fail(JM_ERR_INPUT, "%s: %dx%d, the frames are %dx%d", path, d.width, d.height, w, h);
    for (int y = 0; y < h && !rc; y++) memcpy(m + (size_t)y * w, d.data + (size_t)y * d.stride, (size_t)w);
    jm_image_free(&d);
    return rc;
}

typedef struct {
    const jm_ctx *ctx;
    const jm_scene *s;
    const jm_lights *L;
    const char *masks;
    json_t **pf; /* per frame: its predictions.json entry */
} predict_job;

/* Frame i: each light's mask (empty unless on and in front of the camera) and the union. */
static int predict_one(void *user, size_t i)
{
    const predict_job *j = user;
    const jm_scene *s = j->s;
    const jm_lights *L = j->L;
    const jm_config *cfg = &j->ctx->cfg;
    const jm_frame *f = &s->frames[i];
    const int W = s->width, H = s->height, soft = !strcmp(cfg->predict.masks, "soft");
    unsigned char *uni = calloc((size_t)W * H, 1), *one = malloc((size_t)W * H);
    float *fl = soft ? malloc((size_t)W * H * sizeof *fl) : NULL;
    json_t *fr = json_object(), *pl = json_array();
    json_object_set_new(fr, "name", json_string(f->name));
    int r = uni && one && (fl || !soft) ? JM_OK : jm_nomem(NULL);
    for (int l = 0; l < L->n && !r; l++) {
        memset(one, 0, (size_t)W * H);
        jm_shape sh;
        int on = jm_lights_predicted(L, l, i, f->registered, f->Pm, &sh);
        if (on && soft) {
            memset(fl, 0, (size_t)W * H * sizeof *fl);
            jm_predict_shape_soft(&s->cam, &sh, cfg->predict.soft_falloff, fl, W, H);
            for (size_t p = 0; p < (size_t)W * H; p++) one[p] = (unsigned char)lrintf(255.0f * fl[p]);
        } else if (on) {
            jm_predict_shape_raster(&s->cam, &sh, one, W, H, 255);
        }
        if (on) {
            if (cfg->predict.dilate_px > 0) {
                jm_image im = {W, H, 1, (size_t)W, one};
                r = jm_cv_dilate(&im, cfg->predict.dilate_px);
            }
            for (size_t p = 0; p < (size_t)W * H; p++) uni[p] = one[p] > uni[p] ? one[p] : uni[p];
        }
        char d[4200];
        if (!r) r = jm_path_fmt(d, sizeof d, "%s/light_%d", j->masks, l);
        if (!r) r = write_mask(d, f->name, one, W, H);
        json_t *o = json_object();
        json_object_set_new(o, "light", json_integer(l));
        json_object_set_new(o, "state", json_string(jm_light_state_names[f->registered ? L->state[l][i] : JM_LIGHT_OUT]));
        if (on) {
            const jm_ellipse *e = &sh.equiv;
            double ev[5] = {e->cx, e->cy, e->a, e->b, e->theta};
            json_object_set_new(o, "ellipse", jm_json_darray(ev, 5));
        }
        json_array_append_new(pl, o);
    }
    if (!r && !f->registered) r = detected_mask(j->ctx, f->name, uni, W, H);
    if (!r) r = write_mask(j->masks, f->name, uni, W, H);
    json_object_set_new(fr, "lights", pl);
    j->pf[i] = fr;
    free(uni);
    free(one);
    free(fl);
    return r;
}

int jm_stage_predict(jm_ctx *ctx)
{
    jm_scene s;
    int rc = jm_scene_load(ctx->ws, 0, &s);
    if (rc) return rc;
    char path[4096], masks[4096];
    jm_lights L;
    jm_ws_path(masks, sizeof masks, ctx->ws, "masks");
    if ((rc = jm_lights_load(ctx->ws, s.n, &L))) { jm_scene_free(&s); return rc; }
    if ((rc = jm_mkdir_p(masks))) goto out;
    for (int l = 0; l < L.n && !rc; l++) {
        char d[4200];
        if (!(rc = jm_path_fmt(d, sizeof d, "%s/light_%d", masks, l))) rc = jm_mkdir_p(d);
    }
    if (rc) goto out;
    json_t **pf = calloc(s.n ? s.n : 1, sizeof *pf);
    if (!pf) { rc = jm_nomem(NULL); goto out; }
    predict_job job = {ctx, &s, &L, masks, pf};
    rc = jm_parallel_frames("predict", s.n, ctx->cfg.run.threads, predict_one, &job);
    json_t *root = json_object(), *frames = json_array();
    for (size_t i = 0; i < s.n; i++)
        if (pf[i]) json_array_append_new(frames, pf[i]);
    json_object_set_new(root, "frames", frames);
    json_object_set_new(root, "lights", json_integer(L.n));
    jm_ws_path(path, sizeof path, ctx->ws, "predictions.json");
    if (!rc) rc = jm_json_save(root, path);
    json_decref(root);
    free(pf);
    if (!rc && L.n == 0) jm_warn("predict: no light reconstructed; every mask is empty");
out:
    jm_lights_free(&L);
    jm_scene_free(&s);
    return rc;
}
