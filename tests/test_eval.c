/* jolimas eval on a constructed workspace whose every answer is known: poses moved by a known
 * similarity (one rotation off by 1 degree, one frame unregistered), a plane tilted by 2 degrees,
 * a light 5 cm off, rectangle masks with known IoU, a known cleaned-image error. */
#include "testutil.h"

#include "io/cv.h"
#include "io/fs.h"
#include "io/json.h"
#include "pipeline/eval/eval.h"
#include "core/status.h"
#include "sfm/colmap_model.h"
#include "specular/quadric.h"

#define W 64
#define H 48
#define NF 6

static char tmp[256];

/* The known similarity, x_gt = s R x_ws + t, and its inverse. */
static double S_, R_[9], T_[3];
static void to_ws(const double g[3], double w[3])
{
    double d[3] = {g[0] - T_[0], g[1] - T_[1], g[2] - T_[2]};
    for (int r = 0; r < 3; r++) w[r] = (R_[r] * d[0] + R_[3 + r] * d[1] + R_[6 + r] * d[2]) / S_;
}

static void matmul(const double A[9], const double B[9], double C[9])
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) C[3 * r + c] = A[3 * r] * B[c] + A[3 * r + 1] * B[3 + c] + A[3 * r + 2] * B[6 + c];
}

/* A mask with rectangle [x0, x1) x [y0, y1) at value v (nothing when x1 <= x0). */
static void rect(const char *path, int x0, int x1, int y0, int y1, int v, int background, int channels)
{
    jm_image m;
    assert_int_equal(jm_image_alloc(&m, W, H, channels), 0);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            for (int c = 0; c < channels; c++)
                m.data[(size_t)y * m.stride + (size_t)channels * x + c] = (unsigned char)(x >= x0 && x < x1 && y >= y0 && y < y1 ? v : background);
    if (jm_image_write(path, &m)) fail_msg("%s", jm_last_error());
    jm_image_free(&m);
}

