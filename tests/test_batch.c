/* Issue 20: jolimas batch on one machine (--jobs 2) over captures the generator renders (with
 * their ground-truth cameras, so no COLMAP): each capture into ROOT/<name>/, a broken one failing
 * with its message while the others finish, outputs byte-identical to a single jolimas run, a
 * re-run that skips what is done, --status, index.json; then jolimas dataset: its counts, every
 * RLE decoded back to its mask exactly, the instance masks, splits disjoint by capture. The Slurm
 * side runs in test_slurm. */
#include "testutil.h"

#include "core/status.h"
#include "io/cv.h"
#include "io/fs.h"
#include "io/png.h"
#include "io/json.h"
#include "io/rle.h"
#include "synth_scene.h"

#include <sys/stat.h>

static char tmp[256], err[16384];
JM_TEST_TMPDIR_FIXTURES(tmp)

static int jm_run(const char *args) { return jm_test_jolimas(tmp, NULL, args, err, sizeof err); }

/* Three captures (12 frames, 320x240): one light; two lights; one light off in frames 4-7, in a
 * folder with a space; and a broken "video". The list goes to tmp/list.txt. */
static void captures(void)
{
    jm_synth_opts o;
    char p[1024];
    for (int k = 0; k < 3; k++) {
        jm_synth_opts_init(&o);
        o.frames = 12, o.width = 320, o.height = 240, o.focal = 250, o.seed = (unsigned long long)k + 1;
        if (k == 1) o.nlights = 2, o.light[1][0] = 0.45, o.light[1][1] = 0.3, o.light[1][2] = 1.5, o.intensity[1] = 1.8;
        if (k == 2) o.off_from[0] = 4, o.off_to[0] = 7;
        if (k == 2) snprintf(p, sizeof p, "%s/cap three", tmp);
        else snprintf(p, sizeof p, "%s/cap%d", tmp, k + 1);
        if (jm_synth_render(&o, p)) fail_msg("%s", jm_last_error());
    }
    snprintf(p, sizeof p, "%s/broken.mp4", tmp);
    jm_test_write(p, "not a video");
    snprintf(p, sizeof p, "%s/list.txt", tmp);
    jm_test_write(p, "# the captures of test_batch\n"
                     "cap1/images --colmap cap1/gt --name alpha\n"
                     "\n"
                     "cap2/images --colmap cap2/gt   # two lights\n"
                     "'cap three/images' --colmap \"cap three/gt\" --set detect.min_area=30\n"
                     "broken.mp4\n");
}

static json_t *load(const char *fmt, const char *a)
{
    char p[1024];
    json_t *j;
    snprintf(p, sizeof p, fmt, a);
    if (jm_json_load(p, &j)) fail_msg("%s", jm_last_error());
    return j;
}

static const char *str(const json_t *j, const char *path)
{
    const char *v = json_string_value(jm_json_path(j, path));
    return v ? v : "(none)";
}

