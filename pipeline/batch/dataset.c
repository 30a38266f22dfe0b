#include "dataset.h"
#include "../report/report.h"

#include "../../core/log.h"
#include "../../core/status.h"
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../io/rle.h"
#include "batch.h"
#include "../run/version.h"
#include "../workspace/workspace.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>
#include <xxhash.h>

typedef struct {
    char dir[4200];        /* the dataset being written (DS.tmp-<pid>) */
    json_t *images, *anns; /* COCO arrays */
    long next_image, next_ann;
} dataset;

/* dst as a hard link to src, or a copy where links cannot be made. */
static int link_or_copy(const char *src, const char *dst)
{
    if (link(src, dst) == 0) return JM_OK;
    char *data = NULL;
    size_t n = 0;
    int rc = jm_read_file(src, &data, &n);
    if (!rc) rc = jm_write_file_atomic(dst, data, n);
    free(data);
    return rc;
}

/* One lit light's annotation of image `id` from its predicted mask m; its pixels go into the
 * instance mask as l + 1 where no lower light has them. */
static int annotate(dataset *d, long id, int l, const char *kind, int detected, const jm_image *m, jm_image *inst, const char *cap)
{
    char *rle = NULL;
    size_t area = 0;
    int rc = jm_rle_encode(m->data, m->width, m->height, m->stride, 127, &rle, &area);
    if (rc || !area) {
        free(rle);
        return rc;
    }
    int x0 = m->width, y0 = m->height, x1 = -1, y1 = -1;
    for (int y = 0; y < m->height; y++)
        for (int x = 0; x < m->width; x++) {
            if (m->data[(size_t)y * m->stride + x] <= 127) continue;
            x0 = x < x0 ? x : x0, x1 = x > x1 ? x : x1, y0 = y < y0 ? y : y0, y1 = y;
            unsigned char *v = &inst->data[(size_t)y * inst->stride + x];
            if (!*v) *v = (unsigned char)(l + 1);
        }
    json_array_append_new(d->anns, json_pack("{s:I, s:I, s:i, s:{s:[i, i], s:s}, s:I, s:[i, i, i, i], s:i, s:i, s:s, s:b, s:s}", "id", (json_int_t)d->next_ann++,
                                             "image_id", (json_int_t)id, "category_id", 1, "segmentation", "size", m->height, m->width, "counts", rle,
                                             "area", (json_int_t)area, "bbox", x0, y0, x1 - x0 + 1, y1 - y0 + 1, "iscrowd", 0, "light_id", l,
                                             "light_kind", kind, "detected", detected, "capture", cap));
    free(rle);
    return JM_OK;
}

/* Frame f (report.json's entry) of capture cap in workspace ws. */
static int add_frame(dataset *d, const char *ws, const char *cap, const json_t *f, const json_t *lights)
{
    const char *name = json_string_value(json_object_get(f, "name"));
    char src[4400], dst[4400], rel[4400], stem[4400];
    jm_image uni = {0}, inst = {0}, m = {0};
    int rc = name ? JM_OK : jm_fail(JM_ERR_INPUT, "%s/report.json: a frame without a name", ws);
    if (!rc && !(rc = jm_path_fmt(src, sizeof src, "%s/images/%s", ws, name)) && !(rc = jm_path_fmt(dst, sizeof dst, "%s/images/%s/%s", d->dir, cap, name)))
        rc = link_or_copy(src, dst);
    if (!rc) {
        char st[1024];
        jm_path_stem(st, sizeof st, name);
        snprintf(stem, sizeof stem, "/%s.png", st);
    }
    if (!rc && !(rc = jm_path_fmt(src, sizeof src, "%s/masks%s", ws, stem)) && !(rc = jm_image_read(src, 1, 0, &uni)) &&
        !(rc = jm_path_fmt(dst, sizeof dst, "%s/masks/%s%s", d->dir, cap, stem)))
        rc = link_or_copy(src, dst);
    if (!rc) rc = jm_image_alloc(&inst, uni.width, uni.height, 1);
    if (rc) goto out;
    memset(inst.data, 0, (size_t)inst.stride * inst.height);
    long id = d->next_image++;
    snprintf(rel, sizeof rel, "images/%s/%s", cap, name);
    json_array_append_new(d->images, json_pack("{s:I, s:s, s:i, s:i, s:s, s:s, s:O}", "id", (json_int_t)id, "file_name", rel, "width", uni.width,
                                               "height", uni.height, "capture", cap, "frame", name, "registered",
                                               json_object_get(f, "registered")));
    const json_t *st = json_object_get(f, "states"), *po = json_object_get(f, "predicted_only");
    for (size_t l = 0; l < json_array_size(st) && !rc; l++) {
        if (strcmp(json_string_value(json_array_get(st, l)) ? json_string_value(json_array_get(st, l)) : "", "on")) continue;
        if ((rc = jm_path_fmt(src, sizeof src, "%s/masks/light_%zu%s", ws, l, stem)) || (rc = jm_image_read(src, 1, 0, &m))) break;
        const char *kind = json_string_value(json_object_get(json_array_get(lights, l), "kind"));
        rc = annotate(d, id, (int)l, kind ? kind : "quadric", !json_is_true(json_array_get(po, l)), &m, &inst, cap);
        jm_image_free(&m);
    }
    if (!rc && !(rc = jm_path_fmt(dst, sizeof dst, "%s/instances/%s%s", d->dir, cap, stem))) rc = jm_image_write(dst, &inst);
out:
    jm_image_free(&uni), jm_image_free(&inst);
    return rc;
}

