/* Runs the real jolimas executable: exit codes and one-line messages for usage and bad input. */
#include "testutil.h"

#include "pipeline/run/config.h"
#include "pipeline/run/runner.h"
#include "pipeline/stages/stages.h"
#include "pipeline/workspace/guard.h"

#include "io/fs.h"
#include "io/png.h"

#include <jansson.h>
#include <stdlib.h>
#include <sys/wait.h>

static char tmp[256];
static char err[8192];

static int jm_run(const char *args) { return jm_test_jolimas(tmp, NULL, args, err, sizeof err); }

JM_TEST_TMPDIR_FIXTURES(tmp)

static void test_usage_errors(void **s)
{
    (void)s;
    char a[1024];
    assert_int_equal(jm_run("bogus"), 2);
    assert_non_null(strstr(err, "jolimas: error: unknown command 'bogus'\n"));
    snprintf(a, sizeof a, "run %s", tmp);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: run: missing -o WS (see jolimas help run)\n");
    snprintf(a, sizeof a, "run %s -o %s/ws --set detect.nokey=1", tmp, tmp);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: --set detect.nokey=1: unknown key 'detect.nokey'\n");
    snprintf(a, sizeof a, "run %s -o %s/ws --from nostage", tmp, tmp);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: --from nostage: unknown stage\n");
    assert_int_equal(jm_run("help run"), 0);
}

static void test_bad_config_file(void **s)
{
    (void)s;
    char a[1024], ini[512], want[1024];
    snprintf(ini, sizeof ini, "%s/my.ini", tmp);
    jm_test_write(ini, "[frames]\nstride = 2\ntarget = 5\n");
    snprintf(a, sizeof a, "run %s -o %s/ws -c %s", tmp, tmp, ini);
    assert_int_equal(jm_run(a), 2);
    snprintf(want, sizeof want, "jolimas: error: %s:3: unknown key 'frames.target'\n", ini);
    assert_string_equal(err, want);
}

static void test_bad_input_leaves_no_workspace(void **s)
{
    (void)s;
    char a[1024], want[1024], ws[512];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    snprintf(a, sizeof a, "run %s/missing.mp4 -o %s", tmp, ws);
    assert_int_equal(jm_run(a), 3);
    snprintf(want, sizeof want, "jolimas: error: %s/missing.mp4: no such file or folder\n", tmp);
    assert_string_equal(err, want);
    assert_false(jm_is_dir(ws));
    char txt[512];
    snprintf(txt, sizeof txt, "%s/notes.txt", tmp);
    jm_test_write(txt, "x");
    snprintf(a, sizeof a, "run %s -o %s", txt, ws);
    assert_int_equal(jm_run(a), 3);
    snprintf(want, sizeof want,
             "jolimas: error: %s: not a video (.mp4 .mov .avi .mkv .m4v .webm) or an image folder\n", txt);
    assert_string_equal(err, want);
    assert_false(jm_is_dir(ws));
}