static void batch_then_checks(void)
{
    char a[4096], want[4096];
    snprintf(a, sizeof a, "batch %s/list.txt -o %s/root --jobs 2", tmp, tmp);
    assert_int_equal(jm_run(a), 8);
    snprintf(want, sizeof want, "jolimas: error: batch: 1 of 4 captures failed (see %s/root/index.html)\n", tmp);
    assert_non_null(strstr(err, want));
    json_t *idx = load("%s/root/index.json", tmp);
    assert_int_equal((int)jm_json_num(idx, "counts.done"), 3);
    assert_int_equal((int)jm_json_num(idx, "counts.failed"), 1);
    static const char *const names[] = {"alpha", "cap2", "cap_three", "broken"};
    for (int k = 0; k < 4; k++) {
        char key[64];
        snprintf(key, sizeof key, "captures.%d.name", k);
        assert_string_equal(str(idx, key), names[k]);
        snprintf(key, sizeof key, "captures.%d.state", k);
        assert_string_equal(str(idx, key), k == 3 ? "failed" : "done");
    }
    assert_int_equal((int)jm_json_num(idx, "captures.3.exit_code"), 3);
    snprintf(want, sizeof want, "%s/broken.mp4: cannot open video (corrupt, empty or unsupported codec)", tmp);
    assert_string_equal(str(idx, "captures.3.error"), want);
    assert_int_equal((int)jm_json_num(idx, "captures.1.frames"), 12);
    assert_int_equal((int)json_array_size(jm_json_path(idx, "captures.1.lights")), 2);
    assert_string_equal(str(idx, "captures.0.report"), "alpha/report.html");
    json_decref(idx);
    /* issue 39: the failed row links its log; a light's number is its agreement over the lit
     * frames, and the report calls the frames the fit left out what they are (fit_frames = all) */
    char p[1024], *html = NULL;
    snprintf(p, sizeof p, "%s/root/index.html", tmp);
    assert_int_equal(jm_read_file(p, &html, NULL), 0);
    assert_non_null(strstr(html, "(<a href=\"logs/broken.log\">log</a>)"));
    assert_non_null(strstr(html, " lit frames)"));
    assert_null(strstr(html, "held-out"));
    free(html);
    snprintf(p, sizeof p, "%s/root/alpha/report.html", tmp);
    assert_int_equal(jm_read_file(p, &html, NULL), 0);
    assert_non_null(strstr(html, "<th>lit, not fitted: median IoU (frames)</th>"));
    assert_null(strstr(html, "held out"));
    free(html);
}

/* The batch, its records and index; a capture's outputs are those of a single run; a re-run
 * runs only the failed capture; --status says so. */
static void test_batch_local(void **s)
{
    (void)s;
    char a[4096], p[1024], want[4096];
    captures();
    batch_then_checks();
    /* the same bytes as jolimas run alone (with its own thread count), time-stamped files aside */
    snprintf(a, sizeof a, "run '%s/cap three/images' --colmap '%s/cap three/gt' --set detect.min_area=30 -o %s/single -q", tmp, tmp, tmp);
    assert_int_equal(jm_run(a), 0);
    snprintf(a, sizeof a, "diff -r -q -x manifest.json -x report.json -x report.html -x config.ini -x logs -x jolimas.lock %s/single %s/root/cap_three >&2",
             tmp, tmp);
    assert_int_equal(system(a), 0);
    /* again: the finished captures are skipped (their stages not re-run), the broken one fails again */
    json_t *m = load("%s/root/alpha/manifest.json", tmp);
    char t0[64];
    snprintf(t0, sizeof t0, "%s", str(m, "stages.frames.started"));
    json_decref(m);
    snprintf(a, sizeof a, "batch %s/list.txt -o %s/root --jobs 2", tmp, tmp);
    assert_int_equal(jm_run(a), 8);
    assert_non_null(strstr(err, "jolimas: batch: alpha: done (up to date)\n"));
    assert_non_null(strstr(err, "jolimas: batch: cap_three: done (up to date)\n"));
    m = load("%s/root/alpha/manifest.json", tmp);
    assert_string_equal(str(m, "stages.frames.started"), t0);
    json_decref(m);
    /* --status: one line per capture and a total */
    snprintf(a, sizeof a, "%s/jolimas batch --status %s/root > %s/status.txt 2>&1", JM_BINARY_DIR, tmp, tmp);
    assert_int_equal(WEXITSTATUS(system(a)), 8); /* a script can tell that a capture failed (issue 39) */
    char *text = NULL;
    snprintf(p, sizeof p, "%s/status.txt", tmp);
    assert_int_equal(jm_read_file(p, &text, NULL), 0);
    snprintf(want, sizeof want,
             "alpha                    done\ncap2                     done\ncap_three                done\n"
             "broken                   failed  exit 3: %s/broken.mp4: cannot open video (corrupt, empty or unsupported codec)\n"
             "4 captures: 3 done, 1 failed, 0 running, 0 pending\n"
             "jolimas: error: batch: 1 of 4 captures failed (their errors above)\n",
             tmp);
    assert_string_equal(text, want);
    free(text);
}