static int add_capture(dataset *d, const char *root, const char *cap, long *frames)
{
    char ws[4400], p[4500];
    json_t *rep = NULL;
    int rc = jm_path_fmt(ws, sizeof ws, "%s/%s", root, cap);
    if (!rc && !(rc = jm_report_load(ws, &rep)) && !rep) rc = jm_fail(JM_ERR_INPUT, "%s: no report.json: the capture's export has not run", ws);
    static const char *const sub[] = {"images", "masks", "instances"};
    for (int k = 0; k < 3 && !rc; k++)
        if (!(rc = jm_path_fmt(p, sizeof p, "%s/%s/%s", d->dir, sub[k], cap))) rc = jm_mkdir_p(p);
    const json_t *fr = json_object_get(rep, "frames"), *lights = json_object_get(rep, "lights");
    for (size_t i = 0; i < json_array_size(fr) && !rc; i++) rc = add_frame(d, ws, cap, json_array_get(fr, i), lights);
    *frames = (long)json_array_size(fr);
    json_decref(rep);
    return rc;
}

static const char *const SPLITS[3] = {"train", "val", "test"};

/* Each capture's split: the captures ordered by a hash of their names, a tenth (at least one,
 * from three captures on) to test, as many to val, the rest to train; no capture in two. */
static void assign_splits(char (*caps)[128], int n, int *split)
{
    unsigned long long *h = malloc((size_t)(n ? n : 1) * sizeof *h);
    int *order = malloc((size_t)(n ? n : 1) * sizeof *order);
    if (!h || !order) {
        for (int i = 0; i < n; i++) split[i] = 0;
        free(h), free(order);
        return;
    }
    for (int i = 0; i < n; i++) h[i] = XXH3_64bits(caps[i], strlen(caps[i])), order[i] = i;
    for (int i = 1; i < n; i++) /* insertion sort by hash: n is small */
        for (int k = i; k > 0 && h[order[k]] < h[order[k - 1]]; k--) {
            int t = order[k];
            order[k] = order[k - 1], order[k - 1] = t;
        }
    int nt = n >= 3 ? (n + 5) / 10 : 0;
    if (n >= 3 && nt < 1) nt = 1;
    for (int k = 0; k < n; k++) split[order[k]] = k < nt ? 2 : k < 2 * nt ? 1 : 0;
    free(h), free(order);
}

static json_t *coco(json_t *images, json_t *anns)
{
    char when[32];
    time_t t = time(NULL);
    strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", gmtime(&t));
    return json_pack("{s:{s:s, s:s, s:s}, s:[], s:[{s:i, s:s, s:s}], s:O, s:O}", "info", "description",
                     "specular highlights predicted by jolimas (JOLIMAS light quadrics) on planar surfaces", "version", JM_VERSION, "date_created",
                     when, "licenses", "categories", "id", 1, "name", "specular_highlight", "supercategory", "specular", "images", images,
                     "annotations", anns);
}

/* splits/<split>.json (COCO, that split's images and annotations) and splits/<split>.txt (its
 * captures); counts[s] gets each split's images. */