static void build(void)
{
    char p[1024], ws[512], gt[512];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    snprintf(gt, sizeof gt, "%s/cap/gt", tmp);
    static const char *const sub[] = {"ws/sparse", "ws/images", "ws/detect", "ws/masks/light_0", "ws/cleaned", "cap/gt"};
    for (int k = 0; k < 6; k++) {
        snprintf(p, sizeof p, "%s/%s", tmp, sub[k]);
        assert_int_equal(jm_mkdir_p(p), 0);
    }
    S_ = 2.5, T_[0] = 0.3, T_[1] = -1.2, T_[2] = 0.7;
    double w[3] = {0.3, -0.5, 0.8};
    jm_rodrigues(w, R_);
    const double light[3] = {0.1, 0.2, 1.5};
    static const int on[NF] = {1, 0, 1, 1, 1, 0};
    static const char *const state[NF] = {"on", "off", "on", "off", "on", "out"}; /* frame 4 wrong */
    json_t *scene = json_object(), *gf = json_array(), *wf = json_array();
    jm_colmap_model m = {0};
    m.ncameras = 1, m.nimages = NF - 1; /* frame 6 unregistered */
    m.cameras = calloc(1, sizeof *m.cameras);
    m.images = calloc(NF, sizeof *m.images);
    *m.cameras = (jm_camera){.id = 1, .model = JM_CAM_PINHOLE, .width = W, .height = H, .nparams = 4, .params = {50, 50, 32, 24}};
    for (int f = 0; f < NF; f++) {
        /* the true camera: on a circle of radius 1 at height 1, looking at the origin */
        double a = 0.4 * f, C[3] = {cos(a), sin(a), 1}, z[3] = {-C[0], -C[1], -C[2]}, up[3] = {0, 0, 1}, x[3], y[3];
        double zn = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
        for (int k = 0; k < 3; k++) z[k] /= zn;
        x[0] = z[1] * up[2] - z[2] * up[1], x[1] = z[2] * up[0] - z[0] * up[2], x[2] = z[0] * up[1] - z[1] * up[0];
        double xn = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
        for (int k = 0; k < 3; k++) x[k] /= xn;
        y[0] = z[1] * x[2] - z[2] * x[1], y[1] = z[2] * x[0] - z[0] * x[2], y[2] = z[0] * x[1] - z[1] * x[0];
        double Rg[9] = {x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2]}, t[3];
        for (int r = 0; r < 3; r++) t[r] = -(Rg[3 * r] * C[0] + Rg[3 * r + 1] * C[1] + Rg[3 * r + 2] * C[2]);
        json_t *o = json_object(), *Rj = json_array(), *lo = json_array();
        for (int r = 0; r < 3; r++) json_array_append_new(Rj, jm_json_darray(Rg + 3 * r, 3));
        json_array_append_new(lo, json_boolean(on[f]));
        snprintf(p, sizeof p, "frame_%04d.png", f + 1);
        json_object_set_new(o, "name", json_string(p));
        json_object_set_new(o, "R_w2c", Rj);
        json_object_set_new(o, "t", jm_json_darray(t, 3));
        json_object_set_new(o, "C", jm_json_darray(C, 3));
        json_object_set_new(o, "lights_on", lo);
        json_array_append_new(gf, o);
        /* the workspace names frames differently: matched through source_index */
        char name[64];
        snprintf(name, sizeof name, "frame_%06d.png", f + 1);
        json_t *wo = json_object();
        json_object_set_new(wo, "name", json_string(name));
        json_object_set_new(wo, "source_index", json_integer(f));
        json_array_append_new(wf, wo);
        if (f < NF - 1) {
            /* COLMAP frame: rotation Rg R, centre to_ws(C); frame 3 turned 1 degree about its axis */
            double Rw[9], Cw[3], turn[9], w3[3] = {0, 0, f == 2 ? M_PI / 180 : 0}, Rt[9];
            matmul(Rg, R_, Rw);
            jm_rodrigues(w3, turn);
            matmul(turn, Rw, Rt);
            to_ws(C, Cw);
            jm_colmap_image *im = &m.images[f];
            im->id = (unsigned)f + 1, im->camera_id = 1, im->name = strdup(name);
            jm_R_to_quat(Rt, im->q);
            for (int r = 0; r < 3; r++) im->t[r] = -(Rt[3 * r] * Cw[0] + Rt[3 * r + 1] * Cw[1] + Rt[3 * r + 2] * Cw[2]);
        }
        /* masks: truth A = [10,30) x [10,20) on frames 1-5 */
        int has = f < 5;
        snprintf(p, sizeof p, "%s/mask_L0_%04d.png", gt, f + 1);
        rect(p, 10, has ? 30 : 0, 10, 20, 255, 0, 1);
        static const int px0[NF] = {10, 20, 10, 0, 15, 0}, px1[NF] = {30, 40, 30, 0, 35, 0};
        snprintf(p, sizeof p, "%s/masks/light_0/frame_%06d.png", ws, f + 1);
        rect(p, px0[f], px1[f], 10, 20, 255, 0, 1);
        snprintf(p, sizeof p, "%s/masks/frame_%06d.png", ws, f + 1);
        rect(p, px0[f], px1[f], 10, 20, 255, 0, 1);
        snprintf(p, sizeof p, "%s/detect/frame_%06d.png", ws, f + 1);
        rect(p, 10, has ? 30 : 0, 10, 20, 255, 0, 1);
        if (f == 0) { /* plus a false blob in frame 1 */
            jm_image d;
            assert_int_equal(jm_image_read(p, 1, 0, &d), 0);
            for (int y = 35; y < 45; y++)
                for (int x2 = 50; x2 < 60; x2++) d.data[(size_t)y * d.stride + x2] = 255;
            assert_int_equal(jm_image_write(p, &d), 0);
            jm_image_free(&d);
        }
        snprintf(p, sizeof p, "%s/images/frame_%06d.png", ws, f + 1);
        rect(p, 10, has ? 30 : 0, 10, 20, 255, 0, 3); /* white highlight on black: the baseline finds A exactly */
    }
    /* frame 1: diffuse truth 100 everywhere, cleaned 110 inside A */
    snprintf(p, sizeof p, "%s/diffuse_0001.png", gt);
    rect(p, 0, 0, 0, 0, 0, 100, 3);
    snprintf(p, sizeof p, "%s/cleaned/frame_000001.png", ws);
    rect(p, 10, 30, 10, 20, 110, 100, 3);
    json_t *K = json_array(), *lights = json_array(), *L0 = json_object();
    double Kr[3][3] = {{50, 0, 32}, {0, 50, 24}, {0, 0, 1}}, pl[4] = {0, 0, 1, 0};
    for (int r = 0; r < 3; r++) json_array_append_new(K, jm_json_darray(Kr[r], 3));
    json_object_set_new(L0, "kind", json_string("point"));
    json_object_set_new(L0, "position", jm_json_darray(light, 3));
    json_array_append_new(lights, L0);
    json_object_set_new(scene, "width", json_integer(W));
    json_object_set_new(scene, "height", json_integer(H));
    json_object_set_new(scene, "K", K);
    json_object_set_new(scene, "plane", jm_json_darray(pl, 4));
    json_object_set_new(scene, "lights", lights);
    json_object_set_new(scene, "frames", gf);
    snprintf(p, sizeof p, "%s/scene.json", gt);
    assert_int_equal(jm_json_save(scene, p), 0);
    json_decref(scene);
    json_t *fj = json_object();
    json_object_set_new(fj, "frames", wf);
    snprintf(p, sizeof p, "%s/frames.json", ws);
    assert_int_equal(jm_json_save(fj, p), 0);
    json_decref(fj);
    snprintf(p, sizeof p, "%s/sparse", ws);
    assert_int_equal(jm_colmap_write_text(p, &m), 0);
    jm_colmap_free(&m);
    /* the plane: the true z = 0 tilted by 2 degrees, in the COLMAP frame */
    double ng[3] = {sin(2 * M_PI / 180), 0, cos(2 * M_PI / 180)}, nw[3], o0[3] = {0, 0, 0}, ow[3];
    for (int r = 0; r < 3; r++) nw[r] = R_[r] * ng[0] + R_[3 + r] * ng[1] + R_[6 + r] * ng[2];
    to_ws(o0, ow);
    double d = -(nw[0] * ow[0] + nw[1] * ow[1] + nw[2] * ow[2]), u[3] = {nw[1], -nw[0], 0}, v[3];
    double un = hypot(u[0], u[1]);
    u[0] /= un, u[1] /= un;
    v[0] = nw[1] * u[2] - nw[2] * u[1], v[1] = nw[2] * u[0] - nw[0] * u[2], v[2] = nw[0] * u[1] - nw[1] * u[0];
    json_t *pj = json_object();
    json_object_set_new(pj, "normal", jm_json_darray(nw, 3));
    json_object_set_new(pj, "d", json_real(d));
    json_object_set_new(pj, "origin", jm_json_darray(ow, 3));
    json_object_set_new(pj, "axis_u", jm_json_darray(u, 3));
    json_object_set_new(pj, "axis_v", jm_json_darray(v, 3));
    snprintf(p, sizeof p, "%s/plane.json", ws);
    assert_int_equal(jm_json_save(pj, p), 0);
    json_decref(pj);
    /* the light: 3 cm along x and 4 cm along z off the truth; fit on frames 1-4 */
    double off[3] = {light[0] + 0.03, light[1], light[2] + 0.04}, cw[3];
    to_ws(off, cw);
    json_t *lj = json_object(), *ls = json_array(), *l0 = json_object(), *st = json_array(), *ff = json_array(), *q = json_array(),
           *names = json_array();
    for (int f = 0; f < NF; f++) {
        snprintf(p, sizeof p, "frame_%06d.png", f + 1);
        json_array_append_new(names, json_string(p));
        json_array_append_new(st, json_string(state[f]));
        if (f < 4) json_array_append_new(ff, json_string(p));
    }
    /* the unit sphere at cw: Q* = Z diag(1, 1, 1, -1) Z^T, Z = [I cw; 0 1] */
    for (int r = 0; r < 4; r++) {
        double row[4];
        for (int k = 0; k < 3; k++) row[k] = r < 3 ? (r == k) - cw[r] * cw[k] : -cw[k];
        row[3] = r < 3 ? -cw[r] : -1;
        json_array_append_new(q, jm_json_darray(row, 4));
    }
    json_object_set_new(l0, "id", json_integer(0));
    json_object_set_new(l0, "center", jm_json_darray(cw, 3));
    json_object_set_new(l0, "dual_quadric", q);
    json_object_set_new(l0, "state", st);
    json_object_set_new(l0, "fit_frames", ff);
    json_array_append_new(ls, l0);
    json_object_set_new(lj, "frames", names);
    json_object_set_new(lj, "lights", ls);
    snprintf(p, sizeof p, "%s/lights.json", ws);
    assert_int_equal(jm_json_save(lj, p), 0);
    json_decref(lj);
}