/* A list with text is refused: exit 3, one line naming list:line and the reason, and nothing made. */
static void bad_list(const char *text, int line, const char *reason)
{
    char a[4096], p[1024], root[1024], want[2048];
    snprintf(p, sizeof p, "%s/bad.txt", tmp);
    snprintf(root, sizeof root, "%s/r1", tmp);
    jm_test_write(p, text);
    snprintf(a, sizeof a, "batch %s -o %s", p, root);
    assert_int_equal(jm_run(a), 3);
    snprintf(want, sizeof want, "jolimas: error: %s:%d: %s\n", p, line, reason);
    assert_string_equal(err, want);
    assert_false(jm_is_dir(root));
}

/* Bad lists and folders: one line naming the list's line, and nothing run. */
/* Issue 39.2: what can be checked without running is checked for every capture before the first
 * one starts, and every problem is listed at once: exit 2, nothing made. */
static void test_batch_checked_up_front(void **s)
{
    (void)s;
    char a[4096], p[1024], root[1024], want[8192], good[1024];
    snprintf(good, sizeof good, "%s/good", tmp);
    assert_int_equal(jm_mkdir_p(good), 0);
    for (int k = 0; k < 3; k++) {
        jm_image im;
        assert_int_equal(jm_image_alloc(&im, 32, 24, 3), 0);
        snprintf(p, sizeof p, "%s/img_%d.png", good, k);
        assert_int_equal(jm_png_write_file(p, &im), 0);
        jm_image_free(&im);
    }
    snprintf(p, sizeof p, "%s/sub", tmp);
    assert_int_equal(jm_mkdir_p(p), 0);
    snprintf(p, sizeof p, "%s/sub/list.txt", tmp);
    jm_test_write(p, "../good --name fine\n"
                     "../samples/sampel.mp4 --name typo_one\n"
                     "../good --name bad_key --set detect.min_aera=3\n"
                     "../good --name bad_value --set detect.min_area=-4 --colmap ../nomodel\n");
    snprintf(root, sizeof root, "%s/root_checked", tmp);
    snprintf(a, sizeof a, "batch %s -o %s", p, root);
    assert_int_equal(jm_run(a), 2);
    snprintf(want, sizeof want,
             "jolimas: error: %s:2: typo_one: %s/samples/sampel.mp4: no such file or folder\n"
             "jolimas: error: %s:3: bad_key: --set detect.min_aera=3: unknown key 'detect.min_aera'\n"
             "jolimas: error: %s:4: bad_value: %s/nomodel: --colmap: no such folder\n"
             "jolimas: error: %s:4: bad_value: --set detect.min_area=-4: ",
             p, tmp, p, p, tmp, p);
    if (strncmp(err, want, strlen(want))) fail_msg("got:\n%s\nwant (a prefix):\n%s", err, want);
    snprintf(want, sizeof want, "jolimas: error: %s: 4 problems (above), in 3 of 4 captures; nothing was started\n", p);
    assert_non_null(strstr(err, want));
    assert_false(jm_is_dir(root));
}

static void test_batch_errors(void **s)
{
    (void)s;
    char a[4096], p[1024], want[2048];
    bad_list("a.mp4\nb.mp4 --bogus 1\n", 2, "unknown option --bogus (a capture takes --name, --colmap and --set)");
    bad_list("x/a.mp4\ny/a.mp4\n", 2, "capture name 'a' also on line 1 (give --name)");
    bad_list("a.mp4\nlogs/ --name index.json\n", 2, "'index.json' is taken by the batch's own files (give --name)");
    bad_list("'a.mp4\n", 1, "unterminated ' quote");
    snprintf(p, sizeof p, "%s/bad.txt", tmp);
    /* a folder that holds something else is never written into */
    jm_test_write(p, "a.mp4\n");
    char vid[1024];
    snprintf(vid, sizeof vid, "%s/a.mp4", tmp);
    jm_test_write(vid, "x"); /* the capture's input exists: only the folder is wrong */
    snprintf(a, sizeof a, "batch %s -o %s", p, tmp);
    assert_int_equal(jm_run(a), 2);
    snprintf(want, sizeof want, "jolimas: error: %s: not empty and not a jolimas batch (no batch.json): give a new or empty folder\n", tmp);
    assert_string_equal(err, want);
    snprintf(a, sizeof a, "batch --status %s", tmp);
    assert_int_equal(jm_run(a), 3);
    snprintf(want, sizeof want, "jolimas: error: %s: not a jolimas batch (no batch.json)\n", tmp);
    assert_string_equal(err, want);
    snprintf(a, sizeof a, "batch %s -o %s/r2 --jobs 0", p, tmp);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: batch: --jobs 0: expected 1 to 64\n");
}