static int write_splits(const dataset *d, char (*caps)[128], int n, const int *split, long counts[3][3])
{
    char p[4400];
    int rc = jm_path_fmt(p, sizeof p, "%s/splits", d->dir);
    if (!rc) rc = jm_mkdir_p(p);
    for (int s = 0; s < 3 && !rc; s++) {
        json_t *im = json_array(), *an = json_array(), *v;
        size_t k;
        counts[s][0] = counts[s][1] = counts[s][2] = 0;
        json_array_foreach(d->images, k, v) {
            int c = 0;
            while (c < n && strcmp(caps[c], json_string_value(json_object_get(v, "capture")))) c++;
            if (c < n && split[c] == s) json_array_append(im, v), counts[s][1]++;
        }
        json_array_foreach(d->anns, k, v) {
            int c = 0;
            while (c < n && strcmp(caps[c], json_string_value(json_object_get(v, "capture")))) c++;
            if (c < n && split[c] == s) json_array_append(an, v), counts[s][2]++;
        }
        json_t *j = coco(im, an);
        if (!(rc = jm_path_fmt(p, sizeof p, "%s/splits/%s.json", d->dir, SPLITS[s]))) rc = jm_json_save(j, p);
        json_decref(j), json_decref(im), json_decref(an);
        FILE *f = rc || jm_path_fmt(p, sizeof p, "%s/splits/%s.txt", d->dir, SPLITS[s]) ? NULL : fopen(p, "w");
        if (!rc && !f) rc = jm_fail(JM_ERR_IO, "%s: cannot write", p);
        for (int c = 0; f && c < n; c++)
            if (split[c] == s) fprintf(f, "%s\n", caps[c]), counts[s][0]++;
        if (f && fclose(f)) rc = jm_fail(JM_ERR_IO, "%s: cannot write", p);
    }
    return rc;
}

static int write_card(const dataset *d, const char *root, char (*caps)[128], int n, const int *split, long counts[3][3])
{
    char p[4400];
    FILE *f = jm_path_fmt(p, sizeof p, "%s/README.md", d->dir) ? NULL : fopen(p, "w");
    if (!f) return jm_fail(JM_ERR_IO, "%s/README.md: cannot write", d->dir);
    fprintf(f, "# Specular highlight masks (jolimas %s)\n\n"
               "Made by `jolimas dataset` from the batch in `%s`: %d capture(s), %zu images, %zu annotations.\n\n"
               "| split | captures | images | annotations |\n|---|---|---|---|\n",
            JM_VERSION, root, n, json_array_size(d->images), json_array_size(d->anns));
    for (int s = 0; s < 3; s++) fprintf(f, "| %s | %ld | %ld | %ld |\n", SPLITS[s], counts[s][0], counts[s][1], counts[s][2]);
    fprintf(f, "\n## Sources\n\n");
    for (int c = 0; c < n; c++) fprintf(f, "- `%s` (%s)\n", caps[c], SPLITS[split[c]]);
    fprintf(f, "\n## What a mask means\n\n"
               "Each capture is a handheld sequence of a planar surface (a table, a floor) under a few light sources. jolimas\n"
               "fitted one fixed 3D quadric (or a segment, for a tube) per light from the highlights it detected, and predicts\n"
               "the highlight's outline in every frame through the plane's mirror geometry, also where the detector missed it.\n\n"
               "- `images/<capture>/<frame>`: the frame as jolimas read it (upright, its working size).\n"
               "- `masks/<capture>/<stem>.png`: 255 where any light's highlight is predicted (the run's `predict.dilate_px` margin\n"
               "  included; for an unregistered frame, the detected highlights), 0 elsewhere.\n"
               "- `instances/<capture>/<stem>.png`: light id + 1 where that light's highlight is predicted, 0 elsewhere; where\n"
               "  two overlap the lower id is kept (the annotations keep both).\n"
               "- `annotations.json`: COCO instance segmentation, one category (`specular_highlight`), one annotation per lit\n"
               "  light per frame, `segmentation` as compressed RLE (pycocotools' string form, column-major), `light_id`,\n"
               "  `light_kind` (`quadric`, `segment` or `detected`: masked where detected, no model), `detected` (true: the frame's detections agree with the prediction;\n"
               "  false: predicted only, e.g. occluded or too faint) and `capture`.\n"
               "- `splits/<split>.json`: the same per split, whole captures only (no capture in two splits);\n"
               "  `splits/<split>.txt`: its captures.\n\n"
               "Masks are predictions of a model, not hand labels: each capture's `report.html` in the batch shows how well\n"
               "they agree with what was detected.\n");
    return fclose(f) ? jm_fail(JM_ERR_IO, "%s: cannot write", p) : JM_OK;
}

