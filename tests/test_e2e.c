/* End to end on captures the tests render themselves: the real jolimas executable, its outputs
 * read back and checked against the generator's ground truth. */
#include "testeval.h"

#include "io/cv.h"
#include "io/exr.h"
#include "io/fs.h"
#include "io/json.h"
#include "core/numeric.h"
#include "core/status.h"
#include "sfm/camera.h"
#include "sfm/colmap_model.h"
#include "specular/conic.h"
#include "synth_scene.h"

#include <sys/wait.h>
#include <unistd.h>

static char tmp[256];

static int run(const char *args)
{
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s/jolimas %s -q > %s/log.txt 2>&1", JM_BINARY_DIR, args, tmp);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Renders the capture o into tmp/cap and runs "jolimas run" on it into tmp/ws; gt != 0 imports
 * the ground-truth cameras instead of running COLMAP. Returns the exit code. */
static char cap[512], ws[512];
static int render_and_run(const jm_synth_opts *o, int gt, const char *extra)
{
    char args[2048];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    if (jm_synth_render(o, cap)) fail_msg("%s", jm_last_error());
    if (gt) snprintf(args, sizeof args, "run %s/images --colmap %s/gt -o %s %s", cap, cap, ws, extra);
    else snprintf(args, sizeof args, "run %s/images -o %s %s", cap, ws, extra);
    return run(args);
}

static void read_mask(const char *path, jm_image *m)
{
    if (jm_image_read(path, 1, 0, m)) fail_msg("%s", jm_last_error());
}

static double mask_iou(const jm_image *a, const jm_image *b)
{
    return jm_mask_iou(a->data, b->data, (size_t)a->width * a->height, NULL);
}

/* dir/lights.json; the caller frees it. */
static json_t *load_lights(const char *dir)
{
    char p[1024];
    json_t *j;
    snprintf(p, sizeof p, "%s/lights.json", dir);
    if (jm_json_load(p, &j)) fail_msg("%s", jm_last_error());
    return j;
}

/* Light k's centre into c; returns how many frames it was fitted on. */
static size_t light_centre(json_t *lj, int k, double c[3])
{
    json_t *l = json_array_get(json_object_get(lj, "lights"), (size_t)k);
    if (jm_json_get_darray(json_object_get(l, "center"), c, 3)) fail_msg("lights.json: light %d has no centre", k);
    return json_array_size(json_object_get(l, "fit_frames"));
}

static double dist3(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

/* exrheader's text for path into hdr (n bytes); fails the test when it does not run. */
static void exr_header(const char *path, char *hdr, size_t n)
{
    char cmd[1200];
    snprintf(cmd, sizeof cmd, "exrheader %s 2>&1", path);
    FILE *ph = popen(cmd, "r");
    assert_non_null(ph);
    size_t nh = fread(hdr, 1, n - 1, ph);
    hdr[nh] = '\0';
    assert_int_equal(pclose(ph), 0);
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Issue 19: report.html opens offline as one file: every src and href is a data: URI, an anchor
 * of the page, or a file of the workspace; no network URL anywhere. Returns the page (the caller
 * frees it); *files gets how many workspace files it references. */
static char *check_report_links(const char *w, int *files)
{
    char p[2048], *html;
    snprintf(p, sizeof p, "%s/report.html", w);
    assert_int_equal(jm_read_file(p, &html, NULL), 0);
    static const char *const net[] = {"http:", "https:", "ftp:", "=\"//", "url(", "@import"};
    for (int k = 0; k < 6; k++)
        if (strstr(html, net[k])) fail_msg("report.html holds a network reference (%s)", net[k]);
    *files = 0;
    static const char *const attrs[] = {" src=\"", " href=\""};
    for (int a = 0; a < 2; a++)
        for (const char *q = strstr(html, attrs[a]); q; q = strstr(q + 1, attrs[a])) {
            const char *v = q + strlen(attrs[a]), *e = strchr(v, '"');
            assert_non_null(e);
            char val[1024], want[1100];
            snprintf(val, sizeof val, "%.*s", (int)(e - v), v);
            if (!strncmp(val, "data:image/", 11)) continue;
            if (val[0] == '#') {
                snprintf(want, sizeof want, " id=\"%s\"", val + 1);
                if (!strstr(html, want)) fail_msg("report.html: link %s has no target", val);
                continue;
            }
            snprintf(p, sizeof p, "%s/%s", w, val);
            if (!jm_is_file(p)) fail_msg("report.html references %s, which is not there", val);
            ++*files;
        }
    return html;
}

static int count_of(const char *hay, const char *needle)
{
    int n = 0;
    for (const char *q = strstr(hay, needle); q; q = strstr(q + 1, needle)) n++;
    return n;
}

/* Imported ground-truth cameras: light position, held-out IoU, every layout, EXR read back. */
static void test_synthetic_gt_cameras(void **s)
{
    (void)s;
    char args[2048], p[1024];
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    assert_int_equal(render_and_run(&o, 1, "--set quadrics.fit_frames=1-21"), 0);

    json_t *lj = load_lights(ws), *lights = json_object_get(lj, "lights");
    assert_int_equal(json_array_size(lights), 1);
    double c[3];
    light_centre(lj, 0, c);
    double err = dist3(c, o.light[0]);
    print_message("light centre error %.1f mm\n", 1000 * err);
    assert_true(err < 0.04); /* a Blinn-Phong lobe's quadric is centred 2-3 cm off its point light */
    /* fitted only on frames 1-21 */
    json_t *ff = json_object_get(json_array_get(lights, 0), "fit_frames");
    for (size_t k = 0; k < json_array_size(ff); k++) assert_true(strcmp(json_string_value(json_array_get(ff, k)), "frame_0022.png") < 0);
    json_decref(lj);

    /* held-out frames 22-30: predicted masks against the ground truth */
    double ious[9];
    for (int f = 22; f <= 30; f++) {
        jm_image pm, gm, cm, pl;
        snprintf(p, sizeof p, "%s/masks/frame_%04d.png", ws, f);
        read_mask(p, &pm);
        snprintf(p, sizeof p, "%s/masks/light_0/frame_%04d.png", ws, f);
        read_mask(p, &pl);
        snprintf(p, sizeof p, "%s/gt/mask_L0_%04d.png", cap, f);
        read_mask(p, &gm);
        ious[f - 22] = mask_iou(&pm, &gm);
        /* COLMAP masks are the inverse, named <image name>.png */
        snprintf(p, sizeof p, "%s/colmap_masks/frame_%04d.png.png", ws, f);
        read_mask(p, &cm);
        for (size_t q = 0; q < (size_t)pm.width * pm.height; q++) {
            assert_true(pm.data[q] == 0 || pm.data[q] == 255);
            assert_int_equal(cm.data[q], 255 - pm.data[q]);
            assert_int_equal(pl.data[q], pm.data[q]); /* one light: union = that light */
        }
        jm_image_free(&pm), jm_image_free(&gm), jm_image_free(&cm), jm_image_free(&pl);
    }
    qsort(ious, 9, sizeof *ious, cmp);
    print_message("held-out IoU median %.3f, worst %.3f\n", ious[4], ious[0]);
    assert_true(ious[4] > 0.9);

    /* EXR: the mattes (issue 38: no copy of the frame unless export.exr_plate), and this frame's
     * light data only */
    jm_exr_image ex;
    char ep[1024];
    snprintf(ep, sizeof ep, "%s/exr/frame_0025.exr", ws);
    assert_int_equal(jm_exr_read(ep, 0, &ex), 0);
    const char *names[3] = {"detect.Y", "light_0.Y", "spec.Y"};
    assert_int_equal(ex.nchannels, 3);
    const int EW = ex.width, EH = ex.height;
    for (int k = 0; k < 3; k++) assert_string_equal(ex.names[k], names[k]);
    jm_image lm, dm, img;
    snprintf(p, sizeof p, "%s/masks/light_0/frame_0025.png", ws);
    read_mask(p, &lm);
    snprintf(p, sizeof p, "%s/detect/frame_0025.png", ws);
    read_mask(p, &dm);
    const float *L0 = jm_exr_channel(&ex, "light_0.Y"), *D = jm_exr_channel(&ex, "detect.Y"), *S = jm_exr_channel(&ex, "spec.Y");
    for (size_t q = 0; q < (size_t)lm.width * lm.height; q++) {
        assert_true(L0[q] == (lm.data[q] ? 1.0f : 0.0f));
        assert_true(D[q] == (dm.data[q] ? 1.0f : 0.0f));
        if (lm.data[q]) assert_true(S[q] == 1.0f);
        assert_true(S[q] >= 0 && S[q] <= 1);
    }
    jm_exr_free(&ex);
    /* the mattes stored RLE in the data window of their non-zero pixels, the display window the frame */
    static char hdr[65536];
    char whole[128], disp[128];
    exr_header(ep, hdr, sizeof hdr);
    snprintf(whole, sizeof whole, "dataWindow (type box2i): (0 0) - (%d %d)", EW - 1, EH - 1);
    snprintf(disp, sizeof disp, "displayWindow (type box2i): (0 0) - (%d %d)", EW - 1, EH - 1);
    if (strstr(hdr, whole) || !strstr(hdr, disp) || !strstr(hdr, "compression (type compression): run-length encoding"))
        fail_msg("exrheader: the mattes' data window is the whole frame, the display window is not, or not RLE: %s", hdr);
    char *ljs;
    json_error_t jerr;
    assert_int_equal(jm_exr_read_attr_string(ep, "jolimas/lights", &ljs), 0);
    json_t *fl = json_loads(ljs, 0, &jerr), *lj0 = load_lights(ws);
    assert_non_null(fl);
    assert_string_equal(json_string_value(json_object_get(fl, "frame")), "frame_0025.png");
    const json_t *l0 = json_array_get(json_object_get(fl, "lights"), 0);
    assert_string_equal(json_string_value(json_object_get(l0, "state")),
                        json_string_value(json_array_get(json_object_get(json_array_get(json_object_get(lj0, "lights"), 0), "state"), 24)));
    assert_int_equal(json_array_size(json_object_get(l0, "ellipse")), 5);
    assert_null(strstr(ljs, "frame_0024.png")); /* nothing of other frames: the header does not grow with the video */
    print_message("frame 25's light data in its EXR header: %zu bytes\n", strlen(ljs));
    json_decref(fl), json_decref(lj0), free(ljs);

    /* with the plate: the frame itself, linearised, within HALF precision */
    snprintf(args, sizeof args, "run %s/images --colmap %s/gt -o %s --from export --set quadrics.fit_frames=1-21 --set export.exr_plate=true", cap,
             cap, ws);
    assert_int_equal(run(args), 0);
    assert_int_equal(jm_exr_read(ep, 0, &ex), 0);
    assert_int_equal(ex.nchannels, 6);
    snprintf(p, sizeof p, "%s/images/frame_0025.png", cap);
    assert_int_equal(jm_image_read(p, 3, 0, &img), 0);
    const float *Rp = jm_exr_channel(&ex, "R"), *Bp = jm_exr_channel(&ex, "B");
    assert_non_null(Rp), assert_non_null(Bp);
    for (size_t q = 0; q < (size_t)lm.width * lm.height; q++)
        for (int c = 0; c < 3; c += 2) {
            double v = img.data[3 * q + (size_t)c] / 255.0, lin = v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4);
            assert_true(fabs((c ? Rp : Bp)[q] - lin) <= 1e-3 * fmax(1, lin)); /* HALF precision */
        }
    jm_image_free(&lm), jm_image_free(&dm), jm_image_free(&img);
    jm_exr_free(&ex);
    /* OpenEXR's own exrheader reads it, with our channels and attributes */
    exr_header(ep, hdr, sizeof hdr);
    static const char *const want[] = {"compression (type compression): piz", "light_0.Y, 16-bit floating-point", "worldToCamera (type m44f)",
                                       "jolimas/lights (type string)", "jolimas/K (type m33d)", "jolimas/sourceFrame (type int): 24"};
    for (int k = 0; k < 6; k++)
        if (!strstr(hdr, want[k])) fail_msg("exrheader output lacks '%s'", want[k]);
    double M[16], Rw[9], t[3];
    jm_synth_pose(&o, 24, Rw, t);
    snprintf(p, sizeof p, "%s/exr/frame_0025.exr", ws);
    assert_int_equal(jm_exr_read_attr_num(p, "jolimas/camFromWorld", JM_EXR_M44D, M), 0);
    for (int r = 0; r < 3; r++) {
        for (int k = 0; k < 3; k++) assert_near(M[4 * r + k], Rw[3 * r + k], 1e-12);
        assert_near(M[4 * r + 3], t[r], 1e-12);
    }

    /* report.json: per frame, the agreement of the detected and predicted masks; report.html holds its plots */
    json_t *rj;
    snprintf(p, sizeof p, "%s/report.json", ws);
    assert_int_equal(jm_json_load(p, &rj), 0);
    for (int f = 20; f <= 26; f += 3) {
        jm_image pm, dm2;
        snprintf(p, sizeof p, "%s/masks/frame_%04d.png", ws, f);
        read_mask(p, &pm);
        snprintf(p, sizeof p, "%s/detect/frame_%04d.png", ws, f);
        read_mask(p, &dm2);
        char key[64];
        snprintf(key, sizeof key, "frames.%d.detect_predict_iou", f - 1);
        assert_near(jm_json_num(rj, key), mask_iou(&pm, &dm2), 1e-12);
        jm_image_free(&pm), jm_image_free(&dm2);
    }
    assert_int_equal((int)jm_json_num(rj, "lights.0.frames_on"), 30);
    /* per light: the frames fitted and the other lit ones (not fitted), which agree with their
     * detections, and every lit frame; one frame's IoU recomputed from the masks (the light's box
     * grown by half) */
    assert_int_equal(jm_json_num(rj, "lights.0.fit_frames") + jm_json_num(rj, "lights.0.unfitted_frames"), 30);
    assert_int_equal((int)jm_json_num(rj, "lights.0.lit_frames"), 30);
    assert_int_equal((int)jm_json_num(rj, "lights.0.predicted_only_frames"), 0);
    assert_true(jm_json_num(rj, "lights.0.unfitted_iou_median") > 0.8);
    assert_true(jm_json_num(rj, "lights.0.lit_iou_median") > 0.8);
    {
        jm_image lm0, dm0;
        snprintf(p, sizeof p, "%s/masks/light_0/frame_0025.png", ws);
        read_mask(p, &lm0);
        snprintf(p, sizeof p, "%s/detect/frame_0025.png", ws);
        read_mask(p, &dm0);
        int x0 = lm0.width, y0 = lm0.height, x1 = -1, y1 = -1;
        for (int y = 0; y < lm0.height; y++)
            for (int x = 0; x < lm0.width; x++)
                if (lm0.data[(size_t)y * lm0.width + x] > 127) x0 = x < x0 ? x : x0, x1 = x > x1 ? x : x1, y0 = y < y0 ? y : y0, y1 = y;
        int gx = (x1 - x0 + 1) / 2, gy = (y1 - y0 + 1) / 2;
        size_t in = 0, un = 0;
        for (int y = y0 - gy < 0 ? 0 : y0 - gy; y <= y1 + gy && y < lm0.height; y++)
            for (int x = x0 - gx < 0 ? 0 : x0 - gx; x <= x1 + gx && x < lm0.width; x++) {
                int a = lm0.data[(size_t)y * lm0.width + x] > 127, b = dm0.data[(size_t)y * lm0.width + x] != 0;
                in += a && b, un += a || b;
            }
        assert_near(jm_json_num(rj, "frames.24.light_iou.0"), (double)in / (double)un, 1e-12);
        jm_image_free(&lm0), jm_image_free(&dm0);
    }
    assert_true(json_is_number(json_object_get(json_object_get(rj, "stage_seconds"), "export"))); /* rewritten once recorded */
    json_decref(rj);
    int files;
    char *html = check_report_links(ws, &files);
    static const char *const plots[] = {"<div class=\"sheet\" id=\"sheet\">", "<svg id=\"topview\"", "<svg id=\"sideview\"", "<table id=\"lights\">",
                                        "<svg id=\"timeline\"", "<svg id=\"agreement\"", "<table id=\"timings\">", "<p id=\"warnings\">none</p>"};
    for (int k = 0; k < 8; k++)
        if (!strstr(html, plots[k])) fail_msg("report.html lacks %s", plots[k]);
    /* a thumbnail of every frame, each linking its overlay; the export's own time, not "running" */
    assert_int_equal(count_of(html, "src=\"data:image/jpeg;base64,"), 30);
    assert_int_equal(count_of(html, "<a href=\"overlays/"), 30);
    assert_int_equal(files, 30); /* the overlays; everything else is in the page */
    assert_int_equal(count_of(html, "class=\"miss\""), 0);
    assert_non_null(strstr(html, "<tr><td>export</td><td>done</td><td>"));
    assert_null(strstr(html, "running"));
    free(html);

    /* nerfstudio: every frame, a mask path, camera centres from the poses */
    json_t *tj;
    snprintf(p, sizeof p, "%s/nerfstudio/transforms.json", ws);
    assert_int_equal(jm_json_load(p, &tj), 0);
    json_t *fr = json_object_get(tj, "frames");
    assert_int_equal(json_array_size(fr), 30);
    for (size_t k = 0; k < 30; k++) {
        json_t *f = json_array_get(fr, k);
        assert_non_null(json_string_value(json_object_get(f, "mask_path")));
        double row[4], C[3];
        jm_synth_pose(&o, (int)k, Rw, t);
        for (int j = 0; j < 3; j++) C[j] = -(Rw[j] * t[0] + Rw[3 + j] * t[1] + Rw[6 + j] * t[2]);
        for (int r = 0; r < 3; r++) {
            assert_int_equal(jm_json_get_darray(json_array_get(json_object_get(f, "transform_matrix"), (size_t)r), row, 4), 0);
            assert_near(row[3], C[r], 1e-9);
            assert_near(row[0], Rw[r], 1e-12); /* camera x axis, unchanged in the OpenGL convention */
        }
        /* issue 19: every path resolves, as ns-process-data lays them out: images/ (links to the
         * workspace's frames), masks/, and images_2/4/8 and masks_2/4/8 at ceil(size / k), the
         * masks decimated (the nearest pixel, never interpolated) */
        const char *fp = json_string_value(json_object_get(f, "file_path")), *mp = json_string_value(json_object_get(f, "mask_path"));
        jm_image im, mk;
        snprintf(p, sizeof p, "%s/nerfstudio/%s", ws, fp);
        assert_int_equal(jm_image_read(p, 3, 0, &im), 0);
        snprintf(p, sizeof p, "%s/nerfstudio/%s", ws, mp);
        read_mask(p, &mk);
        assert_int_equal(mk.width, im.width);
        for (int d = 2; d <= 8; d *= 2) {
            jm_image di, dm;
            snprintf(p, sizeof p, "%s/nerfstudio/images_%d/%s", ws, d, strrchr(fp, '/') + 1);
            assert_int_equal(jm_image_read(p, 3, 0, &di), 0);
            assert_int_equal(di.width, (im.width + d - 1) / d);
            assert_int_equal(di.height, (im.height + d - 1) / d);
            snprintf(p, sizeof p, "%s/nerfstudio/masks_%d/%s", ws, d, strrchr(mp, '/') + 1);
            read_mask(p, &dm);
            assert_int_equal(dm.width, di.width);
            assert_int_equal(dm.height, di.height);
            for (int y = 0; y < dm.height; y++)
                for (int x = 0; x < dm.width; x++)
                    assert_int_equal(dm.data[(size_t)y * dm.stride + x], mk.data[(size_t)(y * d) * mk.stride + (size_t)(x * d)]);
            jm_image_free(&di), jm_image_free(&dm);
        }
        jm_image_free(&im), jm_image_free(&mk);
    }
    /* sparse_pc.ply: every COLMAP point */
    assert_string_equal(json_string_value(json_object_get(tj, "ply_file_path")), "sparse_pc.ply");
    json_decref(tj);
    jm_colmap_model cm;
    snprintf(p, sizeof p, "%s/sparse", ws);
    assert_int_equal(jm_colmap_read(p, &cm), 0);
    char *ply;
    size_t pn;
    snprintf(p, sizeof p, "%s/nerfstudio/sparse_pc.ply", ws);
    assert_int_equal(jm_read_file(p, &ply, &pn), 0);
    char vline[128];
    snprintf(vline, sizeof vline, "element vertex %zu\n", cm.npoints);
    assert_non_null(strstr(ply, vline));
    const char *end = strstr(ply, "end_header\n");
    assert_non_null(end);
    assert_int_equal(pn - (size_t)(end + 11 - ply), 15 * cm.npoints);
    assert_true(cm.npoints > 0);
    float x0;
    memcpy(&x0, end + 11, 4);
    assert_near(x0, cm.points[0].xyz[0], 1e-5 * fmax(1, fabs(cm.points[0].xyz[0])));
    free(ply);
    jm_colmap_free(&cm);

    /* a re-run is up to date, and a forced re-run gives byte-identical outputs */
    char *a, *b;
    size_t la, lb;
    snprintf(p, sizeof p, "%s/lights.json", ws);
    assert_int_equal(jm_read_file(p, &a, &la), 0);
    snprintf(args, sizeof args, "run %s/images --colmap %s/gt -o %s --set quadrics.fit_frames=1-21 --from detect", cap, cap, ws);
    assert_int_equal(run(args), 0);
    assert_int_equal(jm_read_file(p, &b, &lb), 0);
    assert_int_equal(la, lb);
    assert_memory_equal(a, b, la);
    free(a), free(b);

    /* soft masks: 255 wherever the binary mask is, a falloff around it, the EXR and COLMAP layouts following */
    jm_image bin, soft, keep;
    snprintf(p, sizeof p, "%s/masks/light_0/frame_0025.png", ws);
    read_mask(p, &bin);
    snprintf(args, sizeof args, "run %s/images --colmap %s/gt -o %s --set quadrics.fit_frames=1-21 --set predict.masks=soft", cap, cap, ws);
    assert_int_equal(run(args), 0);
    read_mask(p, &soft);
    snprintf(p, sizeof p, "%s/colmap_masks/frame_0025.png.png", ws);
    read_mask(p, &keep);
    snprintf(p, sizeof p, "%s/exr/frame_0025.exr", ws);
    assert_int_equal(jm_exr_read(p, 0, &ex), 0);
    const float *L0s = jm_exr_channel(&ex, "light_0.Y");
    long partial = 0, nb = 0;
    for (size_t q = 0; q < (size_t)bin.width * bin.height; q++) {
        if (bin.data[q]) assert_int_equal(soft.data[q], 255), nb++;
        partial += soft.data[q] > 0 && soft.data[q] < 255;
        assert_int_equal(keep.data[q], soft.data[q] ? 0 : 255);
        assert_true(fabsf(L0s[q] - soft.data[q] / 255.0f) <= 1e-3f);
    }
    print_message("soft mask: %ld pixels at 255 (the binary mask), %ld in the falloff\n", nb, partial);
    assert_true(nb > 0 && partial > nb / 4);
    jm_image_free(&bin), jm_image_free(&soft), jm_image_free(&keep);
    jm_exr_free(&ex);
    jm_remove_tree(tmp);
}

/* One light of another kind, ground-truth cameras, fit on 1-21: it is found once, near its centre,
 * and its predicted masks match on the frames it was not fitted on. */
static void check_one_light(const jm_synth_opts *o, const char *what, double max_err, double min_iou)
{
    assert_int_equal(render_and_run(o, 1, "--set quadrics.fit_frames=1-21"), 0);
    json_t *r = jm_test_eval(tmp, ws, cap);
    double err = jm_json_num(r, "lights.per_light.0.centre_error_m"), iou = jm_json_num(r, "lights.per_light.0.unfitted.iou_median");
    print_message("%s: centre error %.2f mm, predicted IoU median %.3f on %.0f frames not fitted, %.3f on fitted ones "
                  "(union: detected %.3f, baseline %.3f)\n",
                  what, 1000 * err, iou, jm_json_num(r, "lights.per_light.0.unfitted.frames"), jm_json_num(r, "lights.per_light.0.fit.iou_median"),
                  jm_json_num(r, "detect.iou_median"), jm_json_num(r, "baseline.iou_median"));
    assert_int_equal((int)jm_json_num(r, "lights.reconstructed"), 1);
    assert_true(err < max_err);
    assert_true(iou > min_iou);
    json_decref(r);
    jm_remove_tree(tmp);
}

/* A 0.8 m tube light. */
static void test_tube_light(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.length[0] = 0.8, o.yaw[0] = 0.3, o.intensity[0] = 8, o.shininess = 1500;
    check_one_light(&o, "tube", 0.03, 0.7);
}

/* A sharp 1 m tube (issue 17): its highlight a long streak, which no conic follows. It is
 * reconstructed as a segment (ends 4.5 cm, held-out IoU 0.981 when written), and it is the only
 * light: a bright mark its glow joined in frames 14-19 once came out as a second "light" lying on
 * the plane (1 % of the cameras' height above it). */
static void test_sharp_tube(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.length[0] = 1.0, o.yaw[0] = 0.3, o.intensity[0] = 8, o.ks = 6, o.shininess = 8000;
    assert_int_equal(render_and_run(&o, 1, "--set quadrics.fit_frames=1-21"), 0);
    json_t *r = jm_test_eval(tmp, ws, cap), *lj = load_lights(ws);
    const double err = jm_json_num(r, "lights.per_light.0.centre_error_m"), ends = jm_json_num(r, "lights.per_light.0.ends_error_m");
    const double iou = jm_json_num(r, "lights.per_light.0.unfitted.iou_median");
    const json_t *l = json_array_get(json_object_get(lj, "lights"), (size_t)jm_json_num(r, "lights.per_light.0.light"));
    print_message("sharp tube: a %s, centre error %.1f mm, ends %.1f cm, predicted IoU median %.3f on frames not fitted; %d lights\n",
                  json_string_value(json_object_get(l, "kind")), 1000 * err, 100 * ends, iou, (int)jm_json_num(r, "lights.reconstructed"));
    assert_string_equal(json_string_value(json_object_get(l, "kind")), "segment");
    assert_int_equal((int)jm_json_num(r, "lights.reconstructed"), 1);
    assert_true(err < 0.02);
    assert_true(ends < 0.06);
    assert_true(iou > 0.9);
    json_decref(lj);
    json_decref(r);
    jm_remove_tree(tmp);
}

/* A generator tube (0.9 m, shininess 2000, a 40-degree walk of 30 frames, fitted on 1-21) that the
 * old cascade dropped, and that is now one segment: `what` names it, its held-out IoU median
 * (frames not fitted) must exceed min_iou; with a second true light, that light is one of kind
 * "detected". */
static void check_dropped_tube(jm_synth_opts *o, const char *what, double min_iou)
{
    o->length[0] = 0.9, o->yaw[0] = 0.3, o->shininess = 2000, o->arc_deg = 40;
    assert_int_equal(render_and_run(o, 1, "--set quadrics.fit_frames=1-21"), 0);
    json_t *r = jm_test_eval(tmp, ws, cap), *lj = load_lights(ws);
    assert_int_equal((int)jm_json_num(r, "lights.reconstructed"), 1); /* the old code: 0, every mask empty */
    const double iou = jm_json_num(r, "lights.per_light.0.unfitted.iou_median");
    const json_t *l = json_array_get(json_object_get(lj, "lights"), (size_t)jm_json_num(r, "lights.per_light.0.light"));
    print_message("%s: %s, centre error %.1f cm, predicted IoU median %.3f on frames not fitted (detected %.3f)\n", what,
                  json_string_value(json_object_get(l, "kind")), 100 * jm_json_num(r, "lights.per_light.0.centre_error_m"), iou,
                  jm_json_num(r, "lights.per_light.0.detected.iou_median"));
    assert_string_equal(json_string_value(json_object_get(l, "kind")), "segment");
    assert_true(iou > min_iou);
    if (o->nlights > 1) {
        const json_t *k = jm_json_path(r, "lights.per_light.1.light_kind");
        print_message("%s: the second light is %s\n", what, json_is_string(k) ? json_string_value(k) : "not found");
        assert_true(json_is_string(k) && !strcmp(json_string_value(k), "detected"));
    }
    json_decref(lj);
    json_decref(r);
    jm_remove_tree(tmp);
}

/* Its streak splits in some frames, and the least-squares line of the highlights' axis planes lay
 * 60 degrees off (every end behind the cameras): the segment start failed, the sphere's quadric
 * matched no view after association. The start is now the line that leaves the smallest median
 * axis residual: held-out IoU 0.818 when written (the detector sees 0.53 of the true highlight;
 * issue 37 asks 0.85 on its capture, not met here). A dim bulb is in the scene, detected in
 * frames 20-30 only, too few of the fitted frames for a track: no light, its highlights in no mask;
 * now they are a light of kind "detected" (95-100 % of each of its ellipses inside the bulb's true
 * mask; the union mask's IoU 0.796 -> 0.805). */
static void test_tube_split_streak(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.intensity[0] = 12;
    o.nlights = 2, o.light[1][0] = 0.5, o.light[1][1] = 0.35, o.light[1][2] = 1.5, o.intensity[1] = 1.8;
    check_dropped_tube(&o, "tube, split streak", 0.78);
}

/* The same tube brighter (intensity 20) and alone: the tracks group only 4 of its highlights, and their
 * linear quadric matched 1 view after association (dropped). A quadric that explains fewer than 3
 * views is now started again as a segment from the track's own views: held-out IoU 0.717 when
 * written (predicted union 0.730; detected 0.535). */
static void test_tube_few_views(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.intensity[0] = 20, o.seed = 1;
    check_dropped_tube(&o, "tube, 4 tracked views", 0.68);
}

/* A light's kind chosen by the evidence of its own track (issue 37): each kind fitted without each
 * fifth of the views and scored on them. `kind` must win, its lights.json kind_choice must say so
 * from held-out views, and its predicted IoU median on the frames not fitted must exceed min_iou. */
static void check_kind_of_run(const char *what, const char *kind, double min_iou)
{
    json_t *r = jm_test_eval(tmp, ws, cap), *lj = load_lights(ws);
    assert_int_equal((int)jm_json_num(r, "lights.reconstructed"), 1);
    const double iou = jm_json_num(r, "lights.per_light.0.unfitted.iou_median");
    const json_t *l = json_array_get(json_object_get(lj, "lights"), (size_t)jm_json_num(r, "lights.per_light.0.light"));
    const char *why = json_string_value(json_object_get(l, "kind_choice"));
    print_message("%s: a %s, centre error %.1f mm, predicted IoU median %.3f on frames not fitted; %s\n", what,
                  json_string_value(json_object_get(l, "kind")), 1000 * jm_json_num(r, "lights.per_light.0.centre_error_m"), iou, why ? why : "no kind_choice");
    assert_string_equal(json_string_value(json_object_get(l, "kind")), kind);
    assert_non_null(why);
    assert_true(!strncmp(why, kind, strlen(kind)) && strstr(why, "cross-validation over"));
    assert_true(iou > min_iou);
    json_decref(lj);
    json_decref(r);
}

static void check_kind(const jm_synth_opts *o, const char *what, const char *kind, double min_iou)
{
    assert_int_equal(render_and_run(o, 1, "--set quadrics.fit_frames=1-21"), 0);
    check_kind_of_run(what, kind, min_iou);
    jm_remove_tree(tmp);
}

/* An elongated ellipsoid light (semi-axes 0.25, 0.05, 0.05 m: the paper's own model) gives
 * highlights with an axis ratio of 4.9. The axis-ratio gate (3) then tried a segment, which won on
 * the fit views' RMS by 0.36 px against 0.36: held-out IoU 0.949. Held out, the segment is better
 * in no significant share of the views, so the simpler quadric stays: 0.996 when written. */
static void test_elongated_ellipsoid_is_quadric(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.ellipsoid[0][0] = 0.25, o.ellipsoid[0][1] = 0.05, o.ellipsoid[0][2] = 0.05, o.yaw[0] = 0.4, o.shininess = 1500;
    check_kind(&o, "elongated ellipsoid", "quadric", 0.98);
}

/* A 0.4 m tube (intensity 8, shininess 1500) whose highlights' axis ratio stays under the old gate
 * of 3: it was a quadric, held-out IoU 0.948; held out, the segment predicts 21 of 21 views better
 * (median contour distance 0.44 px against 0.80): a segment, 0.969 when written. */
static void test_short_tube_is_segment(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.length[0] = 0.4, o.yaw[0] = 0.3, o.intensity[0] = 8, o.shininess = 1500;
    check_kind(&o, "0.4 m tube", "segment", 0.96);
}

/* A 0.5 x 0.3 m panel light (issue 37): the mirrored ray within 2 cm of its rectangle is specular,
 * so its highlight is a sharp rounded quadrilateral. One quadric gave it held-out IoU 0.892 when
 * written; held out, the segment beats the quadric in 21 of 21 views and the panel the segment in
 * 21 of 21: a panel, 0.994. Its edge drops about as sharply as a white box's (24.0-25.0 grey
 * levels against detect.max_edge_drop = 24): the detector rejected it in 9 of 30 frames, whose
 * detect/ masks were empty; the views now show those blobs to be a light's highlights (their
 * mirrored rays meet the other frames' highlights' 1.4 m above the plane, within 0.0026 RMS, and the
 * light's point is seen within a tenth of each blob's size of its centroid), so they are kept:
 * every frame's detect/ mask holds the highlight. */
static void test_panel_light(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.length[0] = 0.5, o.breadth[0] = 0.3, o.yaw[0] = 0.3;
    assert_int_equal(render_and_run(&o, 1, "--set quadrics.fit_frames=1-21"), 0);
    int empty = 0;
    for (int f = 1; f <= o.frames; f++) {
        char p[1200];
        jm_image d;
        snprintf(p, sizeof p, "%s/detect/frame_%04d.png", ws, f), read_mask(p, &d);
        size_t on = 0;
        for (size_t q = 0; q < (size_t)d.width * d.height; q++) on += d.data[q] != 0;
        empty += on < 1000;
        jm_image_free(&d);
    }
    print_message("panel: %d of %d frames without its highlight in detect/\n", empty, o.frames);
    assert_int_equal(empty, 0);
    check_kind_of_run("0.5 x 0.3 m panel", "panel", 0.98);
    jm_remove_tree(tmp);
}

/* The same panel among six white boxes standing on the table (`--boxes 6 --white-boxes 1`): their
 * lit tops are as bright and as sharp-edged as the panel's highlight, and a box stands at its edge
 * in some frames. The views tell them apart: the panel's blobs' mirrored rays meet 1.4 m above the
 * plane and its point is seen within a tenth of each blob's size of its centroid; the boxes' faces
 * turn from view to view and meet nothing that tightly. The panel is found in 25 of 30 frames when
 * written (10 of 30 before, the other 5 cut by a box), detected union IoU 0.000 -> 0.992 in the
 * median frame, frames with a false blob 1, as before. With the tracks' ray tolerance alone,
 * blobs of different boxes met as "lights" 0.15-0.22 m above the plane (14 frames with a false
 * blob); without keeping only the part of a split blob the views vouch for, a box merged into the
 * highlight came along (5). */
static void test_panel_among_white_boxes(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.length[0] = 0.5, o.breadth[0] = 0.3, o.yaw[0] = 0.3, o.boxes = 6, o.white_boxes = 1;
    assert_int_equal(render_and_run(&o, 1, "--set quadrics.fit_frames=1-21"), 0);
    json_t *r = jm_test_eval(tmp, ws, cap);
    const double found = jm_json_num(r, "detect.highlights_found"), falsef = jm_json_num(r, "detect.frames_with_false_blob");
    print_message("panel among white boxes: found in %.0f of %.0f frames, %.0f frames with a false blob, detected IoU %.3f\n", found,
                  jm_json_num(r, "detect.highlights_total"), falsef, jm_json_num(r, "detect.iou_median"));
    assert_true(found >= 24);
    assert_true(falsef <= 1);
    assert_true(jm_json_num(r, "detect.iou_median") > 0.95);
    json_decref(r);
    jm_remove_tree(tmp);
}

/* Nothing seen is dropped (issue 37): a light that moves (a pendant swinging 1.5 m along x over
 * the walk, seen through the true cameras). Its mirrored rays meet nowhere, so the tracks find no
 * light: before, every mask was empty with its highlight detected in 30 of 30 frames (union IoU
 * 0.000). Its highlights are now one light of kind "detected": lights.json holds each frame's
 * detection, masks/ (the detections' ellipses) holds the whole true highlight in the median frame
 * and at least 95 % of every frame's detected pixels (99.2 % in the median frame, 95.4 % in the
 * worst when written: the rest is a blob's ragged rim, outside the true highlight), and the union
 * mask's IoU against the truth is close to the detector's (0.942 when written; detected 0.955). */
static void test_moving_light(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.sway[0][0] = 1.5;
    assert_int_equal(render_and_run(&o, 1, ""), 0);
    json_t *r = jm_test_eval(tmp, ws, cap), *lj = load_lights(ws);
    const json_t *ls = json_object_get(lj, "lights"), *l = json_array_get(ls, 0), *dd = json_object_get(l, "detections");
    assert_int_equal(json_array_size(ls), 1);
    assert_string_equal(json_string_value(json_object_get(l, "kind")), "detected");
    assert_null(json_object_get(l, "dual_quadric")); /* it has no place in space */
    int held = 0;
    for (size_t i = 0; i < json_array_size(dd); i++) held += !json_is_null(json_array_get(dd, i));
    const double iou = jm_json_num(r, "predict.iou_median");
    print_message("moving light: %d frames hold a detection, union IoU %.3f (detected %.3f)\n", held, iou, jm_json_num(r, "detect.iou_median"));
    assert_int_equal(json_array_size(dd), o.frames);
    assert_true(held >= 28);
    assert_true(iou > 0.9);
    double share[64];
    assert_true(o.frames <= 64);
    for (int f = 1; f <= o.frames; f++) { /* the share of its detected pixels that each frame's mask holds */
        char p[1200];
        jm_image d, m;
        snprintf(p, sizeof p, "%s/detect/frame_%04d.png", ws, f), read_mask(p, &d);
        snprintf(p, sizeof p, "%s/masks/frame_%04d.png", ws, f), read_mask(p, &m);
        size_t nd = 0, in = 0;
        for (size_t k = 0; k < (size_t)d.width * d.height; k++) nd += d.data[k] > 127, in += d.data[k] > 127 && m.data[k] > 127;
        share[f - 1] = nd ? (double)in / (double)nd : 1;
        jm_image_free(&d), jm_image_free(&m);
    }
    const double med = jm_median(share, (size_t)o.frames), worst = jm_quantile(share, (size_t)o.frames, 0);
    print_message("moving light: masks hold %.1f %% of the detected pixels in the median frame, %.1f %% in the worst; recall %.3f\n", 100 * med,
                  100 * worst, jm_json_num(r, "predict.recall_median"));
    assert_true(med >= 0.99);
    assert_true(worst >= 0.95);
    assert_true(jm_json_num(r, "predict.recall_median") >= 0.99);
    json_decref(lj);
    json_decref(r);
    jm_remove_tree(tmp);
}

/* The model's own light, a true ellipsoid: its held-out masks are exactly its conics. */
static void test_ellipsoid_light(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.ellipsoid[0][0] = 0.08, o.ellipsoid[0][1] = 0.05, o.ellipsoid[0][2] = 0.04, o.yaw[0] = 0.4;
    check_one_light(&o, "ellipsoid", 0.005, 0.9);
}

/* A light switched off for frames 12-17 is OFF exactly there, and its masks are empty. */
static void test_switch_off(void **s)
{
    (void)s;
    char p[1024];
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.off_from[0] = 12, o.off_to[0] = 17;
    o.width = 480, o.height = 360, o.focal = 375;
    assert_int_equal(render_and_run(&o, 1, ""), 0);
    json_t *lj = load_lights(ws), *lights = json_object_get(lj, "lights");
    assert_int_equal(json_array_size(lights), 1);
    json_t *st = json_object_get(json_array_get(lights, 0), "state");
    int right = 0;
    for (int f = 1; f <= 30; f++) {
        const char *v = json_string_value(json_array_get(st, (size_t)f - 1));
        right += !strcmp(v, (f >= 12 && f <= 17) ? "off" : "on");
        if (f >= 12 && f <= 17) {
            jm_image m;
            snprintf(p, sizeof p, "%s/masks/frame_%04d.png", ws, f);
            read_mask(p, &m);
            for (size_t q = 0; q < (size_t)m.width * m.height; q++) assert_int_equal(m.data[q], 0);
            jm_image_free(&m);
        }
    }
    print_message("on/off correct in %d of 30 frames\n", right);
    assert_true(right >= 29);
    json_decref(lj);
    jm_remove_tree(tmp);
}

/* Two lights, the first off in frames 12-17, ground-truth cameras: exactly two lights come out.
 * Bright texture flecks that the second highlight's glow joins are split off as blobs fixed to the
 * plane; they once made two more "lights" (a disc lying on the plane, and one fitted on 3 views). */
/* manifest.json's record of a stage: its hash and start time into h and t. */
static void stage_record(const char *w, const char *stage, char h[32], char t[64])
{
    char p[1024];
    json_t *m;
    snprintf(p, sizeof p, "%s/manifest.json", w);
    if (jm_json_load(p, &m)) fail_msg("%s", jm_last_error());
    json_t *r = json_object_get(json_object_get(m, "stages"), stage);
    snprintf(h, 32, "%s", json_string_value(json_object_get(r, "hash")) ? json_string_value(json_object_get(r, "hash")) : "");
    snprintf(t, 64, "%s", json_string_value(json_object_get(r, "started")) ? json_string_value(json_object_get(r, "started")) : "");
    json_decref(m);
}

/* Issue 19: jolimas export re-runs only the export stage with new export settings; they are kept in
 * config.ini, and a later jolimas run finds every stage up to date. */
static void test_export(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = 12;
    assert_int_equal(render_and_run(&o, 1, ""), 0);
    static const char *const stages[] = {"frames", "sfm", "plane", "detect", "tracks", "quadrics", "predict", "export"};
    char h0[8][32], t0[8][64], h1[8][32], t1[8][64], p[1024], a[2048];
    for (int i = 0; i < 8; i++) stage_record(ws, stages[i], h0[i], t0[i]);
    snprintf(p, sizeof p, "%s/overlays", ws);
    assert_true(jm_is_dir(p));
    sleep(1); /* a re-run stage gets a later start time */
    snprintf(a, sizeof a, "export %s --set export.overlays=false", ws);
    assert_int_equal(run(a), 0);
    assert_false(jm_is_dir(p));
    for (int i = 0; i < 8; i++) {
        stage_record(ws, stages[i], h1[i], t1[i]);
        if (i < 7) assert_string_equal(t1[i], t0[i]); /* not re-run */
    }
    assert_string_not_equal(h1[7], h0[7]);
    assert_string_not_equal(t1[7], t0[7]);
    char *ini = NULL;
    size_t n = 0;
    snprintf(p, sizeof p, "%s/config.ini", ws);
    assert_int_equal(jm_read_file(p, &ini, &n), 0);
    assert_non_null(strstr(ini, "overlays = false"));
    free(ini);
    /* the same configuration through jolimas run: nothing to do */
    snprintf(a, sizeof a, "run %s/images --colmap %s/gt -o %s --set export.overlays=false", cap, cap, ws);
    assert_int_equal(run(a), 0);
    char h2[32], t2[64];
    stage_record(ws, "export", h2, t2);
    assert_string_equal(h2, h1[7]);
    assert_string_equal(t2, t1[7]);
    jm_remove_tree(tmp);
}

/* detections.json's per-frame gain against the diffuse map and the part of it read as exposure. */
static void frame_gains(const char *w, double gain[30], double expo[30])
{
    char p[1024];
    json_t *d;
    snprintf(p, sizeof p, "%s/detections.json", w);
    if (jm_json_load(p, &d)) fail_msg("%s", jm_last_error());
    json_t *fr = json_object_get(d, "frames");
    assert_int_equal(json_array_size(fr), 30);
    for (size_t i = 0; i < 30; i++) {
        gain[i] = json_number_value(json_object_get(json_array_get(fr, i), "map_gain"));
        expo[i] = json_number_value(json_object_get(json_array_get(fr, i), "exposure"));
    }
    json_decref(d);
}

static void test_two_lights(void **s)
{
    (void)s;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.nlights = 2;
    o.light[1][0] = 0.5, o.light[1][1] = 0.35, o.light[1][2] = 1.5, o.intensity[1] = 1.8;
    o.off_from[0] = 12, o.off_to[0] = 17;
    assert_int_equal(render_and_run(&o, 1, ""), 0);
    json_t *r = jm_test_eval(tmp, ws, cap);
    int n = (int)jm_json_num(r, "lights.reconstructed");
    print_message("two lights: %d reconstructed; union predicted IoU %.3f\n", n, jm_json_num(r, "predict.iou_median"));
    assert_int_equal(n, 2);
    for (int l = 0; l < 2; l++) {
        char key[128];
        snprintf(key, sizeof key, "lights.per_light.%d.centre_error_m", l);
        double err = jm_json_num(r, key);
        snprintf(key, sizeof key, "lights.per_light.%d.state_correct", l);
        int st = (int)jm_json_num(r, key);
        print_message("true light %d: centre error %.1f mm, on/off correct in %d of 30 frames\n", l, 1000 * err, st);
        assert_true(err < 0.04);
        assert_true(st >= 29);
    }
    assert_true(jm_json_num(r, "predict.iou_median") > 0.8);
    json_decref(r);
    /* with light 0 off (12-17) the plane darkens unevenly: that gain is not exposure, and light
     * 1's highlight keeps its level */
    double gain[30], expo[30];
    frame_gains(ws, gain, expo);
    for (int f = 0; f < 30; f++) {
        int off = f + 1 >= 12 && f + 1 <= 17;
        assert_true(off ? gain[f] < 0.8 && expo[f] == 1 : fabs(gain[f] - 1) < 0.02 && expo[f] == gain[f]);
    }
    jm_remove_tree(tmp);
}

/* lights.json's state of light k as a string of 1 (on), 0 (off) and . (out), and its evidence. */
static void light_states(json_t *lj, int k, char *out, double *ev, double *threshold)
{
    json_t *l = json_array_get(json_object_get(lj, "lights"), (size_t)k), *st = json_object_get(l, "state");
    json_t *e = json_object_get(l, "evidence");
    for (size_t i = 0; i < json_array_size(st); i++) {
        const char *v = json_string_value(json_array_get(st, i));
        out[i] = !strcmp(v, "on") ? '1' : !strcmp(v, "off") ? '0' : '.';
        ev[i] = json_is_number(json_array_get(e, i)) ? json_number_value(json_array_get(e, i)) : NAN;
    }
    out[json_array_size(st)] = 0;
    *threshold = jm_json_num(l, "evidence_threshold");
}

/* Issue 15: a box on the table hides part of the highlight of an always-on light for several
 * frames (most of it in frame 16). The detector rejects the cut blobs there, and the light used
 * to go OFF for 5-6 frames with empty masks; it stays ON, and its predicted masks cover the
 * highlight's visible part. */
static void test_occluder(void **s)
{
    (void)s;
    char p[1024], states[64];
    double ev[64], thr;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.occluder = 15;
    assert_int_equal(render_and_run(&o, 1, ""), 0);
    json_t *lj = load_lights(ws);
    assert_int_equal(json_array_size(json_object_get(lj, "lights")), 1);
    light_states(lj, 0, states, ev, &thr);
    print_message("occluder: states %s, evidence in frames 14-18: %.2f %.2f %.2f %.2f %.2f (threshold %.2f)\n", states, ev[13], ev[14], ev[15],
                  ev[16], ev[17], thr);
    assert_string_equal(states, "111111111111111111111111111111");
    /* the frames the detector could not use: not fitted */
    json_t *ff = json_object_get(json_array_get(json_object_get(lj, "lights"), 0), "fit_frames");
    int unfitted = 5;
    for (size_t k = 0; k < json_array_size(ff); k++) {
        int f = atoi(json_string_value(json_array_get(ff, k)) + 6);
        unfitted -= f >= 14 && f <= 18;
    }
    print_message("occluder: %d of frames 14-18 without a usable detection\n", unfitted);
    assert_true(unfitted >= 2);
    for (int f = 14; f <= 18; f++) {
        jm_image pm, gm;
        snprintf(p, sizeof p, "%s/masks/light_0/frame_%04d.png", ws, f);
        read_mask(p, &pm);
        snprintf(p, sizeof p, "%s/gt/mask_L0_%04d.png", cap, f);
        read_mask(p, &gm);
        size_t vis = 0, hit = 0;
        for (size_t q = 0; q < (size_t)pm.width * pm.height; q++) vis += gm.data[q] != 0, hit += gm.data[q] && pm.data[q];
        print_message("occluder: frame %d: %zu visible highlight pixels, %.3f of them masked\n", f, vis, (double)hit / (double)vis);
        assert_true(hit >= 0.8 * vis);
        jm_image_free(&pm), jm_image_free(&gm);
    }
    json_decref(lj);
    /* issue 19: the report marks each frame where the light is on but not detected: exactly the
     * frames whose prediction and detections agree below JM_REPORT_MISS_IOU (0.05); a frame whose
     * detect mask holds nothing inside the prediction is one, and its thumbnail is framed */
    json_t *rj;
    snprintf(p, sizeof p, "%s/report.json", ws);
    assert_int_equal(jm_json_load(p, &rj), 0);
    int missed = 0, empty = 0;
    for (int f = 1; f <= 30; f++) {
        char key[64];
        snprintf(key, sizeof key, "frames.%d.light_iou.0", f - 1);
        double v = jm_json_num(rj, key);
        snprintf(key, sizeof key, "frames.%d.predicted_only.0", f - 1);
        int po = json_is_true(jm_json_path(rj, key));
        assert_int_equal(po, v < 0.05);
        missed += po;
        jm_image pm, dm;
        snprintf(p, sizeof p, "%s/masks/light_0/frame_%04d.png", ws, f);
        read_mask(p, &pm);
        snprintf(p, sizeof p, "%s/detect/frame_%04d.png", ws, f);
        read_mask(p, &dm);
        size_t in = 0;
        for (size_t q = 0; q < (size_t)pm.width * pm.height; q++) in += pm.data[q] > 127 && dm.data[q];
        if (!in) assert_true(po), empty++;
        jm_image_free(&pm), jm_image_free(&dm);
    }
    print_message("occluder: %d frames predicted but not detected (%d with no detected pixel in the prediction)\n", missed, empty);
    assert_true(missed >= 1);
    assert_int_equal((int)jm_json_num(rj, "lights.0.predicted_only_frames"), missed);
    json_decref(rj);
    int files;
    char *html = check_report_links(ws, &files);
    assert_int_equal(count_of(html, "<figure class=\"miss\">"), missed);
    assert_int_equal(count_of(html, "0 predicted, not detected</span>"), missed);
    free(html);
    jm_remove_tree(tmp);
}

/* Issue 15: two lights, the first off in frames 12-19, and a flat white sheet lying where its
 * highlight would be in the middle of that range (and near the second light's highlight in some
 * frames). Every state of both lights is right, the evidence of the off frames stays below the
 * light's threshold, and its masks there are empty. */
static void test_white_sheet(void **s)
{
    (void)s;
    char p[1024], states[64];
    double ev[64], thr;
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.nlights = 2;
    o.light[1][0] = 0.5, o.light[1][1] = 0.35, o.light[1][2] = 1.5, o.intensity[1] = 1.8;
    o.off_from[0] = 12, o.off_to[0] = 19;
    o.white_sheet = 1;
    assert_int_equal(render_and_run(&o, 1, ""), 0);
    json_t *r = jm_test_eval(tmp, ws, cap);
    assert_int_equal((int)jm_json_num(r, "lights.reconstructed"), 2);
    for (int l = 0; l < 2; l++) {
        char key[128];
        snprintf(key, sizeof key, "lights.per_light.%d.state_correct", l);
        int st = (int)jm_json_num(r, key);
        print_message("white sheet: true light %d: on/off correct in %d of 30 frames\n", l, st);
        assert_int_equal(st, 30);
    }
    int k = (int)jm_json_num(r, "lights.per_light.0.light");
    json_decref(r);
    json_t *lj = load_lights(ws);
    light_states(lj, k, states, ev, &thr);
    json_decref(lj);
    double worst = -1;
    for (int f = 12; f <= 19; f++) worst = fmax(worst, ev[f - 1]);
    print_message("white sheet: light %d states %s, highest evidence while off %.2f (threshold %.2f)\n", k, states, worst, thr);
    assert_true(worst < thr);
    for (int f = 12; f <= 19; f++) {
        jm_image m;
        snprintf(p, sizeof p, "%s/masks/light_%d/frame_%04d.png", ws, k, f);
        read_mask(p, &m);
        for (size_t q = 0; q < (size_t)m.width * m.height; q++) assert_int_equal(m.data[q], 0);
        jm_image_free(&m);
    }
    jm_remove_tree(tmp);
}

/* Issue 16: auto-exposure drifting from 0.7 to 1.3 along the walk. The plane's diffuse map (the
 * default) absorbs it through each frame's gain, uniform over the plane and so read as exposure:
 * detection and held-out IoU stay within 0.02 of the same capture without drift (each frame's own
 * level, detect.diffuse_map = false, does not: its threshold follows the exposure). The map is in
 * plane_diffuse.exr, with the gains, read back through OpenEXR. */
static double holdout_iou(const char *w, const char *c, double *detected)
{
    json_t *r = jm_test_eval(tmp, w, c);
    double v = jm_json_num(r, "lights.per_light.0.unfitted.iou_median");
    *detected = jm_json_num(r, "detect.iou_median");
    json_decref(r);
    return v;
}

static void test_exposure_drift(void **s)
{
    (void)s;
    char p[1024], keep[512];
    double det[3], hold[3];
    jm_synth_opts o;
    for (int k = 0; k < 2; k++) {
        jm_synth_opts_init(&o);
        o.exposure_drift = k ? 0.3 : 0;
        assert_int_equal(render_and_run(&o, 1, "--set quadrics.fit_frames=1-21"), 0);
        hold[k] = holdout_iou(ws, cap, &det[k]);
        if (k) break;
        jm_remove_tree(tmp);
    }
    /* the map: its channels, and the gains recovering the drift (1.3 / 0.7 from first to last frame) */
    jm_exr_image ex;
    snprintf(p, sizeof p, "%s/plane_diffuse.exr", ws);
    assert_int_equal(jm_exr_read(p, 0, &ex), 0);
    assert_non_null(jm_exr_channel(&ex, "Y"));
    assert_non_null(jm_exr_channel(&ex, "count"));
    assert_non_null(jm_exr_channel(&ex, "spread"));
    const float *cnt = jm_exr_channel(&ex, "count");
    float most = 0;
    for (size_t q = 0; q < (size_t)ex.width * ex.height; q++) most = fmaxf(most, cnt[q]);
    assert_true(most <= 30 && most >= 20);
    /* its preview, the map's size, shown by the report */
    jm_image pv;
    snprintf(p, sizeof p, "%s/plane_diffuse.png", ws);
    read_mask(p, &pv);
    assert_int_equal(pv.width, ex.width);
    assert_int_equal(pv.height, ex.height);
    jm_image_free(&pv);
    jm_exr_free(&ex);
    char *html = NULL;
    size_t hn = 0;
    snprintf(p, sizeof p, "%s/report.html", ws);
    assert_int_equal(jm_read_file(p, &html, &hn), 0);
    assert_non_null(strstr(html, "style=\"max-width:36em;image-rendering:pixelated\" src=\"data:image/png;base64,iVBORw0KGgo")); /* embedded: a PNG's signature */
    free(html);
    snprintf(p, sizeof p, "%s/plane_diffuse.exr", ws);
    char *gs;
    assert_int_equal(jm_exr_read_attr_string(p, "jolimas/gains", &gs), 0);
    json_t *g = json_loads(gs, 0, NULL);
    free(gs);
    assert_non_null(g);
    double ratio = json_number_value(json_object_get(g, "frame_0030.png")) / json_number_value(json_object_get(g, "frame_0001.png"));
    json_decref(g);
    /* every frame's gain was read as its exposure */
    double gain[30], expo[30];
    frame_gains(ws, gain, expo);
    for (int f = 0; f < 30; f++) assert_true(expo[f] == gain[f]);
    /* each frame's own level instead (the default), on the drifting capture */
    snprintf(keep, sizeof keep, "%s", ws);
    snprintf(p, sizeof p, "run %s/images --colmap %s/gt -o %s/ws_own --set quadrics.fit_frames=1-21 --set detect.diffuse_map=false", cap, cap, tmp);
    assert_int_equal(run(p), 0);
    snprintf(p, sizeof p, "%s/ws_own", tmp);
    hold[2] = holdout_iou(p, cap, &det[2]);
    print_message("exposure drift: detected IoU %.3f without drift, %.3f with (%.3f with each frame's own level); held-out %.3f, %.3f (%.3f); "
                  "gain of frame 30 over frame 1 %.3f (true %.3f)\n",
                  det[0], det[1], det[2], hold[0], hold[1], hold[2], ratio, 1.3 / 0.7);
    assert_true(fabs(det[1] - det[0]) <= 0.02);
    assert_true(fabs(hold[1] - hold[0]) <= 0.02);
    assert_true(hold[0] >= 0.9);
    assert_true(hold[2] < hold[1] - 0.1);
    assert_near(ratio, 1.3 / 0.7, 0.03 * 1.3 / 0.7);
    jm_remove_tree(tmp);
}

/* One light found as two tracks (its detections split between them by frame parity, as the two
 * halves of split blobs can be): one light comes out, fitted on all the detections again. */
static void test_duplicate_light(void **s)
{
    (void)s;
    char p[1024], args[2048];
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    assert_int_equal(render_and_run(&o, 1, ""), 0);
    json_t *lj = load_lights(ws), *tj;
    double c0[3];
    size_t nfit = light_centre(lj, 0, c0);
    json_decref(lj);

    snprintf(p, sizeof p, "%s/tracks.json", ws);
    assert_int_equal(jm_json_load(p, &tj), 0);
    json_t *tracks = json_object_get(tj, "lights"), *even = json_deep_copy(json_array_get(tracks, 0)), *odd = json_deep_copy(even);
    json_t *de = json_array(), *dod = json_array(), *all = json_object_get(even, "detections");
    for (size_t k = 0; k < json_array_size(all); k++) {
        json_t *d = json_array_get(all, k);
        json_array_append(json_integer_value(json_array_get(d, 0)) % 2 ? dod : de, d);
    }
    json_object_set_new(even, "detections", de);
    json_object_set_new(odd, "detections", dod);
    json_object_set_new(odd, "id", json_integer(1));
    json_array_clear(tracks);
    json_array_append_new(tracks, even);
    json_array_append_new(tracks, odd);
    assert_int_equal(jm_json_save(tj, p), 0);
    json_decref(tj);

    snprintf(args, sizeof args, "run %s/images --colmap %s/gt -o %s --from quadrics", cap, cap, ws);
    assert_int_equal(run(args), 0);
    char *log;
    snprintf(p, sizeof p, "%s/log.txt", tmp);
    assert_int_equal(jm_read_file(p, &log, NULL), 0);
    assert_non_null(strstr(log, "jolimas: warning: quadrics: track "));
    assert_non_null(strstr(log, " predicts a part of track "));
    free(log);
    lj = load_lights(ws);
    assert_int_equal(json_array_size(json_object_get(lj, "lights")), 1);
    double c1[3];
    size_t nfit1 = light_centre(lj, 0, c1);
    double d = dist3(c1, c0);
    print_message("duplicate dropped: survivor fitted on %zu views (one track: %zu), centre %.2f mm from the one-track fit\n", nfit1, nfit, 1000 * d);
    assert_int_equal(nfit1, nfit);
    assert_true(d < 0.001);
    json_decref(lj);
    jm_remove_tree(tmp);
}

/* No light at all: a success, every mask present and empty, and a warning that says so. */
static void test_no_highlight(void **s)
{
    (void)s;
    char p[1024];
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.nlights = 0, o.frames = 6, o.width = 320, o.height = 240, o.focal = 250;
    assert_int_equal(render_and_run(&o, 1, ""), 0);
    char *log;
    snprintf(p, sizeof p, "%s/log.txt", tmp);
    assert_int_equal(jm_read_file(p, &log, NULL), 0);
    assert_non_null(strstr(log, "jolimas: warning: detect: no highlight detected in any frame; masks will be empty"));
    free(log);
    /* issue 19: the report lists the run's warnings (kept in the manifest even under -q) */
    int files;
    char *html = check_report_links(ws, &files);
    assert_non_null(strstr(html, "<li><b>detect</b>: detect: no highlight detected in any frame; masks will be empty</li>"));
    free(html);
    json_t *rj;
    snprintf(p, sizeof p, "%s/report.json", ws);
    assert_int_equal(jm_json_load(p, &rj), 0);
    assert_string_equal(json_string_value(jm_json_path(rj, "warnings.0.stage")), "detect");
    json_decref(rj);
    for (int f = 1; f <= 6; f++) {
        jm_image m;
        snprintf(p, sizeof p, "%s/masks/frame_%04d.png", ws, f);
        read_mask(p, &m);
        assert_int_equal(m.width, 320);
        for (size_t q = 0; q < (size_t)m.width * m.height; q++) assert_int_equal(m.data[q], 0);
        jm_image_free(&m);
        snprintf(p, sizeof p, "%s/colmap_masks/frame_%04d.png.png", ws, f);
        read_mask(p, &m);
        for (size_t q = 0; q < (size_t)m.width * m.height; q++) assert_int_equal(m.data[q], 255);
        jm_image_free(&m);
    }
    jm_remove_tree(tmp);
}

/* The full pipeline with real COLMAP on a small rendered capture. */
static void test_real_colmap(void **s)
{
    (void)s;
    if (system("command -v colmap > /dev/null") != 0) jm_test_skip("colmap is not installed");
    char p[1024];
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = 20; /* 1-16 for the run, 17-20 held back as new images for jolimas predict */
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    if (jm_synth_render(&o, cap)) fail_msg("%s", jm_last_error());
    char cmd[2048], newdir[1024];
    snprintf(newdir, sizeof newdir, "%s/new", cap);
    jm_mkdir_p(newdir);
    for (int f = 17; f <= 20; f++) {
        char a[1200], b[1200];
        snprintf(a, sizeof a, "%s/images/frame_%04d.png", cap, f);
        snprintf(b, sizeof b, "%s/frame_%04d.png", newdir, f);
        assert_int_equal(rename(a, b), 0);
    }
    snprintf(cmd, sizeof cmd, "run %s/images -o %s", cap, ws);
    assert_int_equal(run(cmd), 0);
    jm_colmap_model m;
    snprintf(p, sizeof p, "%s/sparse", ws);
    assert_int_equal(jm_colmap_read(p, &m), 0);
    assert_int_equal(m.nimages, 16);
    /* our reader + writer reproduce COLMAP's own binary model byte for byte */
    int same = 0;
    for (int k = 0; k < 10 && !same; k++) {
        char cmd[2048];
        snprintf(cmd, sizeof cmd, "cmp -s %s/sparse/images.bin %s/sfm/models/%d/images.bin && cmp -s %s/sparse/points3D.bin %s/sfm/models/%d/points3D.bin"
                 " && cmp -s %s/sparse/cameras.bin %s/sfm/models/%d/cameras.bin", ws, ws, k, ws, ws, k, ws, ws, k);
        same = system(cmd) == 0;
    }
    assert_true(same);
    /* and COLMAP's own text export reads back to the same model */
    char txt[1024];
    snprintf(txt, sizeof txt, "%s/txt", tmp);
    jm_mkdir_p(txt);
    snprintf(cmd, sizeof cmd, "colmap model_converter --input_path %s/sparse --output_path %s --output_type TXT > /dev/null 2>&1", ws, txt);
    assert_int_equal(system(cmd), 0);
    jm_colmap_model mt;
    assert_int_equal(jm_colmap_read(txt, &mt), 0);
    assert_int_equal(mt.nimages, m.nimages);
    assert_int_equal(mt.npoints, m.npoints);
    for (size_t i = 0; i < m.nimages; i++) {
        const jm_colmap_image *a = &m.images[i], *b = jm_colmap_image_by_name(&mt, a->name);
        assert_non_null(b);
        assert_int_equal(a->npoints2d, b->npoints2d);
        for (int k = 0; k < 4; k++) assert_near(a->q[k], b->q[k], 1e-15);
        for (int k = 0; k < 3; k++) assert_near(a->t[k], b->t[k], 1e-14 * fmax(1, fabs(a->t[k])));
    }
    jm_colmap_free(&mt);
    jm_colmap_free(&m);
    /* jolimas eval against the generator's ground truth */
    json_t *r = jm_test_eval(tmp, ws, cap);
    double worst = jm_json_num(r, "poses.centre_error_max_m"), err = jm_json_num(r, "lights.per_light.0.centre_error_m");
    print_message("COLMAP: worst camera centre error %.2f mm, rotation median %.3f deg; light centre error %.1f mm; "
                  "predicted IoU median %.3f (detected %.3f, threshold baseline %.3f)\n",
                  1000 * worst, jm_json_num(r, "poses.rotation_error_median_deg"), 1000 * err, jm_json_num(r, "predict.iou_median"),
                  jm_json_num(r, "detect.iou_median"), jm_json_num(r, "baseline.iou_median"));
    assert_int_equal((int)jm_json_num(r, "poses.registered"), 16);
    assert_int_equal((int)jm_json_num(r, "lights.reconstructed"), 1);
    assert_true(worst < 0.01);
    /* a Blinn-Phong point light is not the model's ellipsoid: its quadric's centre sits ~4 cm
     * off the bulb (1.4 m up) and moves by 1-2 cm with sub-pixel changes of the outlines (pixel
     * sides for every blob instead of a compact blob's hull: 61.8 mm, IoU 0.922); the predicted
     * masks are what a user sees (0.946) */
    assert_true(err < 0.05);
    assert_true(jm_json_num(r, "predict.iou_median") >= 0.93);
    json_decref(r);

    /* the undistorted layout: COLMAP's undistorted images, and our masks drawn in those cameras
     * agree with the original-geometry masks mapped through the cameras */
    snprintf(cmd, sizeof cmd, "run %s/images -o %s --set export.formats=colmap,undistorted", cap, ws);
    assert_int_equal(run(cmd), 0);
    jm_colmap_model md;
    snprintf(p, sizeof p, "%s/dense/sparse", ws);
    assert_int_equal(jm_colmap_read(p, &md), 0);
    snprintf(p, sizeof p, "%s/sparse", ws);
    assert_int_equal(jm_colmap_read(p, &m), 0);
    assert_int_equal(md.nimages, 16);
    long inter = 0, uni = 0;
    double Ko[9];
    jm_camera_K(&m.cameras[0], Ko);
    for (size_t i = 0; i < md.nimages; i++) {
        const jm_camera *u = jm_colmap_camera_by_id(&md, md.images[i].camera_id);
        assert_int_equal(u->model, JM_CAM_PINHOLE);
        jm_image km, ui, om;
        snprintf(p, sizeof p, "%s/dense/masks/%s.png", ws, md.images[i].name);
        read_mask(p, &km);
        snprintf(p, sizeof p, "%s/dense/images/%s", ws, md.images[i].name);
        assert_int_equal(jm_image_read(p, 3, 0, &ui), 0);
        assert_int_equal(km.width, ui.width), assert_int_equal(km.height, ui.height);
        assert_int_equal(km.width, (int)u->width), assert_int_equal(km.height, (int)u->height);
        snprintf(p, sizeof p, "%s/masks/%s", ws, md.images[i].name);
        read_mask(p, &om);
        double Ku[9];
        jm_camera_K(u, Ku);
        for (int y = 0; y < km.height; y++)
            for (int x = 0; x < km.width; x++) {
                double xn = (x + 0.5 - Ku[2]) / Ku[0], yn = (y + 0.5 - Ku[5]) / Ku[4], xd, yd;
                jm_camera_distort_pixel(&m.cameras[0], Ko[0] * xn + Ko[2], Ko[4] * yn + Ko[5], &xd, &yd);
                int a = km.data[(size_t)y * km.stride + x] == 0, ox = (int)floor(xd), oy = (int)floor(yd);
                assert_true(km.data[(size_t)y * km.stride + x] == 0 || km.data[(size_t)y * km.stride + x] == 255);
                int b = ox >= 0 && oy >= 0 && ox < om.width && oy < om.height && om.data[(size_t)oy * om.stride + ox];
                inter += a && b, uni += a || b;
            }
        jm_image_free(&km), jm_image_free(&ui), jm_image_free(&om);
    }
    print_message("undistorted masks: %ld specular pixels in common with the original masks, IoU %.4f\n", inter, (double)inter / uni);
    assert_true(inter > 1000);
    assert_true((double)inter / uni > 0.97);
    jm_colmap_free(&md);
    jm_colmap_free(&m);

    /* jolimas predict: frames 17-20, never seen by the model, registered into it and predicted */
    char out[1024];
    snprintf(out, sizeof out, "%s/out", tmp);
    snprintf(cmd, sizeof cmd, "predict --model %s %s -o %s", ws, newdir, out);
    assert_int_equal(run(cmd), 0);
    r = jm_test_eval(tmp, out, cap);
    double piou = jm_json_num(r, "lights.per_light.0.unfitted.iou_median");
    print_message("predict on 4 new frames: %.0f/4 registered, camera centre error max %.2f mm, light centre error %.1f mm, "
                  "predicted IoU median %.3f, state %.0f/4\n",
                  jm_json_num(r, "poses.registered"), 1000 * jm_json_num(r, "poses.centre_error_max_m"),
                  1000 * jm_json_num(r, "lights.per_light.0.centre_error_m"), piou, jm_json_num(r, "lights.per_light.0.state_correct"));
    assert_int_equal((int)jm_json_num(r, "poses.registered"), 4);
    assert_int_equal((int)jm_json_num(r, "poses.frames"), 4);
    assert_int_equal((int)jm_json_num(r, "lights.reconstructed"), 1);
    assert_int_equal((int)jm_json_num(r, "lights.per_light.0.state_correct"), 4);
    /* the model's light (< 5 cm above, moving by 1-2 cm with the outlines) seen through a
     * similarity fitted to these 4 cameras alone: 48-49 mm with sfm.overlap = 10, 50-52 mm with 5 */
    assert_true(jm_json_num(r, "lights.per_light.0.centre_error_m") < 0.06);
    assert_true(piou > 0.8);
    json_decref(r);
    /* the model's lights, unchanged */
    json_t *a = load_lights(ws), *b = load_lights(out);
    assert_true(json_equal(json_object_get(json_array_get(json_object_get(a, "lights"), 0), "dual_quadric"),
                           json_object_get(json_array_get(json_object_get(b, "lights"), 0), "dual_quadric")));
    assert_int_equal(json_array_size(json_object_get(b, "frames")), 4);
    json_decref(a), json_decref(b);
    jm_remove_tree(tmp);
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_synthetic_gt_cameras),
        cmocka_unit_test(test_switch_off),
        cmocka_unit_test(test_tube_light),
        cmocka_unit_test(test_sharp_tube), cmocka_unit_test(test_tube_split_streak), cmocka_unit_test(test_tube_few_views), cmocka_unit_test(test_elongated_ellipsoid_is_quadric), cmocka_unit_test(test_short_tube_is_segment), cmocka_unit_test(test_panel_light), cmocka_unit_test(test_panel_among_white_boxes), cmocka_unit_test(test_moving_light),
        cmocka_unit_test(test_ellipsoid_light),
        cmocka_unit_test(test_two_lights),
        cmocka_unit_test(test_export),
        cmocka_unit_test(test_occluder),
        cmocka_unit_test(test_white_sheet),
        cmocka_unit_test(test_exposure_drift),
        cmocka_unit_test(test_duplicate_light),
        cmocka_unit_test(test_no_highlight),
        cmocka_unit_test(test_real_colmap),
    };
    if (getenv("JM_TEST_FILTER")) cmocka_set_test_filter(getenv("JM_TEST_FILTER")); /* one case: JM_TEST_FILTER=test_real_colmap */
    return cmocka_run_group_tests(tests, NULL, NULL);
}