static double get(const json_t *r, const char *a, const char *b, const char *c)
{
    const json_t *v = json_object_get(r, a);
    if (b) v = json_object_get(v, b);
    if (c) v = json_object_get(v, c);
    if (!json_is_number(v)) fail_msg("%s.%s.%s is not a number", a, b ? b : "", c ? c : "");
    return json_number_value(v);
}

static void test_known_answers(void **s)
{
    (void)s;
    build();
    char ws[512], cap[512];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    json_t *r;
    if (jm_eval(ws, cap, &r)) fail_msg("%s", jm_last_error());
    assert_near(get(r, "poses", "registered", NULL), 5, 0);
    assert_near(get(r, "poses", "frames", NULL), 6, 0);
    assert_near(get(r, "poses", "scale", NULL), S_, 1e-9);
    assert_near(get(r, "poses", "centre_error_median_m", NULL), 0, 1e-9);
    assert_near(get(r, "poses", "rotation_error_median_deg", NULL), 0, 1e-6);
    assert_near(get(r, "poses", "rotation_error_max_deg", NULL), 1, 1e-6);
    assert_near(get(r, "plane_normal_error_deg", NULL, NULL), 2, 1e-6);
    assert_near(get(r, "lights", "reconstructed", NULL), 1, 0);
    json_t *l0 = json_array_get(json_object_get(json_object_get(r, "lights"), "per_light"), 0);
    assert_near(get(l0, "centre_error_m", NULL, NULL), 0.05, 1e-9);
    assert_near(get(l0, "state_correct", NULL, NULL), 5, 0);
    assert_near(get(l0, "state_frames", NULL, NULL), 6, 0);
    /* fit frames 1-4: IoU {1, 1/3, 1, 0}, precision {1, 1/2, 1}, recall {1, 1/2, 1, 0} */
    assert_near(get(l0, "fit", "frames", NULL), 4, 0);
    assert_near(get(l0, "fit", "iou_median", NULL), 2.0 / 3, 1e-12);
    assert_near(get(l0, "fit", "precision_median", NULL), 1, 1e-12);
    assert_near(get(l0, "fit", "recall_median", NULL), 0.75, 1e-12);
    /* held out 5-6: IoU 150/250 on frame 5, frame 6 empty in both */
    assert_near(get(l0, "unfitted", "frames", NULL), 2, 0);
    assert_near(get(l0, "unfitted", "frames_both_empty", NULL), 1, 0);
    assert_near(get(l0, "unfitted", "iou_median", NULL), 0.6, 1e-12);
    /* detector: A on frames 1-5, a false blob on frame 1 */
    assert_near(get(r, "detect", "iou_median", NULL), 1, 1e-12);
    assert_near(get(r, "detect", "highlights_found", NULL), 5, 0);
    assert_near(get(r, "detect", "highlights_total", NULL), 5, 0);
    assert_near(get(r, "detect", "frames_with_false_blob", NULL), 1, 0);
    /* one true light: its share of the detected mask is the whole mask */
    assert_near(get(l0, "detected", "iou_median", NULL), get(r, "detect", "iou_median", NULL), 0);
    assert_near(get(l0, "detected", "frames", NULL), get(r, "detect", "frames", NULL), 0);
    assert_near(get(r, "baseline", "iou_median", NULL), 1, 1e-12);
    assert_near(get(r, "baseline", "frames_with_false_blob", NULL), 0, 0);
    /* cleaned: error 10 inside A -> 20 log10(25.5); untouched 155; inpainted from black 100 */
    assert_near(get(r, "cleaned", "frames", NULL), 1, 0);
    assert_near(get(r, "cleaned", "psnr_cleaned_db", NULL), 20 * log10(25.5), 1e-9);
    assert_near(get(r, "cleaned", "psnr_untouched_db", NULL), 20 * log10(255.0 / 155), 1e-9);
    assert_near(get(r, "cleaned", "psnr_inpaint_db", NULL), 20 * log10(2.55), 1e-9);
    json_decref(r);
    jm_remove_tree(tmp);
}

