/* The full pipeline, with real COLMAP, on the rendered development captures in
 * ../shared/dev-data (Blender Cycles, GGX). Skipped, with a message, when they are absent. */
#include "testutil.h"

#include "io/cv.h"
#include "io/fs.h"
#include "io/json.h"
#include "pipeline/status.h"
#include "sfm/align.h"
#include "sfm/camera.h"
#include "sfm/colmap_model.h"

#include <sys/wait.h>

#define DEV JM_SOURCE_DIR "/../shared/dev-data"

static char tmp[256];

static int have_dev(void)
{
    if (jm_is_dir(DEV "/dev_bulb_slate") && jm_is_dir(DEV "/dev_pair_switch")) return 1;
    print_message("skipped: %s not found (these tests need the development captures beside the checkout)\n", DEV);
    return 0;
}

static int run(const char *args)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s/jolimas %s -q > %s/log.txt 2>&1", JM_BINARY_DIR, args, tmp);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

typedef struct {
    json_t *scene;
    double s, R[9], t[3]; /* COLMAP -> ground truth */
    int n;
} gt_t;

/* Poses against the ground truth: all registered, median rotation / centre error, plane normal. */
static void check_poses(const char *cap, const char *ws, gt_t *g)
{
    char p[1024];
    snprintf(p, sizeof p, "%s/gt/scene.json", cap);
    assert_int_equal(jm_json_load(p, &g->scene), 0);
    json_t *fr = json_object_get(g->scene, "frames");
    g->n = (int)json_array_size(fr);
    jm_colmap_model m;
    snprintf(p, sizeof p, "%s/sparse", ws);
    assert_int_equal(jm_colmap_read(p, &m), 0);
    assert_int_equal(m.nimages, (size_t)g->n);
    double *A = malloc(sizeof(double) * 3 * (size_t)g->n), *B = malloc(sizeof(double) * 3 * (size_t)g->n);
    double cerr[64], rerr[64], lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
    for (int i = 0; i < g->n; i++) {
        char name[64];
        snprintf(name, sizeof name, "frame_%04d.png", i + 1);
        const jm_colmap_image *im = jm_colmap_image_by_name(&m, name);
        if (!im) snprintf(name, sizeof name, "frame_%06d.png", i + 1), im = jm_colmap_image_by_name(&m, name);
        assert_non_null(im);
        jm_colmap_image_center(im, A + 3 * i);
        jm_json_get_darray(json_object_get(json_array_get(fr, (size_t)i), "C"), B + 3 * i, 3);
        for (int j = 0; j < 3; j++) lo[j] = fmin(lo[j], B[3 * i + j]), hi[j] = fmax(hi[j], B[3 * i + j]);
    }
    assert_int_equal(jm_similarity_align(A, B, (size_t)g->n, &g->s, g->R, g->t), 0);
    for (int i = 0; i < g->n; i++) {
        char name[64];
        snprintf(name, sizeof name, "frame_%04d.png", i + 1);
        const jm_colmap_image *im = jm_colmap_image_by_name(&m, name);
        if (!im) snprintf(name, sizeof name, "frame_%06d.png", i + 1), im = jm_colmap_image_by_name(&m, name);
        double y[3], Rc[9], Rg[9], row[3];
        jm_similarity_apply(g->s, g->R, g->t, A + 3 * i, y);
        cerr[i] = sqrt(pow(y[0] - B[3 * i], 2) + pow(y[1] - B[3 * i + 1], 2) + pow(y[2] - B[3 * i + 2], 2));
        json_t *Rj = json_object_get(json_array_get(fr, (size_t)i), "R_w2c");
        for (int r = 0; r < 3; r++) {
            jm_json_get_darray(json_array_get(Rj, (size_t)r), row, 3);
            for (int c = 0; c < 3; c++) Rg[3 * r + c] = row[c];
        }
        jm_quat_to_R(im->q, Rc);
        /* Rg ~ Rc R^T: trace of Rg^T Rc R^T */
        double tr = 0;
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) {
                double rc_rt = 0;
                for (int k = 0; k < 3; k++) rc_rt += Rc[3 * a + k] * g->R[3 * b + k];
                tr += Rg[3 * a + b] * rc_rt;
            }
        rerr[i] = acos(fmax(-1, fmin(1, (tr - 1) / 2))) * 180 / M_PI;
    }
    double extent = sqrt(pow(hi[0] - lo[0], 2) + pow(hi[1] - lo[1], 2) + pow(hi[2] - lo[2], 2));
    json_t *pj;
    snprintf(p, sizeof p, "%s/plane.json", ws);
    assert_int_equal(jm_json_load(p, &pj), 0);
    double n[3], nw[3];
    jm_json_get_darray(json_object_get(pj, "normal"), n, 3);
    for (int r = 0; r < 3; r++) nw[r] = g->R[3 * r] * n[0] + g->R[3 * r + 1] * n[1] + g->R[3 * r + 2] * n[2];
    double nerr = acos(fmin(1, nw[2])) * 180 / M_PI; /* the truth is z = 0, cameras above */
    double mc = median(cerr, g->n), mr = median(rerr, g->n);
    print_message("%s: %d/%d registered, centre error median %.2f mm (%.3f %% of %.2f m), rotation median %.3f deg, plane normal %.3f deg\n",
                  cap, g->n, g->n, 1000 * mc, 100 * mc / extent, extent, mr, nerr);
    assert_true(mr <= 0.2);
    assert_true(mc <= 0.01 * extent);
    assert_true(nerr <= 0.5);
    json_decref(pj);
    free(A), free(B);
    jm_colmap_free(&m);
}