/* jolimas predict and eval: usage and bad models, each one exact line, nothing written */
static void test_predict_eval_errors(void **s)
{
    (void)s;
    char a[2048], want[2048], out[512], model[512];
    snprintf(out, sizeof out, "%s/out", tmp);
    snprintf(model, sizeof model, "%s/model", tmp);
    jm_mkdir_p(model);
    snprintf(a, sizeof a, "predict %s -o %s", tmp, out);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: predict: missing --model WS (see jolimas help predict)\n");
    snprintf(a, sizeof a, "predict --model %s %s -o %s", model, tmp, out);
    assert_int_equal(jm_run(a), 3);
    snprintf(want, sizeof want, "jolimas: error: %s: no lights.json: not a finished jolimas workspace\n", model);
    assert_string_equal(err, want);
    snprintf(a, sizeof a, "predict --model %s %s -o %s --colmap %s", model, tmp, out, tmp);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: predict: --colmap is not an option (the model gives the poses)\n");
    snprintf(a, sizeof a, "run %s -o %s --model %s", tmp, out, model);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: run: --model belongs to jolimas predict\n");
    assert_false(jm_is_dir(out));
    /* a workspace made from an imported model has no database to register new images into */
    char p[1024];
    snprintf(p, sizeof p, "%s/lights.json", model);
    jm_test_write(p, "{\"frames\": [], \"lights\": []}");
    snprintf(p, sizeof p, "%s/config.ini", model);
    jm_test_write(p, "[frames]\nstride = 1\n");
    snprintf(a, sizeof a, "predict --model %s %s -o %s", model, model, model);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: predict: -o must not be the model's workspace\n");
    snprintf(a, sizeof a, "eval %s", model);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: eval: expected a workspace and a ground-truth folder\n");
    snprintf(a, sizeof a, "eval %s %s/nogt", model, tmp);
    assert_int_equal(jm_run(a), 3);
    snprintf(want, sizeof want, "jolimas: error: %s/nogt: no such ground-truth folder\n", tmp);
    assert_string_equal(err, want);
    snprintf(a, sizeof a, "eval %s %s", model, tmp);
    assert_int_equal(jm_run(a), 3);
    snprintf(want, sizeof want, "jolimas: error: %s: not a jolimas workspace (no manifest.json)\n", model);
    assert_string_equal(err, want);
    snprintf(p, sizeof p, "%s/manifest.json", model);
    jm_test_write(p, "{\"stages\": {}}");
    assert_int_equal(jm_run(a), 3);
    /* a folder without gt/: the message says what it looked for (issue 39: it named DIR/scene.json) */
    snprintf(want, sizeof want, "jolimas: error: %s: no gt/scene.json (nor scene.json): not a ground-truth folder in the layout of ../shared/dev-data\n", tmp);
    assert_string_equal(err, want);
}

/* The pipeline's own table: run.seed is part of the keys from sfm on (COLMAP's mapper, the plane's
 * and the tracks' RANSAC use it), run.threads of none (outputs do not depend on it). */
static void test_seed_in_keys_threads_not(void **s)
{
    (void)s;
    size_t n = jm_pipeline_stage_count;
    char a[16][17], b[16][17];
    assert_true(n <= 16);
    jm_config c1, c2;
    jm_config_init(&c1);
    jm_config_init(&c2);
    jm_runner_opts o1 = {tmp, &c1, "in", NULL, NULL, 0, 0}, o2 = {tmp, &c2, "in", NULL, NULL, 0, 0};
    assert_int_equal(jm_config_set(&c2, "run.threads=1"), 0);
    jm_runner_keys(jm_pipeline_stages, n, &o1, a);
    jm_runner_keys(jm_pipeline_stages, n, &o2, b);
    for (size_t i = 0; i < n; i++) assert_string_equal(a[i], b[i]);
    assert_int_equal(jm_config_set(&c2, "run.seed=7"), 0);
    jm_runner_keys(jm_pipeline_stages, n, &o2, b);
    assert_string_equal(a[0], b[0]); /* frames */
    for (size_t i = 1; i < n; i++) assert_string_not_equal(a[i], b[i]);
}

/* What a killed write leaves in the workspace root: ours (NAME.tmp.XXXXXX) and OpenEXR's
 * (tmp.PIDNAME) temp files of the root's own outputs go, and nothing else. */
static void test_root_temps(void **s)
{
    (void)s;
    static const char *const files[] = {"tmp.24862plane_diffuse.exr", "plane.json.tmp.a1b2c3", "tmp.77notes.txt", "lights.json.tmp.ab",
                                        "tmp.plane.json", "plane_diffuse.exr"};
    static const int stays[] = {0, 0, 1, 1, 1, 1};
    char p[1024];
    for (int k = 0; k < 6; k++) {
        snprintf(p, sizeof p, "%s/%s", tmp, files[k]);
        jm_test_write(p, "x");
    }
    static const char *const names[] = {"plane_diffuse.exr", "plane.json", "lights.json", NULL};
    jm_guard_remove_root_temps(tmp, names);
    for (int k = 0; k < 6; k++) {
        snprintf(p, sizeof p, "%s/%s", tmp, files[k]);
        if (jm_is_file(p) != stays[k]) fail_msg("%s: %s", files[k], stays[k] ? "removed" : "left");
    }
}

