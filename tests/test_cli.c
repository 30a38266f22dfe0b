/* Runs the real jolimas executable: exit codes and one-line messages for usage and bad input. */
#include "testutil.h"

#include "pipeline/config.h"
#include "pipeline/runner.h"
#include "pipeline/stages.h"

#include "io/fs.h"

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
    snprintf(want, sizeof want, "jolimas: error: %s/scene.json: cannot read: no such file\n", tmp);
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
    jm_runner_opts o1 = {tmp, &c1, "in", NULL, NULL, 0, NULL}, o2 = {tmp, &c2, "in", NULL, NULL, 0, NULL};
    assert_int_equal(jm_config_set(&c2, "run.threads=1"), 0);
    jm_runner_keys(jm_pipeline_stages, n, &o1, a);
    jm_runner_keys(jm_pipeline_stages, n, &o2, b);
    for (size_t i = 0; i < n; i++) assert_string_equal(a[i], b[i]);
    assert_int_equal(jm_config_set(&c2, "run.seed=7"), 0);
    jm_runner_keys(jm_pipeline_stages, n, &o2, b);
    assert_string_equal(a[0], b[0]); /* frames */
    for (size_t i = 1; i < n; i++) assert_string_not_equal(a[i], b[i]);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_seed_in_keys_threads_not, setup, teardown),
        cmocka_unit_test_setup_teardown(test_predict_eval_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_usage_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_config_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_input_leaves_no_workspace, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
