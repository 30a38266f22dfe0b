/* `jolimas detect IMAGE... -o DIR`: the detector alone on single images, for tuning [detect]. */
#include "cli.h"

#include "../../core/log.h"
#include "../../core/status.h"
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../stages/stages.h"
#include "../workspace/detections_file.h"
#include "../workspace/guard.h"
#include "../workspace/workspace.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int cmp_cstr(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* The files `jolimas detect` writes into its folder (sorted, NULL-terminated, caller frees with
 * jm_free_list(v, 2 n + 1)); two images that would write the same file are refused. */
static int detect_outputs(int nimages, char **images, char ***out)
{
    size_t n = 2 * (size_t)nimages + 1;
    char **v = calloc(n + 1, sizeof *v);
    if (!v) return jm_nomem(NULL);
    int rc = JM_OK;
    for (int i = 0; i < nimages && !rc; i++) {
        char stem[1024], name[1100];
        jm_path_stem(stem, sizeof stem, images[i]);
        snprintf(name, sizeof name, "%s.png", stem);
        if (!(v[2 * i] = strdup(name))) rc = JM_ERR_NOMEM;
        snprintf(name, sizeof name, "%s_overlay.jpg", stem);
        if (!(v[2 * i + 1] = strdup(name))) rc = JM_ERR_NOMEM;
    }
    if (!rc && !(v[n - 1] = strdup(jm_detections_file_name))) rc = JM_ERR_NOMEM;
    if (rc) {
        jm_free_list(v, n);
        return jm_fail(rc, "out of memory");
    }
    qsort(v, n, sizeof *v, cmp_cstr);
    for (size_t i = 1; i < n; i++)
        if (!strcmp(v[i - 1], v[i])) {
            char dup[1100];
            snprintf(dup, sizeof dup, "%s", v[i]);
            jm_free_list(v, n);
            return jm_fail(JM_ERR_USAGE, "detect: two images would both write %s (same name in different folders)", dup);
        }
    *out = v;
    return JM_OK;
}

/* DIR/<stem>_overlay.jpg: the image with each detection's ellipse (green), or its box (orange)
 * where none was fitted. */
static int write_overlay(const char *image, const char *outdir, const jm_config *cfg, const json_t *res)
{
    jm_image img;
    if (jm_image_read(image, 3, cfg->frames.max_dim, &img)) return JM_OK; /* as before: no overlay for an unreadable image */
    json_t *bl = json_object_get(res, "blobs");
    for (size_t k = 0; k < json_array_size(bl); k++) {
        double e[5];
        json_t *b = json_array_get(bl, k);
        if (!jm_json_get_darray(json_object_get(b, "ellipse"), e, 5))
            jm_cv_draw_ellipse(&img, e[0], e[1], e[2], e[3], e[4], 0, 255, 0, 2);
        else {
            double bb[4];
            jm_json_get_darray(json_object_get(b, "bbox"), bb, 4);
            jm_cv_draw_ellipse(&img, bb[0] + bb[2] / 2, bb[1] + bb[3] / 2, bb[2] / 2, bb[3] / 2, 0, 255, 128, 0, 1);
        }
    }
    char p[4096];
    int rc = jm_ws_stem_path(p, sizeof p, outdir, image, "_overlay.jpg");
    if (!rc) rc = jm_image_write(p, &img);
    jm_image_free(&img);
    return rc;
}

static int detect_images(int nimages, char **images, const char *outdir, const jm_config *cfg)
{
    int rc = JM_OK, nt = 0;
    char **texts = calloc((size_t)nimages + 1, sizeof *texts);
    if (!texts) return jm_nomem("detect");
    for (int i = 0; i < nimages && !rc; i++) {
        /* each image may come from its own folder */
        char dir[4096];
        snprintf(dir, sizeof dir, "%s", images[i]);
        char *slash = strrchr(dir, '/');
        char *base = (char *)jm_path_base(images[i]);
        if (slash) *slash = '\0';
        else snprintf(dir, sizeof dir, ".");
        char *text = NULL;
        int count;
        rc = jm_detect_images(&base, 1, dir, outdir, cfg, &text, &count);
        json_t *res = text ? json_loads(text, 0, NULL) : NULL;
        if (!rc && text && !res) rc = jm_nomem("detect");
        if (!rc && res) rc = write_overlay(images[i], outdir, cfg, res);
        if (text) texts[nt++] = text;
        json_decref(res);
    }
    if (!rc) rc = jm_detections_file_save(outdir, texts, (size_t)nt);
    jm_free_list(texts, (size_t)nt);
    return rc;
}

int jm_cmd_detect(int nimages, char **images, const char *outdir, const jm_config *cfg)
{
    char root[4096], real[4096];
    int rc = jm_path_resolve(outdir, root, sizeof root);
    for (int i = 0; i < nimages && !rc; i++) {
        if (!realpath(images[i], real)) rc = jm_fail(JM_ERR_INPUT, "%s: cannot resolve path", images[i]);
        else if (jm_path_is_within(real, root))
            rc = jm_fail(JM_ERR_USAGE, "%s: lies in the output folder %s; give -o another folder", images[i], outdir);
    }
    char **planned = NULL;
    if (rc || (rc = detect_outputs(nimages, images, &planned))) return rc;
    jm_cv_set_threads(cfg->run.threads); /* as jolimas run: OpenCV no more threads than run.threads */
    size_t nplanned = 2 * (size_t)nimages + 1;
    jm_guard g;
    json_t *m = NULL, *none = json_array(), *paths;
    if (!(rc = jm_guard_open(&g, outdir, "detect", 0)) && !(rc = jm_manifest_load(g.root, &m))) {
        const json_t *old = json_is_array(json_object_get(m, "paths")) ? json_object_get(m, "paths") : none;
        if (!(rc = jm_guard_check_owned(g.root, (const char *const *)planned, old)) && !(rc = jm_guard_remove_owned(g.root, old))) {
            rc = jm_guard_settle(g.root, (const char *const *)planned, detect_images(nimages, images, g.root, cfg), &paths);
            json_object_set_new(m, "command", json_string("detect"));
            json_object_set_new(m, "paths", paths);
            int save = jm_manifest_save(g.root, m);
            if (!rc) rc = save;
        }
    }
    json_decref(none);
    json_decref(m);
    jm_guard_close(&g);
    jm_free_list(planned, nplanned);
    return rc;
}