/* jolimas info on a workspace built by hand: the exact text, the same as JSON, and its errors. */
static void test_info(void **s)
{
    (void)s;
    char ws[512], p[1024], a[1024], out[8192], want[4096];
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    static const char *const dirs[] = {"masks", "images", "sparse"};
    for (int k = 0; k < 3; k++) {
        snprintf(p, sizeof p, "%s/%s", ws, dirs[k]);
        jm_mkdir_p(p);
    }
    for (int f = 1; f <= 3; f++) {
        snprintf(p, sizeof p, "%s/masks/frame_%04d.png", ws, f);
        jm_test_write(p, "png");
    }
    snprintf(p, sizeof p, "%s/report.html", ws);
    jm_test_write(p, "<html></html>");
    snprintf(p, sizeof p, "%s/manifest.json", ws);
    jm_test_write(p, "{\"command\": \"run\", \"jolimas\": \"0.1.0\", \"version\": 1, \"stages\": {"
                     "\"frames\": {\"status\": \"done\", \"seconds\": 0.25}, \"sfm\": {\"status\": \"done\", \"seconds\": 41.04},"
                     "\"plane\": {\"status\": \"done\", \"seconds\": 1.5, \"warnings\": [\"x\", \"y\"], \"warnings_total\": 2}, \"detect\": {\"status\": \"failed\", \"seconds\": 0.1,"
                     " \"error\": \"frame 2: unreadable\"}}}");
    snprintf(p, sizeof p, "%s/frames.json", ws);
    jm_test_write(p, "{\"kind\": \"video\", \"source\": \"/data/cap.mp4\", \"frames\": [{\"name\": \"a.png\", \"key\": true}, {\"name\": \"b.png\", \"key\": false}, {\"name\": \"c.png\"}]}");
    snprintf(p, sizeof p, "%s/plane.json", ws);
    jm_test_write(p, "{\"normal\": [0, 0.6, -0.8], \"d\": 1, \"origin\": [0, 0, 0], \"axis_u\": [1, 0, 0], \"axis_v\": [0, 0.8, 0.6],"
                     " \"inliers\": 900, \"points\": 1000, \"homographies\": {\"a.png\": [], \"c.png\": []},"
                     " \"check\": {\"passed\": true, \"agreement_pair_median\": 0.9875, \"focal_px\": 500.04, \"focal_from_homographies_px\": 498.26}}");
    snprintf(p, sizeof p, "%s/lights.json", ws);
    /* a sphere of radius 0.25 at (0.1, -0.25, 1.5): Q* = [r^2 I - c c^T, -c; -c^T, -1] */
    jm_test_write(p, "{\"frames\": [\"a.png\", \"b.png\", \"c.png\"], \"lights\": [{\"id\": 0, \"kind\": \"quadric\", \"center\": [0.1, -0.25, 1.5],"
                     " \"dual_quadric\": [[0.0525, 0.025, -0.15, -0.1], [0.025, 0, 0.375, 0.25], [-0.15, 0.375, -2.1875, -1.5], [-0.1, 0.25, -1.5, -1]],"
                     " \"dual_quadric_linear\": [[0.0525, 0.025, -0.15, -0.1], [0.025, 0, 0.375, 0.25], [-0.15, 0.375, -2.1875, -1.5], [-0.1, 0.25, -1.5, -1]],"
                     " \"state\": [\"on\", \"off\", \"out\"], \"fit_frames\": [\"a.png\"], \"fit_iou\": [0.9]}]}");
    snprintf(a, sizeof a, "%s/jolimas info %s > %s/out.txt 2> %s/err.txt", JM_BINARY_DIR, ws, tmp, tmp);
    assert_int_equal(WEXITSTATUS(system(a)), 0);
    snprintf(p, sizeof p, "%s/out.txt", tmp);
    FILE *f = fopen(p, "r");
    size_t got = fread(out, 1, sizeof out - 1, f);
    out[got] = '\0';
    fclose(f);
    snprintf(want, sizeof want,
             "workspace  %s (jolimas 0.1.0)\n"
             "input      /data/cap.mp4 (video)\n"
             "frames     3 (2 keyframes), 2 registered\n"
             "plane      normal (0.000, 0.600, -0.800), 900 of 1000 points; check passed: 98.8 %% of matches agree, focal 500.0 px (498.3 from the homographies)\n"
             "lights     1\n"
             "  light 0  quadric at (0.100, -0.250, 1.500) (COLMAP frame); on in 1 frames, off in 1, out of view in 1; fitted on 1\n"
             "outputs    masks/ (3), report.html\n"
             "stages     frames    done 0.2 s\n"
             "           sfm       done 41.0 s\n"
             "           plane     done 1.5 s, 2 warning(s)\n"
             "           detect    failed 0.1 s: frame 2: unreadable\n"
             "           tracks    not run\n"
             "           quadrics  not run\n"
             "           predict   not run\n"
             "           export    not run\n",
             ws);
    assert_string_equal(out, want);
    /* --json: the same numbers */
    snprintf(a, sizeof a, "%s/jolimas info --json %s > %s/out.txt", JM_BINARY_DIR, ws, tmp);
    assert_int_equal(WEXITSTATUS(system(a)), 0);
    json_error_t je;
    json_t *j = json_load_file(p, 0, &je);
    assert_non_null(j);
    assert_int_equal(json_integer_value(json_object_get(j, "registered")), 2);
    assert_int_equal(json_integer_value(json_object_get(j, "keyframes")), 2);
    assert_int_equal(json_integer_value(json_object_get(json_object_get(j, "outputs"), "masks")), 3);
    json_t *l = json_array_get(json_object_get(j, "lights"), 0);
    assert_int_equal(json_integer_value(json_object_get(l, "frames_off")), 1);
    assert_string_equal(json_string_value(json_object_get(json_array_get(json_object_get(j, "stages"), 3), "status")), "failed");
    assert_int_equal(json_integer_value(json_object_get(json_array_get(json_object_get(j, "stages"), 2), "warnings")), 2);
    json_decref(j);
    /* errors: not a workspace, a missing one, a bad option */
    snprintf(a, sizeof a, "info %s/masks", ws);
    assert_int_equal(jm_run(a), 3);
    snprintf(want, sizeof want, "jolimas: error: %s/masks: not a jolimas workspace (no manifest.json)\n", ws);
    assert_string_equal(err, want);
    snprintf(a, sizeof a, "info %s/none", tmp);
    assert_int_equal(jm_run(a), 3);
    snprintf(want, sizeof want, "jolimas: error: %s/none: no such workspace\n", tmp);
    assert_string_equal(err, want);
    snprintf(a, sizeof a, "info --bogus %s", ws);
    assert_int_equal(jm_run(a), 2);
    assert_non_null(strstr(err, "jolimas: error: info: bad option (see jolimas help info)\n"));
    /* export refuses a workspace whose stages are not all done, and keys outside [export] */
    snprintf(p, sizeof p, "%s/config.ini", ws);
    jm_test_write(p, "[export]\noverlays = true\n");
    snprintf(a, sizeof a, "export %s --set export.overlays=false", ws);
    assert_int_equal(jm_run(a), 3);
    char root[1024];
    assert_non_null(realpath(ws, root));
    snprintf(want, sizeof want, "jolimas: error: %s: stage detect is failed: finish the workspace with jolimas run first\n", root);
    assert_string_equal(err, want);
    snprintf(a, sizeof a, "export %s --set detect.min_area=50", ws);
    assert_int_equal(jm_run(a), 2);
    assert_string_equal(err, "jolimas: error: export: -c and --set may change only [export] keys here (use jolimas run --from STAGE for the others)\n");
}

