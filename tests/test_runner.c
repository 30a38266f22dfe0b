#include "testutil.h"

#include "io/fs.h"
#include "io/json.h"
#include "pipeline/run/runner.h"
#include "core/log.h"
#include "core/status.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

/* Three fake stages a -> b -> c. Each writes its output file; b can fail or kill the process
 * half-way through writing. */
typedef struct {
    const char *ws;
    int runs[3];
    int fail_b, kill_b;
    int b_saw_stale; /* b found a partial output of an earlier run when it started */
    int warn_a;      /* warnings a logs */
    int recorded;    /* calls of c's recorded hook */
    char c_status_seen[32]; /* c's status in the manifest when its hook ran */
} fake;

static fake F;
static char ws[256];

static int write_out(int i, const char *name)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", F.ws, name);
    F.runs[i]++;
    return jm_write_file_atomic(p, name, strlen(name));
}

static int run_a(void *u)
{
    (void)u;
    for (int k = 0; k < F.warn_a; k++) jm_warn("a.in: frame %d: dim", k);
    return write_out(0, "a.txt");
}
static int run_c(void *u)
{
    (void)u;
    jm_runner_note("part_seconds", 2.5); /* kept in c's record only */
    return write_out(2, "c.txt");
}
static int run_b(void *u)
{
    (void)u;
    char p[512];
    snprintf(p, sizeof p, "%s/bdir", F.ws);
    if (jm_is_dir(p)) F.b_saw_stale = 1;
    jm_mkdir_p(p);
    snprintf(p, sizeof p, "%s/bdir/part1", F.ws);
    jm_write_file_atomic(p, "1", 1);
    if (F.kill_b) raise(SIGKILL);
    if (F.fail_b) return jm_fail(JM_ERR_INPUT, "b.in: frame 7: broken");
    return write_out(1, "b.txt");
}

static const char *const oa[] = {"a.txt", NULL}, *const ob[] = {"b.txt", "bdir", NULL}, *const oc[] = {"c.txt", NULL};
static const char *stage_field(const char *stage, const char *field);
static int c_recorded(const char *w)
{
    (void)w;
    F.recorded++;
    snprintf(F.c_status_seen, sizeof F.c_status_seen, "%s", stage_field("c", "status"));
    return JM_OK;
}
static const jm_stage STAGES[] = {{"a", "frames", oa, run_a, NULL}, {"b", "detect", ob, run_b, NULL}, {"c", "predict", oc, run_c, c_recorded}};

static jm_config cfg;

/* ws/config.ini, which the runner writes before the first stage runs */
static int config_written(void)
{
    char p[512];
    snprintf(p, sizeof p, "%s/config.ini", ws);
    return jm_is_file(p);
}

static int go(const char *from, const char *until, int force, const char *input)
{
    jm_runner_opts o = {ws, &cfg, input ? input : "input-v1", from, until, force, 1};
    return jm_runner_run(STAGES, 3, &o, NULL);
}

static void reset_counts(void) { memset(F.runs, 0, sizeof F.runs); }

static void expect_runs(int a, int b, int c)
{
    if (F.runs[0] != a || F.runs[1] != b || F.runs[2] != c)
        fail_msg("runs a=%d b=%d c=%d, expected %d %d %d", F.runs[0], F.runs[1], F.runs[2], a, b, c);
    reset_counts();
}

static const char *stage_field(const char *stage, const char *field)
{
    static char out[256];
    char p[512];
    json_t *m;
    snprintf(p, sizeof p, "%s/manifest.json", ws);
    if (jm_json_load(p, &m)) return NULL;
    const char *v = json_string_value(json_object_get(json_object_get(json_object_get(m, "stages"), stage), field));
    snprintf(out, sizeof out, "%s", v ? v : "(none)");
    json_decref(m);
    return out;
}

static int setup(void **s)
{
    (void)s;
    jm_test_tmpdir(ws, sizeof ws);
    memset(&F, 0, sizeof F);
    F.ws = ws;
    jm_config_init(&cfg);
    return 0;
}

static int teardown(void **s)
{
    (void)s;
    jm_remove_tree(ws);
    return 0;
}

