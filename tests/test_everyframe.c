/* Every frame of a video (issue 18): a 120-frame generator walk encoded by the real ffmpeg as a
 * phone would (a rotation tag over frames stored turned, a variable frame rate), run with one
 * keyframe in four: COLMAP sees the keyframes, the rest are localised against their model, and
 * every frame gets a pose and every output. Needs colmap and ffmpeg. */
#include "testeval.h"

#include "io/cv.h"
#include "io/exr.h"
#include "io/fs.h"
#include "pipeline/workspace/frames_file.h"
#include "pipeline/workspace/lights_file.h"
#include "pipeline/workspace/plane_file.h"
#include "pipeline/workspace/scene.h"
#include "sfm/colmap_model.h"
#include "sfm/localise.h"
#include "specular/predict.h"
#include "synth_scene.h"

#include <sys/wait.h>

#define FRAMES 120

static char tmp[256], err[8192];

/* Frame i's time in the stream: 33 ms apart for the first 60 frames, then 42 ms (about 30 then 24 fps). */
static double vfr_time(int i) { return i < 60 ? 0.033 * i : 1.98 + 0.042 * (i - 60); }

/* Every 7th frame, keyframes and others: masks/light_0/ is the light's predicted shape rastered
 * from lights.json and the frame's pose (where it is on; empty where not), masks/ the union, and
 * the EXR's light_0.Y the same mask (0 or 1) and detect.Y the detector's mask. */
static void check_masks_and_exr(const char *ws)
{
    jm_scene sc;
    jm_lights L;
    assert_int_equal(jm_scene_load(ws, 0, &sc), 0);
    assert_int_equal(jm_lights_load(ws, sc.n, &L), 0);
    assert_int_equal(L.n, 1);
    const int W = sc.width, H = sc.height;
    unsigned char *want = malloc((size_t)W * H);
    long lit = 0;
    for (size_t i = 0; i < sc.n; i += 7) {
        const jm_frame *f = &sc.frames[i];
        char stem[256], p[1024];
        jm_path_stem(stem, sizeof stem, f->name);
        memset(want, 0, (size_t)W * H);
        jm_shape sh;
        if (jm_lights_predicted(&L, 0, i, f->registered, f->Pm, &sh)) lit += jm_predict_shape_raster(&sc.cam, &sh, want, W, H, 255) > 0;
        jm_image m, u, d;
        snprintf(p, sizeof p, "%s/masks/light_0/%s.png", ws, stem);
        assert_int_equal(jm_image_read(p, 1, 0, &m), 0);
        snprintf(p, sizeof p, "%s/masks/%s.png", ws, stem);
        assert_int_equal(jm_image_read(p, 1, 0, &u), 0);
        snprintf(p, sizeof p, "%s/detect/%s.png", ws, stem);
        assert_int_equal(jm_image_read(p, 1, 0, &d), 0);
        jm_exr_image e;
        snprintf(p, sizeof p, "%s/exr/%s.exr", ws, stem);
        assert_int_equal(jm_exr_read(p, 0, &e), 0);
        const float *el = jm_exr_channel(&e, "light_0.Y"), *ed = jm_exr_channel(&e, "detect.Y");
        assert_non_null(el);
        assert_non_null(ed);
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                size_t q = (size_t)y * W + x;
                unsigned char mv = m.data[(size_t)y * m.stride + x], uv = u.data[(size_t)y * u.stride + x], dv = d.data[(size_t)y * d.stride + x];
                if (mv != want[q] || uv != want[q] || el[q] != (want[q] ? 1.0f : 0.0f) || ed[q] != (dv ? 1.0f : 0.0f))
                    fail_msg("%s (%d, %d): predicted %d, light_0 mask %d, union %d, EXR light_0.Y %g; detect %d, EXR detect.Y %g", f->name, x, y,
                             want[q], mv, uv, el[q], dv, ed[q]);
            }
        jm_exr_free(&e);
        jm_image_free(&m), jm_image_free(&u), jm_image_free(&d);
    }
    print_message("masks and EXR channels of every 7th frame match the predictions from lights.json (%ld of them lit)\n", lit);
    assert_true(lit >= 10);
    /* issue 38: each EXR header carries its own frame's light data, so the last frame's is no
     * larger than the first's but for the digits of its numbers (the whole lights.json grew with
     * every frame's state: the headers O(n^2) in total) */
    size_t hl[2];
    for (int k = 0; k < 2; k++) {
        char stem[256], p[1024], *t;
        jm_path_stem(stem, sizeof stem, sc.frames[k ? sc.n - 1 : 0].name);
        snprintf(p, sizeof p, "%s/exr/%s.exr", ws, stem);
        assert_int_equal(jm_exr_read_attr_string(p, "jolimas/lights", &t), 0);
        hl[k] = strlen(t);
        free(t);
    }
    print_message("jolimas/lights in the EXR header: %zu bytes in frame 1, %zu in frame %zu\n", hl[0], hl[1], sc.n);
    assert_true(hl[1] <= hl[0] + 64 && hl[0] < 1024);
    free(want);
    jm_lights_free(&L);
    jm_scene_free(&sc);
}