/* Light l's predicted mask of a frame of workspace ws, thresholded as the dataset does (> 127). */
static int light_mask(const char *ws, int l, const char *stem, jm_image *m)
{
    char p[2048];
    snprintf(p, sizeof p, "%s/masks/light_%d/%s.png", ws, l, stem);
    if (jm_image_read(p, 1, 0, m)) fail_msg("%s", jm_last_error());
    size_t set = 0;
    for (size_t q = 0; q < (size_t)m->width * m->height; q++) set += m->data[q] > 127;
    return set > 0;
}

static int same_bytes(const char *a, const char *b)
{
    char *x = NULL, *y = NULL;
    size_t nx = 0, ny = 0;
    int same = !jm_read_file(a, &x, &nx) && !jm_read_file(b, &y, &ny) && nx == ny && !memcmp(x, y, nx);
    free(x), free(y);
    return same;
}

/* Every annotation of one frame against its workspace's masks; returns how many lights are lit there. */
static int check_frame(const json_t *ds, long image_id, const char *ws, const json_t *frame, const char *dsdir, const char *cap)
{
    const char *name = json_string_value(json_object_get(frame, "name"));
    char stem[256], p[2048];
    snprintf(stem, sizeof stem, "%.*s", (int)(strrchr(name, '.') - name), name);
    jm_image inst, m[4];
    snprintf(p, sizeof p, "%s/instances/%s/%s.png", dsdir, cap, stem);
    if (jm_image_read(p, 1, 0, &inst)) fail_msg("%s", jm_last_error());
    const json_t *st = json_object_get(frame, "states");
    int nl = (int)json_array_size(st), lit = 0;
    for (int l = 0; l < nl; l++) {
        int on = !strcmp(json_string_value(json_array_get(st, (size_t)l)), "on");
        int set = light_mask(ws, l, stem, &m[l]);
        const json_t *ann = NULL, *v;
        size_t k;
        json_array_foreach(json_object_get(ds, "annotations"), k, v) if (json_integer_value(json_object_get(v, "image_id")) == image_id &&
                                                                       json_integer_value(json_object_get(v, "light_id")) == l) ann = v;
        assert_int_equal(ann != NULL, on && set); /* one annotation per lit light */
        if (!ann) continue;
        lit++;
        unsigned char *dec = malloc((size_t)inst.width * inst.height);
        assert_int_equal(jm_rle_decode(json_string_value(jm_json_path(ann, "segmentation.counts")), inst.width, inst.height, dec), 0);
        size_t area = 0;
        for (size_t q = 0; q < (size_t)inst.width * inst.height; q++) {
            assert_int_equal(dec[q], m[l].data[q] > 127 ? 255 : 0);
            area += dec[q] != 0;
        }
        free(dec);
        assert_int_equal((size_t)jm_json_num(ann, "area"), area);
        assert_int_equal(json_is_true(json_object_get(ann, "detected")), !json_is_true(json_array_get(json_object_get(frame, "predicted_only"), (size_t)l)));
    }
    /* the instance mask: light id + 1 where that light's mask is set and no lower one's */
    for (size_t q = 0; q < (size_t)inst.width * inst.height; q++) {
        int want = 0;
        for (int l = nl - 1; l >= 0; l--)
            if (!strcmp(json_string_value(json_array_get(st, (size_t)l)), "on") && m[l].data[q] > 127) want = l + 1;
        assert_int_equal(inst.data[q], want);
    }
    for (int l = 0; l < nl; l++) jm_image_free(&m[l]);
    jm_image_free(&inst);
    return lit;
}