static json_t *stage_record(const char *stage)
{
    char p[512];
    json_t *m, *r;
    snprintf(p, sizeof p, "%s/manifest.json", ws);
    if (jm_json_load(p, &m)) fail_msg("%s", jm_last_error());
    r = json_incref(json_object_get(json_object_get(m, "stages"), stage));
    json_decref(m);
    return r;
}

/* A stage's warnings land in its record (at most 100 texts, and the total), whatever the log
 * level; the recorded hook runs once the stage is saved as done, and not for a skipped stage. */
static void test_warnings_and_hook(void **s)
{
    (void)s;
    jm_log_set_level(JM_LOG_ERROR); /* as -q: the record keeps them all the same */
    F.warn_a = 2;
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    json_t *a = stage_record("a"), *b = stage_record("b");
    assert_int_equal(json_array_size(json_object_get(a, "warnings")), 2);
    assert_string_equal(json_string_value(json_array_get(json_object_get(a, "warnings"), 1)), "a.in: frame 1: dim");
    assert_int_equal(json_integer_value(json_object_get(a, "warnings_total")), 2);
    assert_int_equal(json_array_size(json_object_get(b, "warnings")), 0);
    json_t *c = stage_record("c");
    assert_true(json_real_value(json_object_get(c, "part_seconds")) == 2.5);
    assert_null(json_object_get(b, "part_seconds"));
    json_decref(a), json_decref(b), json_decref(c);
    jm_runner_note("part_seconds", 1); /* outside a stage: nothing */
    assert_int_equal(go("a", "b", 0, NULL), 0);
    b = stage_record("b");
    assert_null(json_object_get(b, "part_seconds"));
    json_decref(b);
    assert_int_equal(F.recorded, 1);
    assert_string_equal(F.c_status_seen, "done");
    assert_int_equal(go(NULL, NULL, 0, NULL), 0); /* all up to date: no hook */
    assert_int_equal(F.recorded, 1);
    F.warn_a = 130;
    assert_int_equal(go("a", NULL, 0, NULL), 0);
    a = stage_record("a");
    assert_int_equal(json_array_size(json_object_get(a, "warnings")), 100);
    assert_int_equal(json_integer_value(json_object_get(a, "warnings_total")), 130);
    json_decref(a);
    assert_int_equal(F.recorded, 2);
    jm_log_set_level(JM_LOG_INFO);
}

static void test_runs_then_skips(void **s)
{
    (void)s;
    char p[512];
    snprintf(p, sizeof p, "%s/config.ini", ws);
    assert_int_equal(jm_mkdir_p(p), 0); /* config.ini cannot be written: nothing runs */
    assert_int_equal(go(NULL, NULL, 0, NULL), JM_ERR_IO);
    expect_runs(0, 0, 0);
    assert_int_equal(rmdir(p), 0);
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    assert_true(config_written());
    jm_config c2;
    jm_config_init(&c2);
    assert_int_equal(jm_config_load(&c2, p), 0); /* the effective configuration, read back */
    char b1[1 << 14], b2[1 << 14];
    assert_true(jm_config_format(&cfg, NULL, b1, sizeof b1) > 0 && jm_config_format(&c2, NULL, b2, sizeof b2) > 0);
    assert_string_equal(b1, b2);
    expect_runs(1, 1, 1);
    assert_string_equal(stage_field("b", "status"), "done");
    assert_int_equal(strlen(stage_field("b", "hash")), 16);
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(0, 0, 0);
}

static void test_param_change_invalidates_downstream(void **s)
{
    (void)s;
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(1, 1, 1);
    char h_a[32], h_b[32];
    snprintf(h_a, sizeof h_a, "%s", stage_field("a", "hash"));
    snprintf(h_b, sizeof h_b, "%s", stage_field("b", "hash"));
    /* a parameter of b's section: b and c run again, a does not */
    jm_config original = cfg;
    assert_int_equal(jm_config_set(&cfg, "detect.min_area=77"), 0);
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(0, 1, 1);
    assert_string_equal(stage_field("a", "hash"), h_a);
    assert_string_not_equal(stage_field("b", "hash"), h_b);
    /* a parameter of another stage's section does not touch b */
    assert_int_equal(jm_config_set(&cfg, "plane.min_inliers=99"), 0);
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(0, 0, 0);
    /* changing it back is a change too */
    cfg.detect.min_area = original.detect.min_area;
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(0, 1, 1);
    assert_string_equal(stage_field("b", "hash"), h_b);
    /* new input: everything */
    assert_int_equal(go(NULL, NULL, 0, "input-v2"), 0);
    expect_runs(1, 1, 1);
}