/* The gaps between keyframes are tracked side by side (run.threads) and added in frame order: the
 * keyframes' model (sfm/models/0) localised again on 1 and on 3 threads (runs of gaps split
 * unevenly) is the same model, to the last digit of its text files. */
static void check_localise_threads(const char *ws)
{
    jm_frame_rec *fr;
    size_t n;
    jm_plane pl;
    char p[1200], cmd[2600];
    assert_int_equal(jm_frames_file_load(ws, &fr, &n), 0);
    assert_int_equal(jm_plane_file_load(ws, &pl), 0);
    char **names = calloc(n, sizeof *names), **paths = calloc(n, sizeof *paths);
    jm_localise_result *res = calloc(n, sizeof *res);
    for (size_t i = 0; i < n; i++) {
        names[i] = fr[i].name;
        snprintf(p, sizeof p, "%s/images/%s", ws, fr[i].name);
        paths[i] = strdup(p);
    }
    for (int k = 0; k < 2; k++) {
        jm_colmap_model m;
        jm_localise_opts o;
        jm_localise_opts_init(&o);
        o.plane_px = pl.threshold, o.threads = k ? 3 : 1;
        snprintf(p, sizeof p, "%s/sfm/models/0", ws);
        assert_int_equal(jm_colmap_read(p, &m), 0);
        assert_int_equal(jm_localise(&m, &pl, names, paths, n, &o, res), 0);
        snprintf(p, sizeof p, "%s/loc%d", tmp, o.threads);
        assert_int_equal(jm_mkdir_p(p), 0);
        assert_int_equal(jm_colmap_write_text(p, &m), 0);
        jm_colmap_free(&m);
    }
    snprintf(cmd, sizeof cmd, "diff -r %s/loc1 %s/loc3 > /dev/null", tmp, tmp);
    assert_int_equal(system(cmd), 0);
    for (size_t i = 0; i < n; i++) free(paths[i]);
    free(names), free(paths), free(res);
    jm_frames_file_free(fr, n);
}

