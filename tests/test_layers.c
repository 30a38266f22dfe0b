/* scripts/check_layers.sh on a copy of the source tree: the tree as it is passes, and each kind of
 * violation fails it with exit 1 and a line naming the file: an include of a higher room of
 * pipeline/ (report including a stage, the workspace including batch), of a higher floor (sfm
 * including specular), a file left in pipeline/ outside the rooms, and a workspace file's name
 * written outside its one owner (a second reader of lights.json). */
#include "testutil.h"

#include "io/fs.h"

static char tmp[256], tree[512];

static int setup(void **s)
{
    (void)s;
    char cmd[2048];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(tree, sizeof tree, "%s/src", tmp);
    snprintf(cmd, sizeof cmd, "mkdir -p '%s' && cd '%s' && cp -r core io sfm specular pipeline scripts '%s'", tree, JM_SOURCE_DIR, tree);
    return system(cmd) == 0 ? 0 : -1;
}

static int teardown(void **s)
{
    (void)s;
    jm_remove_tree(tmp);
    return 0;
}

/* Runs the check on the copy; its exit code, its stderr in err. */
static int check(char *err, size_t n)
{
    char cmd[2048], out[600];
    snprintf(out, sizeof out, "%s/err.txt", tmp);
    snprintf(cmd, sizeof cmd, "bash '%s/scripts/check_layers.sh' '%s' > /dev/null 2> '%s'", tree, tree, out);
    int st = system(cmd), ec = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    char *text = NULL;
    err[0] = '\0';
    if (jm_read_file(out, &text, NULL) == 0) snprintf(err, n, "%s", text);
    free(text);
    return ec;
}

/* Appends `line` to tree/rel, checks that the check fails with `want` in its output, and restores the file. */
static void expect_caught(const char *rel, const char *line, const char *want)
{
    char path[700], *orig = NULL, err[8192];
    size_t len;
    snprintf(path, sizeof path, "%s/%s", tree, rel);
    int existed = jm_read_file(path, &orig, &len) == 0;
    FILE *f = fopen(path, "a");
    assert_non_null(f);
    fprintf(f, "%s\n", line);
    fclose(f);
    int ec = check(err, sizeof err);
    if (ec != 1 || !strstr(err, want)) fail_msg("%s + '%s': exit %d, want 1 with '%s'; it said: %s", rel, line, ec, want, err);
    if (existed) assert_int_equal(jm_write_file_atomic(path, orig, len), 0);
    else unlink(path);
    free(orig);
    assert_int_equal(check(err, sizeof err), 0);
}

static void test_layers(void **s)
{
    (void)s;
    char err[8192];
    if (check(err, sizeof err) != 0) fail_msg("the tree as it is fails its layering check: %s", err);
    expect_caught("pipeline/report/info.c", "#include \"../stages/stages.h\"",
                  "layers: pipeline/report/info.c includes \"../stages/stages.h\": pipeline/stages is above pipeline/report");
    expect_caught("pipeline/workspace/scene.h", "#include \"../batch/list.h\"",
                  "layers: pipeline/workspace/scene.h includes \"../batch/list.h\": pipeline/batch is above pipeline/workspace");
    expect_caught("pipeline/stages/export.c", "#include \"../cli/cli.h\"",
                  "layers: pipeline/stages/export.c includes \"../cli/cli.h\": pipeline/cli is above pipeline/stages");
    expect_caught("sfm/plane.c", "#include \"../specular/conic.h\"", "layers: sfm/plane.c includes \"../specular/conic.h\": specular is above sfm");
    expect_caught("pipeline/stray.c", "int jm_stray;", "layers: pipeline/stray.c lies in pipeline/ outside its rooms");
    expect_caught("pipeline/report/info.c", "static const char *const second_reader = \"lights.json\";",
                  "names lights.json, which only pipeline/workspace/lights_file.c reads and writes");
    expect_caught("pipeline/stages/quadrics.c", "static const char *const raw = \"%s/tracks.json\";",
                  "names tracks.json, which only pipeline/workspace/tracks_file.c reads and writes");
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test_setup_teardown(test_layers, setup, teardown)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