/* Detection against the ground-truth masks (union of the lights). */
static void check_detection(const char *cap, const char *ws, const gt_t *g, const char *stemfmt)
{
    double iou[64];
    int found = 0, total = 0, falsef = 0;
    for (int f = 1; f <= g->n; f++) {
        char p[1024], stem[64];
        snprintf(stem, sizeof stem, stemfmt, f);
        jm_image dm, gm[2] = {{0}};
        snprintf(p, sizeof p, "%s/detect/%s.png", ws, stem);
        assert_int_equal(jm_image_read(p, 1, 0, &dm), 0);
        size_t N = (size_t)dm.width * dm.height;
        unsigned char *uni = calloc(N, 1);
        int nl = (int)json_array_size(json_object_get(g->scene, "lights"));
        for (int l = 0; l < nl; l++) {
            snprintf(p, sizeof p, "%s/gt/mask_L%d_%04d.png", cap, l, f);
            assert_int_equal(jm_image_read(p, 1, 0, &gm[l]), 0);
            for (size_t q = 0; q < N; q++) uni[q] |= gm[l].data[q] != 0;
            /* a light's highlight of >= 200 px counts as found if any detected pixel covers it */
            size_t area = 0, hit = 0;
            for (size_t q = 0; q < N; q++) area += gm[l].data[q] != 0, hit += gm[l].data[q] && dm.data[q];
            if (area >= 200) total++, found += hit > 0;
            jm_image_free(&gm[l]);
        }
        long in = 0, un = 0, outside = 0;
        for (size_t q = 0; q < N; q++) in += uni[q] && dm.data[q], un += uni[q] || dm.data[q];
        /* a false blob: a detected component that overlaps no true highlight */
        int *lab, nlab;
        assert_int_equal(jm_cv_components(&dm, &lab, &nlab), 0);
        unsigned char *hits = calloc((size_t)nlab, 1);
        for (size_t q = 0; q < N; q++)
            if (lab[q] && uni[q]) hits[lab[q]] = 1;
        for (int k = 1; k < nlab; k++) outside |= !hits[k];
        free(hits);
        free(lab);
        falsef += outside;
        iou[f - 1] = un ? (double)in / un : 1;
        free(uni);
        jm_image_free(&dm);
    }
    double mi = median(iou, g->n);
    print_message("%s: detection median IoU %.3f, highlights >= 200 px found %d/%d, frames with a false blob %d/%d\n", cap, mi, found,
                  total, falsef, g->n);
    assert_true(mi >= 0.70);
    assert_true(found >= 0.95 * total);
    assert_true(falsef <= 0.05 * g->n);
}

/* Light centre (after alignment) and the frames' states against ground truth. */
static void check_light(const char *ws, const gt_t *g, int truth, double max_err, double *err, int *state_ok)
{
    char p[1024];
    json_t *lj;
    snprintf(p, sizeof p, "%s/lights.json", ws);
    assert_int_equal(jm_json_load(p, &lj), 0);
    double tl[3];
    jm_json_get_darray(json_object_get(json_array_get(json_object_get(g->scene, "lights"), (size_t)truth), "position"), tl, 3);
    json_t *ls = json_object_get(lj, "lights");
    double best = 1e9;
    int bi = -1;
    for (size_t k = 0; k < json_array_size(ls); k++) {
        double c[3], y[3];
        jm_json_get_darray(json_object_get(json_array_get(ls, k), "center"), c, 3);
        jm_similarity_apply(g->s, g->R, g->t, c, y);
        double e = sqrt(pow(y[0] - tl[0], 2) + pow(y[1] - tl[1], 2) + pow(y[2] - tl[2], 2));
        if (e < best) best = e, bi = (int)k;
    }
    assert_true(bi >= 0);
    *err = best;
    json_t *st = json_object_get(json_array_get(ls, (size_t)bi), "state");
    *state_ok = 0;
    for (int f = 0; f < g->n; f++) {
        int on = json_is_true(json_array_get(json_object_get(json_array_get(json_object_get(g->scene, "frames"), (size_t)f), "lights_on"), (size_t)truth));
        const char *v = json_string_value(json_array_get(st, (size_t)f));
        *state_ok += on ? !strcmp(v, "on") : strcmp(v, "on") != 0;
    }
    assert_true(best <= max_err);
    json_decref(lj);
}