static void test_video_every_frame(void **s)
{
    (void)s;
    if (system("command -v colmap > /dev/null") != 0) jm_test_skip("colmap is not installed");
    if (system("command -v ffmpeg > /dev/null") != 0) jm_test_skip("ffmpeg is not installed");
    jm_test_tmpdir(tmp, sizeof tmp);
    char cap[512], ws[600], v[600], cmd[4096], p[1200];
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    snprintf(v, sizeof v, "%s/walk.mp4", tmp);
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = FRAMES;
    if (jm_synth_render(&o, cap)) fail_msg("%s", jm_last_error());
    /* stored turned 90 degrees counter-clockwise with a tag to turn it back; timestamps in ms */
    snprintf(cmd, sizeof cmd,
             "ffmpeg -loglevel error -y -framerate 1000 -i %s/images/frame_%%04d.png -vf \"transpose=2,"
             "setpts='if(lt(N,60),N*33,1980+(N-60)*42)'\" -fps_mode passthrough -video_track_timescale 1000 "
             "-c:v libx264 -crf 12 -bf 2 -pix_fmt yuv420p %s.turned.mp4 && ffmpeg -loglevel error -y -i %s.turned.mp4 -c copy "
             "-metadata:s:v:0 rotate=90 %s",
             cap, v, v, v);
    assert_int_equal(system(cmd), 0);
    char args[2048];
    snprintf(args, sizeof args, "run %s -o %s --set frames.target_count=30 -q", v, ws);
    int rc = jm_test_jolimas(tmp, NULL, args, err, sizeof err);
    if (rc) fail_msg("jolimas %s: exit %d: %s", args, rc, err);

    /* frames: every one, upright, with the stream's times; about one keyframe in four */
    snprintf(p, sizeof p, "%s/frames.json", ws);
    json_t *fj = json_load_file(p, 0, NULL), *fr = json_object_get(fj, "frames");
    assert_non_null(fj);
    assert_int_equal(json_array_size(fr), FRAMES);
    assert_string_equal(json_string_value(json_object_get(fj, "times")), "stream");
    int keys = 0;
    for (int i = 0; i < FRAMES; i++) {
        const json_t *f = json_array_get(fr, (size_t)i);
        assert_int_equal((int)json_integer_value(json_object_get(f, "source_index")), i);
        assert_near(json_real_value(json_object_get(f, "time")), vfr_time(i), 1e-9);
        keys += json_is_true(json_object_get(f, "key"));
    }
    print_message("%d frames, %d keyframes\n", FRAMES, keys);
    assert_true(keys >= 20 && keys <= 32);

    /* the model holds every frame, and COLMAP reads it back the same */
    jm_colmap_model m, mt;
    snprintf(p, sizeof p, "%s/sparse", ws);
    assert_int_equal(jm_colmap_read(p, &m), 0);
    assert_int_equal(m.nimages, FRAMES);
    snprintf(p, sizeof p, "%s/txt", tmp);
    jm_mkdir_p(p);
    snprintf(cmd, sizeof cmd, "colmap model_converter --input_path %s/sparse --output_path %s --output_type TXT > /dev/null 2>&1", ws, p);
    assert_int_equal(system(cmd), 0);
    assert_int_equal(jm_colmap_read(p, &mt), 0);
    assert_int_equal(mt.nimages, FRAMES);
    size_t obs = 0, tracks = 0;
    for (size_t i = 0; i < m.nimages; i++)
        for (size_t k = 0; k < m.images[i].npoints2d; k++) obs += m.images[i].points2d[k].point3d_id >= 0;
    for (size_t i = 0; i < mt.npoints; i++) tracks += mt.points[i].track_len;
    assert_true(obs == tracks); /* every observation of a localised frame is in its point's track */
    jm_colmap_free(&mt);
    jm_colmap_free(&m);

    /* poses and masks of the other frames against the keyframes' */
    json_t *r = jm_test_eval(tmp, ws, cap);
    double kc = jm_json_num(r, "poses.keyframes.centre_error_median_m"), oc = jm_json_num(r, "poses.others.centre_error_median_m");
    double kr = jm_json_num(r, "poses.keyframes.rotation_error_median_deg"), orr = jm_json_num(r, "poses.others.rotation_error_median_deg");
    double ki = jm_json_num(r, "predict_keyframes.iou_median"), oi = jm_json_num(r, "predict_others.iou_median");
    print_message("keyframes: centre error median %.2f mm, rotation %.3f deg, predicted IoU %.3f; the %d others: %.2f mm (max %.2f), %.3f deg "
                  "(max %.3f), IoU %.3f\n",
                  1000 * kc, kr, ki, (int)jm_json_num(r, "poses.others.registered"), 1000 * oc,
                  1000 * jm_json_num(r, "poses.others.centre_error_max_m"), orr, jm_json_num(r, "poses.others.rotation_error_max_deg"), oi);
    assert_int_equal((int)jm_json_num(r, "poses.registered"), FRAMES);
    assert_true(oc <= 2 * kc);
    assert_true(orr <= 2 * kr);
    assert_true(oi >= ki - 0.02);
    /* and on their own: the keyframes' model may not be bad too (README: 0.22 mm, worst 0.89 mm,
     * 0.043 deg, IoU 0.961) */
    assert_true(oc <= 0.6e-3 && jm_json_num(r, "poses.others.centre_error_max_m") <= 2.5e-3);
    assert_true(orr <= 0.1 && jm_json_num(r, "poses.others.rotation_error_max_deg") <= 0.2);
    assert_true(oi >= 0.93);
    assert_int_equal((int)jm_json_num(r, "lights.reconstructed"), 1);
    json_decref(r);

    /* every output layout covers every frame; the EXR says the stream's time; overlays and
     * cleaned frames are the keyframes' only (export.every_frame = false) */
    for (int i = 0; i < FRAMES; i++) {
        const char *name = json_string_value(json_object_get(json_array_get(fr, (size_t)i), "name"));
        const int key = json_is_true(json_object_get(json_array_get(fr, (size_t)i), "key"));
        char stem[256];
        jm_path_stem(stem, sizeof stem, name);
        static const char *const fmt[] = {"%s/masks/%s.png", "%s/masks/light_0/%s.png", "%s/exr/%s.exr", "%s/nerfstudio/masks/%s.png",
                                          "%s/detect/%s.png"};
        for (size_t k = 0; k < sizeof fmt / sizeof *fmt; k++) {
            snprintf(p, sizeof p, fmt[k], ws, stem);
            if (!jm_is_file(p)) fail_msg("%s is missing", p);
        }
        snprintf(p, sizeof p, "%s/colmap_masks/%s.png", ws, name); /* COLMAP's mask: the image's name + .png */
        if (!jm_is_file(p)) fail_msg("%s is missing", p);
        snprintf(p, sizeof p, "%s/overlays/%s.jpg", ws, stem);
        if (jm_is_file(p) != key) fail_msg("%s: %s for a %s", p, key ? "missing" : "written", key ? "keyframe" : "frame that is not a keyframe");
        snprintf(p, sizeof p, "%s/cleaned/%s.png", ws, stem);
        if (jm_is_file(p) != key) fail_msg("%s: %s for a %s", p, key ? "missing" : "written", key ? "keyframe" : "frame that is not a keyframe");
        double t;
        snprintf(p, sizeof p, "%s/exr/%s.exr", ws, stem);
        assert_int_equal(jm_exr_read_attr_num(p, "jolimas/time", JM_EXR_DOUBLE, &t), 0);
        assert_near(t, vfr_time(i), 1e-9);
    }
    check_masks_and_exr(ws);
    check_localise_threads(ws);
    snprintf(p, sizeof p, "%s/nerfstudio/transforms.json", ws);
    json_t *tj = json_load_file(p, 0, NULL);
    assert_non_null(tj);
    assert_int_equal(json_array_size(json_object_get(tj, "frames")), FRAMES);
    json_decref(tj);
    json_decref(fj);
    jm_remove_tree(tmp);
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_video_every_frame)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