/* Runs jolimas with its stdout into out (n bytes); the exit code. */
static int jm_run_out(const char *args, char *out, size_t n)
{
    char cmd[4096], op[600];
    snprintf(op, sizeof op, "%s/stdout.txt", tmp);
    snprintf(cmd, sizeof cmd, "%s/jolimas %s > %s 2> %s/stderr.txt", JM_BINARY_DIR, args, op, tmp);
    int st = system(cmd);
    char *text = NULL;
    out[0] = '\0';
    if (jm_read_file(op, &text, NULL) == 0) snprintf(out, n, "%s", text);
    free(text);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Issue 39.1: -o pointing at a file is a usage error (exit 2), and the file is left as it was. */
static void test_output_is_a_file(void **s)
{
    (void)s;
    char a[1024], want[1024], f[600], *text = NULL;
    snprintf(f, sizeof f, "%s/afile", tmp);
    jm_test_write(f, "mine");
    snprintf(a, sizeof a, "run %s/samples/sample.mp4 -o %s", JM_SOURCE_DIR, f);
    assert_int_equal(jm_run(a), 2);
    snprintf(want, sizeof want, "jolimas: error: %s: exists and is not a folder; give -o a folder\n", f);
    assert_string_equal(err, want);
    assert_int_equal(jm_read_file(f, &text, NULL), 0);
    assert_string_equal(text, "mine");
    free(text);
}

/* Issue 39.4: a run that fails on its input leaves nothing: the folder it made is gone, an empty
 * folder it was given stays empty, and -o inside the input folder leaves the input as it was. */
static void test_failed_run_leaves_nothing(void **s)
{
    (void)s;
    char a[2048], want[1024], in[600], ws[600];
    struct {
        const char *name, *why;
    } cases[] = {{"text.mp4", "cannot open video (corrupt, empty or unsupported codec)"},
                 {"trunc.mp4", "cannot open video (corrupt, empty or unsupported codec)"},
                 {"empty", "no images (png, jpg, tiff) in the folder"},
                 {"two", "2 images; jolimas needs at least 3"}};
    snprintf(in, sizeof in, "%s/text.mp4", tmp);
    jm_test_write(in, "not a video\n");
    char *mp4 = NULL;
    size_t len;
    snprintf(in, sizeof in, "%s/samples/sample.mp4", JM_SOURCE_DIR);
    assert_int_equal(jm_read_file(in, &mp4, &len), 0);
    snprintf(in, sizeof in, "%s/trunc.mp4", tmp);
    assert_int_equal(jm_write_file_atomic(in, mp4, len / 8), 0);
    free(mp4);
    snprintf(in, sizeof in, "%s/empty", tmp);
    assert_int_equal(jm_mkdir_p(in), 0);
    snprintf(in, sizeof in, "%s/two", tmp);
    assert_int_equal(jm_mkdir_p(in), 0);
    for (int k = 0; k < 2; k++) {
        jm_image im;
        assert_int_equal(jm_image_alloc(&im, 32, 24, 3), 0);
        snprintf(in, sizeof in, "%s/two/img_%d.png", tmp, k);
        assert_int_equal(jm_png_write_file(in, &im), 0);
        jm_image_free(&im);
    }
    for (size_t c = 0; c < sizeof cases / sizeof *cases; c++) {
        snprintf(in, sizeof in, "%s/%s", tmp, cases[c].name);
        snprintf(want, sizeof want, "jolimas: error: %s: %s\n", in, cases[c].why);
        /* a new folder: made, then removed */
        snprintf(ws, sizeof ws, "%s/ws", tmp);
        snprintf(a, sizeof a, "run %s -o %s -q", in, ws);
        assert_int_equal(jm_run(a), 3);
        assert_string_equal(err, want);
        if (jm_is_dir(ws)) fail_msg("%s: the failed run left %s", cases[c].name, ws);
        /* an empty folder: left empty */
        assert_int_equal(jm_mkdir_p(ws), 0);
        assert_int_equal(jm_run(a), 3);
        char first[256];
        if (jm_dir_first_entry(ws, NULL, first, sizeof first)) fail_msg("%s: the failed run left %s in the empty %s", cases[c].name, first, ws);
        assert_int_equal(rmdir(ws), 0);
    }
    /* -o inside the input folder: the folder is as it was */
    snprintf(in, sizeof in, "%s/two", tmp);
    char *before = jm_test_tree_state(in);
    snprintf(a, sizeof a, "run %s -o %s/ws -q", in, in);
    assert_int_equal(jm_run(a), 3);
    assert_tree_unchanged(in, before);
    free(before);
}

/* Issue 39.6: help and the detect command's options. */
static void test_help_and_detect_options(void **s)
{
    (void)s;
    char a[2048], out[8192], img[600], want[1024];
    assert_int_equal(jm_run("help foo"), 2);
    assert_non_null(strstr(err, "jolimas: error: help: unknown command 'foo'\n"));
    assert_int_equal(jm_run_out("help detect", out, sizeof out), 0);
    assert_non_null(strstr(out, "  -q, --quiet "));
    assert_non_null(strstr(out, "  -v, --verbose "));
    assert_int_equal(jm_run_out("--version", out, sizeof out), 0);
    assert_string_equal(out, "jolimas 0.1.0\n");
    jm_image im;
    assert_int_equal(jm_image_alloc(&im, 64, 48, 3), 0);
    snprintf(img, sizeof img, "%s/plain.png", tmp);
    assert_int_equal(jm_png_write_file(img, &im), 0);
    jm_image_free(&im);
    snprintf(a, sizeof a, "detect -v %s -o %s/det", img, tmp);
    assert_int_equal(jm_run(a), 0);
    snprintf(a, sizeof a, "detect %s -o %s/det2 --set sfm.overlap=3", img, tmp);
    assert_int_equal(jm_run(a), 2);
    snprintf(want, sizeof want, "jolimas: error: detect: --set sfm.overlap=3: jolimas detect uses only detect.* keys (and frames.max_dim)\n");
    assert_string_equal(err, want);
    snprintf(a, sizeof a, "%s/det2", tmp);
    assert_false(jm_is_dir(a));
}

/* Issue 39: the README's command reference is the binary's help, command by command, and its
 * exit-code table names every code the help names. */
static void test_readme_matches_help(void **s)
{
    (void)s;
    char *readme = NULL, out[16384];
    assert_int_equal(jm_read_file(JM_SOURCE_DIR "/README.md", &readme, NULL), 0);
    static const char *const cmds[] = {"", "run", "predict", "detect", "eval", "info", "export", "batch", "dataset"};
    for (size_t k = 0; k < sizeof cmds / sizeof *cmds; k++) {
        char head[128], args[128];
        snprintf(head, sizeof head, "```\n$ jolimas help%s%s\n", cmds[k][0] ? " " : "", cmds[k]);
        snprintf(args, sizeof args, "help %s", cmds[k]);
        const char *b = strstr(readme, head);
        if (!b) fail_msg("README.md has no block '%s' (bash scripts/readme_help.sh build/jolimas writes them)", head);
        b += strlen(head);
        const char *e = strstr(b, "```\n");
        assert_non_null(e);
        assert_int_equal(jm_run_out(args, out, sizeof out), 0);
        if (strlen(out) != (size_t)(e - b) || strncmp(out, b, (size_t)(e - b)))
            fail_msg("README.md's 'jolimas %s' differs from the binary's; run bash scripts/readme_help.sh build/jolimas:\n%s", args, out);
    }
    /* every exit code of `jolimas help` is a row of the README's table */
    assert_int_equal(jm_run_out("help", out, sizeof out), 0);
    for (const char *p = strstr(out, "Exit codes:"); p && *p; p++) {
        int code, used;
        if (sscanf(p, "%d%n", &code, &used) == 1 && (p == out || p[-1] == ' ' || p[-1] == '\n')) {
            char row[32];
            snprintf(row, sizeof row, "\n| %d | ", code);
            if (!strstr(readme, row)) fail_msg("exit code %d of jolimas help is not in README.md's table", code);
            p += used - 1;
        }
    }
    free(readme);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_seed_in_keys_threads_not, setup, teardown),
        cmocka_unit_test_setup_teardown(test_predict_eval_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_usage_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_info, setup, teardown),
        cmocka_unit_test_setup_teardown(test_root_temps, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_config_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_input_leaves_no_workspace, setup, teardown),
        cmocka_unit_test_setup_teardown(test_output_is_a_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_failed_run_leaves_nothing, setup, teardown),
        cmocka_unit_test_setup_teardown(test_help_and_detect_options, setup, teardown),
        cmocka_unit_test_setup_teardown(test_readme_matches_help, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