static void test_from_until_force(void **s)
{
    (void)s;
    assert_int_equal(go(NULL, "b", 0, NULL), 0);
    expect_runs(1, 1, 0);
    assert_string_equal(stage_field("c", "status"), "(none)");
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(0, 0, 1);
    assert_int_equal(go("b", NULL, 0, NULL), 0);
    expect_runs(0, 1, 1);
    assert_int_equal(go(NULL, NULL, 1, NULL), 0);
    expect_runs(1, 1, 1);
    assert_int_equal(go("c", "a", 0, NULL), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "--until a comes before --from c");
    assert_int_equal(go("zz", NULL, 0, NULL), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "--from zz: unknown stage");
    expect_runs(0, 0, 0);
}

static void test_missing_output_reruns(void **s)
{
    (void)s;
    char p[512];
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(1, 1, 1);
    snprintf(p, sizeof p, "%s/b.txt", ws);
    unlink(p);
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(0, 1, 1);
}

static void test_failure_removes_outputs_and_resumes(void **s)
{
    (void)s;
    char p[512];
    F.fail_b = 1;
    assert_int_equal(go(NULL, NULL, 0, NULL), JM_ERR_INPUT);
    assert_string_equal(jm_last_error(), "b.in: frame 7: broken");
    assert_string_equal(stage_field("b", "status"), "failed");
    assert_string_equal(stage_field("b", "error"), "b.in: frame 7: broken");
    snprintf(p, sizeof p, "%s/bdir", ws);
    assert_false(jm_is_dir(p)); /* no partial output */
    expect_runs(1, 0, 0);
    F.fail_b = 0;
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(0, 1, 1);
}

/* A real SIGKILL in the middle of stage b: the next run skips a, cleans b's partial output,
 * re-runs b and goes on with c. */
static void test_kill_mid_stage_resumes(void **s)
{
    (void)s;
    pid_t pid = fork();
    if (pid == 0) {
        F.kill_b = 1;
        go(NULL, NULL, 0, NULL);
        _exit(0);
    }
    int st;
    waitpid(pid, &st, 0);
    assert_true(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);
    assert_string_equal(stage_field("a", "status"), "done");
    assert_string_equal(stage_field("b", "status"), "running");
    char p[512];
    snprintf(p, sizeof p, "%s/bdir/part1", ws);
    assert_true(jm_is_file(p)); /* the killed run left a partial output */
    F.b_saw_stale = 0;
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(0, 1, 1);
    assert_int_equal(F.b_saw_stale, 0);
    assert_string_equal(stage_field("b", "status"), "done");
    assert_string_equal(stage_field("c", "status"), "done");
}