static void test_dataset(void **s)
{
    (void)s;
    char a[4096], p[2048], q[2048], ds[1024], want[1024];
    captures();
    batch_then_checks();
    snprintf(ds, sizeof ds, "%s/ds", tmp);
    snprintf(a, sizeof a, "dataset %s/root -o %s", tmp, ds);
    assert_int_equal(jm_run(a), 0);
    assert_non_null(strstr(err, "jolimas: warning: dataset: broken: failed, left out\n"));
    json_t *d = load("%s/annotations.json", ds);
    json_t *images = json_object_get(d, "images");
    assert_int_equal(json_array_size(images), 36);
    assert_string_equal(str(d, "categories.0.name"), "specular_highlight");
    static const char *const caps[] = {"alpha", "cap2", "cap_three"};
    size_t lit = 0, k;
    json_t *im;
    json_array_foreach(images, k, im) {
        const char *cap = json_string_value(json_object_get(im, "capture")), *frame = json_string_value(json_object_get(im, "frame"));
        char ws[1024];
        snprintf(ws, sizeof ws, "%s/root/%s", tmp, cap);
        json_t *rep = load("%s/report.json", ws);
        const json_t *fr = NULL, *v;
        size_t j;
        json_array_foreach(json_object_get(rep, "frames"), j, v) if (!strcmp(json_string_value(json_object_get(v, "name")), frame)) fr = v;
        assert_non_null(fr);
        lit += (size_t)check_frame(d, (long)json_integer_value(json_object_get(im, "id")), ws, fr, ds, cap);
        /* the image and the union mask: the workspace's bytes */
        snprintf(p, sizeof p, "%s/%s", ds, json_string_value(json_object_get(im, "file_name")));
        snprintf(q, sizeof q, "%s/images/%s", ws, frame);
        assert_true(same_bytes(p, q));
        if (!strcmp(cap, "cap_three")) { /* light 0 off in frames 4-7: nothing annotated there */
            int f = atoi(frame + 6);
            if (f >= 4 && f <= 7) assert_string_equal(json_string_value(jm_json_path(fr, "states.0")), "off");
        }
        json_decref(rep);
    }
    assert_int_equal(json_array_size(json_object_get(d, "annotations")), lit);
    print_message("dataset: 36 images, %zu annotations, every RLE decoded to its mask\n", lit);
    /* splits: whole captures, each in one, together all of them and every image and annotation once */
    size_t nim = 0, nan = 0;
    int seen[3] = {0};
    static const char *const splits[] = {"train", "val", "test"};
    for (int sp = 0; sp < 3; sp++) {
        snprintf(p, sizeof p, "%s/splits/%s.json", ds, splits[sp]);
        json_t *sj = load("%s", p);
        nim += json_array_size(json_object_get(sj, "images")), nan += json_array_size(json_object_get(sj, "annotations"));
        char *txt = NULL;
        snprintf(p, sizeof p, "%s/splits/%s.txt", ds, splits[sp]);
        assert_int_equal(jm_read_file(p, &txt, NULL), 0);
        for (int c = 0; c < 3; c++) {
            char line[64];
            snprintf(line, sizeof line, "%s\n", caps[c]);
            int in = strstr(txt, line) != NULL;
            seen[c] += in;
            json_array_foreach(json_object_get(sj, "images"), k, im) if (!strcmp(json_string_value(json_object_get(im, "capture")), caps[c])) assert_true(in);
        }
        free(txt);
        json_decref(sj);
    }
    for (int c = 0; c < 3; c++) assert_int_equal(seen[c], 1);
    assert_int_equal(nim, 36);
    assert_int_equal(nan, lit);
    char *card = NULL;
    snprintf(p, sizeof p, "%s/README.md", ds);
    assert_int_equal(jm_read_file(p, &card, NULL), 0);
    snprintf(want, sizeof want, "3 capture(s), 36 images, %zu annotations.", lit);
    assert_non_null(strstr(card, want));
    free(card);
    json_decref(d);
    /* never into a folder that holds something */
    assert_int_equal(jm_run(a), 2);
    snprintf(want, sizeof want, "jolimas: error: %s: exists and is not empty: give a new or empty folder\n", ds);
    assert_string_equal(err, want);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_batch_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_batch_checked_up_front, setup, teardown),
        cmocka_unit_test_setup_teardown(test_batch_local, setup, teardown),
        cmocka_unit_test_setup_teardown(test_dataset, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