/* Two true lights, A = [10,30) x [10,20) and B = [40,60) x [10,20): each light's share of the
 * detected mask is the detected pixels nearer its truth. Detected: A whole, B's [42,60) (0.9 of
 * it), and on frame 1 the false blob [50,60) x [35,45) (15 px from B, 25 from A: B's). */
static void test_detected_shares(void **s)
{
    (void)s;
    build();
    char p[1024], ws[512], cap[512];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    snprintf(p, sizeof p, "%s/gt/scene.json", cap);
    json_t *scene = json_load_file(p, 0, NULL), *L1 = json_object();
    assert_non_null(scene);
    const double far[3] = {2, 2, 1.5};
    json_object_set_new(L1, "kind", json_string("point"));
    json_object_set_new(L1, "position", jm_json_darray(far, 3));
    json_array_append_new(json_object_get(scene, "lights"), L1);
    size_t f;
    json_t *fr;
    json_array_foreach(json_object_get(scene, "frames"), f, fr) json_array_append_new(json_object_get(fr, "lights_on"), json_true());
    assert_int_equal(jm_json_save(scene, p), 0);
    json_decref(scene);
    for (int k = 0; k < NF; k++) {
        const int has = k < 5;
        snprintf(p, sizeof p, "%s/gt/mask_L1_%04d.png", cap, k + 1);
        rect(p, 40, has ? 60 : 0, 10, 20, 255, 0, 1);
        snprintf(p, sizeof p, "%s/detect/frame_%06d.png", ws, k + 1);
        jm_image d;
        assert_int_equal(jm_image_read(p, 1, 0, &d), 0);
        for (int y = 10; y < 20 && has; y++)
            for (int x = 42; x < 60; x++) d.data[(size_t)y * d.stride + x] = 255;
        assert_int_equal(jm_image_write(p, &d), 0);
        jm_image_free(&d);
    }
    json_t *r;
    if (jm_eval(ws, cap, &r)) fail_msg("%s", jm_last_error());
    json_t *per = json_object_get(json_object_get(r, "lights"), "per_light"), *l0 = json_array_get(per, 0), *l1 = json_array_get(per, 1);
    /* A: exactly its truth on frames 1-5, frame 6 empty in both */
    assert_near(get(l0, "detected", "frames", NULL), 6, 0);
    assert_near(get(l0, "detected", "frames_both_empty", NULL), 1, 0);
    assert_near(get(l0, "detected", "iou_median", NULL), 1, 1e-12);
    assert_near(get(l0, "detected", "precision_median", NULL), 1, 1e-12);
    /* B: IoU 180/300 on frame 1 (the false blob), 180/200 on 2-5; precision 180/280 then 1 */
    assert_near(get(l1, "detected", "frames_both_empty", NULL), 1, 0);
    assert_near(get(l1, "detected", "iou_median", NULL), 0.9, 1e-12);
    assert_near(get(l1, "detected", "recall_median", NULL), 0.9, 1e-12);
    assert_near(get(l1, "detected", "precision_median", NULL), 1, 1e-12);
    assert_near(get(l1, "detected", "area_ratio_median", NULL), 0.9, 1e-12);
    json_decref(r);
    jm_remove_tree(tmp);
}

/* A ground-truth mask of the wrong size: one error naming the file and both sizes. */
static void test_bad_ground_truth(void **s)
{
    (void)s;
    build();
    char p[1024], ws[512], cap[512];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    jm_image m;
    assert_int_equal(jm_image_alloc(&m, 10, 10, 1), 0);
    memset(m.data, 0, 100);
    snprintf(p, sizeof p, "%s/gt/mask_L0_0003.png", cap);
    assert_int_equal(jm_image_write(p, &m), 0);
    jm_image_free(&m);
    json_t *r = NULL;
    assert_int_equal(jm_eval(ws, cap, &r), JM_ERR_INPUT);
    assert_null(r);
    char want[1200];
    snprintf(want, sizeof want, "%s: 10x10, expected 64x48", p);
    assert_string_equal(jm_last_error(), want);
    snprintf(p, sizeof p, "%s/gt/scene.json", cap);
    remove(p);
    assert_int_equal(jm_eval(ws, cap, &r), JM_ERR_INPUT);
    jm_remove_tree(tmp);
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_known_answers), cmocka_unit_test(test_detected_shares),
                                       cmocka_unit_test(test_bad_ground_truth)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