static void test_bulb_slate_holdout(void **s)
{
    (void)s;
    if (!have_dev()) skip();
    jm_test_tmpdir(tmp, sizeof tmp);
    char ws[512], args[2048];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    const char *cap = DEV "/dev_bulb_slate";
    snprintf(args, sizeof args, "run %s/capture.mp4 -o %s --set quadrics.fit_frames=1-21", cap, ws);
    assert_int_equal(run(args), 0);
    gt_t g;
    check_poses(cap, ws, &g);
    check_detection(cap, ws, &g, "frame_%06d");
    double err;
    int ok;
    check_light(ws, &g, 0, 0.05, &err, &ok);
    /* held-out frames 22-30: IoU with the true mask, coverage of radiance >= 1 */
    double iou[9], cov[9];
    for (int f = 22; f <= 30; f++) {
        char p[1024];
        jm_image pm, gm, sp;
        snprintf(p, sizeof p, "%s/masks/light_0/frame_%06d.png", ws, f);
        assert_int_equal(jm_image_read(p, 1, 0, &pm), 0);
        snprintf(p, sizeof p, "%s/gt/mask_L0_%04d.png", cap, f);
        assert_int_equal(jm_image_read(p, 1, 0, &gm), 0);
        snprintf(p, sizeof p, "%s/gt/spec_L0_%04d.png", cap, f);
        assert_int_equal(jm_image_read(p, 1, 0, &sp), 0); /* 16-bit read as 8-bit: value/256, so >= 4 is radiance >= 1.024 */
        long in = 0, un = 0, strong = 0, hit = 0;
        for (size_t q = 0; q < (size_t)pm.width * pm.height; q++) {
            in += pm.data[q] && gm.data[q], un += pm.data[q] || gm.data[q];
            strong += sp.data[q] >= 4, hit += sp.data[q] >= 4 && pm.data[q];
        }
        iou[f - 22] = un ? (double)in / un : 1;
        cov[f - 22] = strong ? (double)hit / strong : 1;
        jm_image_free(&pm), jm_image_free(&gm), jm_image_free(&sp);
    }
    double mi = median(iou, 9), mc = median(cov, 9);
    print_message("dev_bulb_slate, fit 1-21: light error %.1f cm, held-out IoU median %.3f, coverage of radiance >= 1 median %.3f, state %d/%d\n",
                  100 * err, mi, mc, ok, g.n);
    assert_true(mi >= 0.75);
    assert_true(mc >= 0.95);
    assert_true(ok >= 0.95 * g.n);
    json_decref(g.scene);
    jm_remove_tree(tmp);
}

static void test_pair_switch(void **s)
{
    (void)s;
    if (!have_dev()) skip();
    jm_test_tmpdir(tmp, sizeof tmp);
    char ws[512], args[2048];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    const char *cap = DEV "/dev_pair_switch";
    snprintf(args, sizeof args, "run %s/images -o %s", cap, ws);
    assert_int_equal(run(args), 0);
    gt_t g;
    check_poses(cap, ws, &g);
    check_detection(cap, ws, &g, "frame_%04d");
    char p[1024];
    json_t *lj;
    snprintf(p, sizeof p, "%s/lights.json", ws);
    assert_int_equal(jm_json_load(p, &lj), 0);
    size_t nl = json_array_size(json_object_get(lj, "lights"));
    json_decref(lj);
    double eb, et;
    int okb, okt;
    check_light(ws, &g, 0, 0.05, &eb, &okb);  /* the bulb, switched off for frames 13-19 */
    check_light(ws, &g, 1, 0.15, &et, &okt);  /* the 1 m tube: its centre is loosely defined */
    print_message("dev_pair_switch: %zu lights; bulb error %.1f cm, state %d/%d; tube error %.1f cm, state %d/%d\n", nl, 100 * eb, okb,
                  g.n, 100 * et, okt, g.n);
    assert_int_equal(nl, 2);
    assert_true(okb >= 0.95 * g.n);
    json_decref(g.scene);
    jm_remove_tree(tmp);
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_bulb_slate_holdout), cmocka_unit_test(test_pair_switch)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