/* Without a readable manifest jolimas cannot tell what it wrote: it refuses and touches nothing. */
static void test_corrupt_manifest_refused(void **s)
{
    (void)s;
    char p[512], want[700];
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(1, 1, 1);
    snprintf(p, sizeof p, "%s/manifest.json", ws);
    jm_test_write(p, "{ truncated");
    assert_int_equal(go(NULL, NULL, 1, NULL), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s: unreadable manifest, so jolimas cannot tell which files it wrote; give -o a new folder", p);
    assert_string_equal(jm_last_error(), want);
    expect_runs(0, 0, 0);
    snprintf(p, sizeof p, "%s/bdir/part1", ws);
    assert_true(jm_is_file(p));
}

/* A stage replaces only what its record lists: a file someone else put among its outputs stops
 * the run before anything runs, and survives; outputs of a stage that never ran are refused too. */
static void test_foreign_files_refused(void **s)
{
    (void)s;
    char p[512], want[700];
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(1, 1, 1);
    snprintf(p, sizeof p, "%s/bdir/notes.txt", ws);
    jm_test_write(p, "mine");
    snprintf(p, sizeof p, "%s/config.ini", ws);
    assert_int_equal(unlink(p), 0);
    snprintf(p, sizeof p, "%s/bdir/notes.txt", ws);
    assert_int_equal(go(NULL, NULL, 1, NULL), JM_ERR_USAGE);
    snprintf(want, sizeof want, "%s: jolimas did not write it and will not replace it; move it away or give -o a new folder", p);
    assert_string_equal(jm_last_error(), want);
    expect_runs(0, 0, 0);
    assert_false(config_written()); /* refused before config.ini's write */
    assert_true(jm_is_file(p));
    /* up-to-date stages are not touched, so the file does not matter to a run that skips b */
    assert_int_equal(go("c", NULL, 0, NULL), 0);
    expect_runs(0, 0, 1);
    unlink(p);
    assert_int_equal(go(NULL, NULL, 1, NULL), 0);
    expect_runs(1, 1, 1);
    /* a fresh folder holding c.txt that no stage wrote */
    jm_remove_tree(ws);
    jm_mkdir_p(ws);
    snprintf(p, sizeof p, "%s/c.txt", ws);
    jm_test_write(p, "mine");
    assert_int_equal(go(NULL, NULL, 0, NULL), JM_ERR_USAGE);
    expect_runs(0, 0, 0);
    char *data;
    assert_int_equal(jm_read_file(p, &data, NULL), 0);
    assert_string_equal(data, "mine");
    free(data);
}

/* The manifest lists every path a stage made; a link among them is removed as a link. */
static void test_paths_recorded_links_not_followed(void **s)
{
    (void)s;
    char p[512], target[512], link[600];
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(1, 1, 1);
    json_t *m;
    snprintf(p, sizeof p, "%s/manifest.json", ws);
    assert_int_equal(jm_json_load(p, &m), 0);
    json_t *paths = json_object_get(json_object_get(json_object_get(m, "stages"), "b"), "paths");
    assert_int_equal(json_array_size(paths), 3);
    assert_string_equal(json_string_value(json_array_get(paths, 0)), "b.txt");
    assert_string_equal(json_string_value(json_array_get(paths, 1)), "bdir");
    assert_string_equal(json_string_value(json_array_get(paths, 2)), "bdir/part1");
    json_decref(m);
    /* stage b's folder made into a link to a folder outside (as a killed run could leave it) */
    snprintf(target, sizeof target, "%s.outside", ws);
    jm_mkdir_p(target);
    snprintf(p, sizeof p, "%s/keep.txt", target);
    jm_test_write(p, "keep");
    snprintf(link, sizeof link, "%s/bdir", ws);
    jm_remove_tree(link);
    assert_int_equal(symlink(target, link), 0);
    F.kill_b = 0;
    /* a record without paths (a run killed mid-stage) owns everything at its outputs */
    snprintf(p, sizeof p, "%s/manifest.json", ws);
    assert_int_equal(jm_json_load(p, &m), 0);
    json_object_del(json_object_get(json_object_get(m, "stages"), "b"), "paths");
    json_object_set_new(json_object_get(json_object_get(m, "stages"), "b"), "status", json_string("running"));
    assert_int_equal(jm_json_save(m, p), 0);
    json_decref(m);
    assert_int_equal(go(NULL, NULL, 0, NULL), 0);
    expect_runs(0, 1, 1);
    snprintf(p, sizeof p, "%s/keep.txt", target);
    assert_true(jm_is_file(p));
    jm_remove_tree(target);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_runs_then_skips, setup, teardown),
        cmocka_unit_test_setup_teardown(test_warnings_and_hook, setup, teardown),
        cmocka_unit_test_setup_teardown(test_param_change_invalidates_downstream, setup, teardown),
        cmocka_unit_test_setup_teardown(test_from_until_force, setup, teardown),
        cmocka_unit_test_setup_teardown(test_missing_output_reruns, setup, teardown),
        cmocka_unit_test_setup_teardown(test_failure_removes_outputs_and_resumes, setup, teardown),
        cmocka_unit_test_setup_teardown(test_kill_mid_stage_resumes, setup, teardown),
        cmocka_unit_test_setup_teardown(test_corrupt_manifest_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(test_foreign_files_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(test_paths_recorded_links_not_followed, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