/* Everything into d->dir from b's finished captures (their names into caps, *n of them). */
static int build(dataset *d, const jm_batch *b, char (*caps)[128], int *n)
{
    int rc = JM_OK, split[1024];
    long frames, counts[3][3];
    *n = 0;
    for (int i = 0; i < b->n && !rc && *n < 1024; i++) {
        json_t *rec;
        jm_batch_state st = jm_batch_capture_state(b, i, &rec);
        json_decref(rec);
        if (st != JM_BATCH_DONE) {
            jm_warn("dataset: %s: %s, left out", b->caps[i].name, jm_batch_state_names[st]);
            continue;
        }
        if (!(rc = add_capture(d, b->root, b->caps[i].name, &frames))) snprintf(caps[(*n)++], 128, "%s", b->caps[i].name);
        if (!rc) jm_info("dataset: %s: %ld frames", b->caps[i].name, frames);
    }
    if (!rc && !*n) rc = jm_fail(JM_ERR_INPUT, "%s: no finished capture to make a dataset of", b->root);
    char p[4400];
    json_t *all = rc ? NULL : coco(d->images, d->anns);
    if (!rc && !(rc = jm_path_fmt(p, sizeof p, "%s/annotations.json", d->dir))) rc = jm_json_save(all, p);
    json_decref(all);
    if (!rc) assign_splits(caps, *n, split);
    if (!rc) rc = write_splits(d, caps, *n, split, counts);
    if (!rc) rc = write_card(d, b->root, caps, *n, split, counts);
    return rc;
}

static int empty_or_absent(const char *path)
{
    char first[256];
    return jm_is_dir(path) ? !jm_dir_first_entry(path, NULL, first, sizeof first) : !jm_is_file(path);
}

int jm_cmd_dataset(int argc, char **argv)
{
    static const struct option opts[] = {{"output", required_argument, 0, 'o'}, {"quiet", no_argument, 0, 'q'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *out = NULL;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qh", opts, NULL)) != -1) {
        if (c == 'o') out = optarg;
        else if (c == 'q') jm_log_set_level(JM_LOG_WARN);
        else if (c == 'h') {
            printf("usage: jolimas dataset ROOT -o DS [-q]\n\n"
                   "One dataset from the finished captures of batch ROOT (jolimas batch): images/, masks/ (union),\n"
                   "instances/ (light id + 1), annotations.json (COCO instance segmentation, RLE), splits/ by\n"
                   "capture, and README.md (a dataset card). DS must be new or empty; it appears whole or not at all.\n");
            return JM_OK;
        } else return jm_fail(JM_ERR_USAGE, "dataset: bad option (see jolimas help dataset)");
    }
    if (argc - optind != 1 || !out) return jm_fail(JM_ERR_USAGE, "dataset: expected ROOT -o DS (see jolimas help dataset)");
    if (!empty_or_absent(out)) return jm_fail(JM_ERR_USAGE, "%s: exists and is not empty: give a new or empty folder", out);
    jm_batch b;
    int rc = jm_batch_load(argv[optind], &b), n = 0;
    if (rc) return rc;
    static dataset d;
    static char caps[1024][128];
    memset(&d, 0, sizeof d);
    d.images = json_array(), d.anns = json_array();
    if (!(rc = jm_path_fmt(d.dir, sizeof d.dir, "%s.tmp-%ld", out, (long)getpid())) && !(rc = jm_mkdir_p(d.dir))) rc = build(&d, &b, caps, &n);
    if (!rc && jm_is_dir(out) && rmdir(out)) rc = jm_fail(JM_ERR_IO, "%s: cannot replace the empty folder", out);
    if (!rc && rename(d.dir, out)) rc = jm_fail(JM_ERR_IO, "%s: cannot move the dataset into place", out);
    if (rc) jm_remove_tree(d.dir); /* ours alone: nothing partial is left */
    else jm_info("dataset: %s: %d captures, %zu images, %zu annotations", out, n, json_array_size(d.images), json_array_size(d.anns));
    json_decref(d.images), json_decref(d.anns);
    jm_batch_free(&b);
    return rc;
}
