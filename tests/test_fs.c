#include "testutil.h"

#include "io/fs.h"
#include "io/json.h"
#include "core/status.h"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static char tmp[256];

static int count_entries(const char *dir)
{
    char **names;
    size_t n;
    static const char *const any[] = {".txt", ".json", ".png", NULL};
    assert_int_equal(jm_list_files(dir, any, &names, &n), 0);
    jm_free_list(names, n);
    return (int)n;
}

static void test_atomic_write_roundtrip(void **s)
{
    (void)s;
    char path[512];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(path, sizeof path, "%s/a.txt", tmp);
    assert_int_equal(jm_write_file_atomic(path, "hello\0world", 11), 0);
    char *data;
    size_t len;
    assert_int_equal(jm_read_file(path, &data, &len), 0);
    assert_int_equal(len, 11);
    assert_memory_equal(data, "hello\0world", 11);
    free(data);
    /* Overwrite replaces the whole file, and no temp file is left behind. */
    assert_int_equal(jm_write_file_atomic(path, "x", 1), 0);
    assert_int_equal(jm_read_file(path, &data, &len), 0);
    assert_int_equal(len, 1);
    free(data);
    assert_int_equal(count_entries(tmp), 1);
    jm_remove_tree(tmp);
}

static void test_atomic_abort_leaves_nothing(void **s)
{
    (void)s;
    char path[512];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(path, sizeof path, "%s/b.txt", tmp);
    jm_atomic a;
    assert_int_equal(jm_atomic_open(&a, path), 0);
    fputs("partial", a.f);
    jm_atomic_abort(&a);
    assert_false(jm_is_file(path));
    assert_int_equal(count_entries(tmp), 0);
    jm_remove_tree(tmp);
}

static void test_killed_writer_leaves_no_target(void **s)
{
    (void)s;
    char path[512];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(path, sizeof path, "%s/c.json", tmp);
    pid_t pid = fork();
    if (pid == 0) {
        jm_atomic a;
        if (jm_atomic_open(&a, path)) _exit(1);
        fputs("{\"partial\":", a.f);
        fflush(a.f);
        raise(SIGKILL);
        _exit(2);
    }
    int st;
    waitpid(pid, &st, 0);
    assert_true(WIFSIGNALED(st));
    assert_false(jm_is_file(path));
    /* the temp file is there until the workspace is cleaned */
    char cmd[600];
    snprintf(cmd, sizeof cmd, "ls -A %s | grep -q '^c\\.json\\.tmp\\.'", tmp);
    assert_int_equal(system(cmd), 0);
    assert_int_equal(jm_remove_temp_files(tmp), 0);
    snprintf(cmd, sizeof cmd, "test -z \"$(ls -A %s)\"", tmp);
    assert_int_equal(system(cmd), 0);
    jm_remove_tree(tmp);
}

static void test_write_into_missing_folder_fails(void **s)
{
    (void)s;
    int rc = jm_write_file_atomic("/nonexistent-jm/dir/x.txt", "a", 1);
    assert_int_equal(rc, JM_ERR_IO);
    assert_string_equal(jm_last_error(), "/nonexistent-jm/dir/x.txt: cannot create file: No such file or directory");
}

static void test_mkdir_remove_tree(void **s)
{
    (void)s;
    char path[512], f[600];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(path, sizeof path, "%s/x/y/z", tmp);
    assert_int_equal(jm_mkdir_p(path), 0);
    assert_true(jm_is_dir(path));
    assert_int_equal(jm_mkdir_p(path), 0); /* idempotent */
    snprintf(f, sizeof f, "%s/file.txt", path);
    jm_test_write(f, "1");
    assert_int_equal(jm_mkdir_p(f), JM_ERR_IO); /* a file is in the way */
    snprintf(path, sizeof path, "%s/x", tmp);
    assert_int_equal(jm_remove_tree(path), 0);
    assert_false(jm_is_dir(path));
    assert_int_equal(jm_remove_tree(path), 0); /* missing is fine */
    jm_remove_tree(tmp);
}

static void test_list_files_sorted_filtered(void **s)
{
    (void)s;
    char p[600];
    jm_test_tmpdir(tmp, sizeof tmp);
    const char *files[] = {"b.PNG", "a.png", "c.jpg", "notes.txt", ".hidden.png", "z10.png", "z9.png"};
    for (size_t i = 0; i < sizeof files / sizeof *files; i++) {
        snprintf(p, sizeof p, "%s/%s", tmp, files[i]);
        jm_test_write(p, "x");
    }
    snprintf(p, sizeof p, "%s/dir.png", tmp);
    mkdir(p, 0755);
    static const char *const exts[] = {".png", ".jpg", NULL};
    char **names;
    size_t n;
    assert_int_equal(jm_list_files(tmp, exts, &names, &n), 0);
    assert_int_equal(n, 5);
    const char *want[] = {"a.png", "b.PNG", "c.jpg", "z10.png", "z9.png"};
    for (size_t i = 0; i < n; i++) assert_string_equal(names[i], want[i]);
    jm_free_list(names, n);
    jm_remove_tree(tmp);
}

static void test_path_helpers(void **s)
{
    (void)s;
    char out[64];
    assert_int_equal(jm_path_join(out, sizeof out, "a/", "b"), 0);
    assert_string_equal(out, "a/b");
    assert_int_equal(jm_path_join(out, sizeof out, "a", "b.png"), 0);
    assert_string_equal(out, "a/b.png");
    assert_int_equal(jm_path_join(out, 4, "abc", "def"), JM_ERR_INPUT);
    assert_string_equal(jm_path_base("/x/y/frame_0001.png"), "frame_0001.png");
    jm_path_stem(out, sizeof out, "/x/y/frame_0001.png");
    assert_string_equal(out, "frame_0001");
    jm_path_stem(out, sizeof out, "a.b.tiff");
    assert_string_equal(out, "a.b");
}

/* Canonical paths of existing and future paths: links and ".." resolved, the rest folded. */
/* jm_path_fold: "." and ".." folded lexically, repeated slashes joined, the root kept */
static void test_path_fold(void **s)
{
    (void)s;
    static const char *const cases[][2] = {{"/a/b/../c/./d", "/a/c/d"}, {"/a/..", "/"}, {"/..", "/"}, {"/", "/"}, {"//a//b/", "/a/b"},
                                           {"a/../b", "b"},           {"a/..", "."},   {"../x/y/..", "../x"}, {"./", "."},
                                           {"/srv/list/../samples/sampel.mp4", "/srv/samples/sampel.mp4"}};
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        char p[256];
        snprintf(p, sizeof p, "%s", cases[k][0]);
        jm_path_fold(p);
        if (strcmp(p, cases[k][1])) fail_msg("fold(%s) = %s, want %s", cases[k][0], p, cases[k][1]);
    }
}

static void test_path_resolve(void **s)
{
    (void)s;
    char d[256], real[4096], p[1024], out[4096], want[4200];
    jm_test_tmpdir(d, sizeof d);
    assert_non_null(realpath(d, real));
    snprintf(p, sizeof p, "%s/a/b", d);
    jm_mkdir_p(p);
    snprintf(p, sizeof p, "%s/link", d);
    char target[1024];
    snprintf(target, sizeof target, "%s/a/b", d);
    assert_int_equal(symlink(target, p), 0);
    /* through a link, then into what does not exist yet, with . and .. */
    snprintf(p, sizeof p, "%s/link/../b/./new/x/../y", d);
    assert_int_equal(jm_path_resolve(p, out, sizeof out), 0);
    snprintf(want, sizeof want, "%s/a/b/new/y", real);
    assert_string_equal(out, want);
    snprintf(p, sizeof p, "%s/none/../a", d);
    assert_int_equal(jm_path_resolve(p, out, sizeof out), 0);
    snprintf(want, sizeof want, "%s/a", real);
    assert_string_equal(out, want);
    assert_true(jm_path_is_within("/x/ab/c", "/x/ab"));
    assert_true(jm_path_is_within("/x/ab", "/x/ab"));
    assert_false(jm_path_is_within("/x/abc", "/x/ab"));
    assert_false(jm_path_is_within("/x", "/x/ab"));
    assert_true(jm_path_is_within("/x", "/"));
    jm_remove_tree(d);
}

static void test_json_roundtrip_exact(void **s)
{
    (void)s;
    char path[512];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(path, sizeof path, "%s/j.json", tmp);
    double v[3] = {0.1, 1.0 / 3.0, -2.5e-300};
    json_t *j = json_object();
    json_object_set_new(j, "z", jm_json_darray(v, 3));
    json_object_set_new(j, "a", json_string("first"));
    assert_int_equal(jm_json_save(j, path), 0);
    json_decref(j);
    char *text;
    assert_int_equal(jm_read_file(path, &text, NULL), 0);
    assert_true(strstr(text, "\"a\"") < strstr(text, "\"z\"")); /* sorted keys */
    free(text);
    assert_int_equal(jm_json_load(path, &j), 0);
    double w[3];
    assert_int_equal(jm_json_get_darray(json_object_get(j, "z"), w, 3), 0);
    for (int i = 0; i < 3; i++) assert_true(v[i] == w[i]); /* bit-exact */
    assert_int_equal(jm_json_get_darray(json_object_get(j, "z"), w, 2), JM_ERR_INPUT); /* exactly n */
    assert_string_equal(jm_last_error(), "expected an array of 2 numbers");
    assert_near(jm_json_num(j, "z.1"), v[1], 0);
    assert_true(isnan(jm_json_num(j, "z.3")) && isnan(jm_json_num(j, "missing.key")));
    json_decref(j);
    jm_test_write(path, "{\n  \"a\": [1,\n}\n");
    assert_int_equal(jm_json_load(path, &j), JM_ERR_INPUT);
    char want[600];
    snprintf(want, sizeof want, "%s:3:", path);
    assert_true(strncmp(jm_last_error(), want, strlen(want)) == 0);
    jm_remove_tree(tmp);
}

/* jm_json_save_items writes, byte for byte, what jm_json_save writes of the same tree: no item,
 * one, and three (nested arrays and objects, an empty one, a string with a line break). */
static void test_json_items_as_tree(void **s)
{
    (void)s;
    char a[512], b[512];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(a, sizeof a, "%s/a.json", tmp);
    snprintf(b, sizeof b, "%s/b.json", tmp);
    static const char *const src[3] = {"{\"name\": \"f1\", \"blobs\": [{\"c\": [1.5, -2], \"e\": {}}], \"t\": 0.1}",
                                       "{\"blobs\": [], \"s\": \"two\\nlines\"}", "{\"z\": [[1, 2], [3]], \"a\": null}"};
    for (size_t n = 0; n <= 3; n += n ? 2 : 1) {
        json_t *root = json_object(), *arr = json_array();
        char *items[3];
        for (size_t i = 0; i < n; i++) {
            json_t *o = json_loads(src[i], 0, NULL);
            assert_non_null(o);
            items[i] = jm_json_dump(o);
            json_array_append_new(arr, o);
        }
        json_object_set_new(root, "frames", arr);
        assert_int_equal(jm_json_save(root, a), 0);
        assert_int_equal(jm_json_save_items(b, "frames", items, n), 0);
        json_decref(root);
        for (size_t i = 0; i < n; i++) free(items[i]);
        char *ta, *tb;
        assert_int_equal(jm_read_file(a, &ta, NULL), 0);
        assert_int_equal(jm_read_file(b, &tb, NULL), 0);
        assert_string_equal(tb, ta);
        free(ta), free(tb);
    }
    jm_remove_tree(tmp);
}

static int collect(void *user, size_t i, const json_t *item)
{
    json_t *a = user;
    if (i != json_array_size(a)) return jm_fail(JM_ERR_INTERNAL, "item %zu out of order", i);
    if (json_object_get(item, "stop")) return jm_fail(JM_ERR_INPUT, "item %zu says stop", i);
    return json_array_append(a, (json_t *)item) ? JM_ERR_NOMEM : JM_OK;
}

/* jm_json_load_items gives back, in order, the items jm_json_save_items wrote, one tree at a time:
 * a file whose text after the array is broken still reads (the whole tree is never parsed);
 * another layout is read whole; errors name the file and line. */
static void test_json_load_items(void **s)
{
    (void)s;
    char p[512], want[700];
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(p, sizeof p, "%s/d.json", tmp);
    static const char *const src[3] = {"{\"name\": \"f1\", \"v\": [1.5, -2, {\"x\": []}]}", "{}", "{\"s\": \"a ] , }\"}"};
    char *items[3];
    json_t *orig = json_array(), *got;
    for (int i = 0; i < 3; i++) {
        json_t *o = json_loads(src[i], 0, NULL);
        items[i] = jm_json_dump(o);
        json_array_append_new(orig, o);
    }
    size_t n;
    for (size_t k = 0; k <= 3; k += 3) {
        assert_int_equal(jm_json_save_items(p, "frames", items, k), 0);
        got = json_array();
        assert_int_equal(jm_json_load_items(p, "frames", collect, got, &n), 0);
        assert_int_equal(n, k);
        for (size_t i = 0; i < k; i++) assert_true(json_equal(json_array_get(got, i), json_array_get(orig, i)));
        json_decref(got);
    }
    jm_test_write(p, "{\"frames\": [{\"a\": 1}, {\"a\": 2}\n], \"tail\": }");
    got = json_array();
    assert_int_equal(jm_json_load_items(p, "frames", collect, got, &n), 0);
    assert_true(n == 2 && json_integer_value(json_object_get(json_array_get(got, 1), "a")) == 2);
    json_decref(got);
    jm_test_write(p, "{\"other\": 3, \"frames\": [{\"a\": 1}]}"); /* not first: read whole */
    got = json_array();
    assert_int_equal(jm_json_load_items(p, "frames", collect, got, &n), 0);
    assert_true(n == 1 && json_array_size(got) == 1);
    json_decref(got);
    jm_test_write(p, "{\"frames\": [{\"a\": 1},\n {\"stop\": 1}, {\"a\": 3}]}");
    got = json_array();
    assert_int_equal(jm_json_load_items(p, "frames", collect, got, &n), JM_ERR_INPUT);
    assert_string_equal(jm_last_error(), "item 1 says stop");
    json_decref(got);
    jm_test_write(p, "{\"frames\": [{\"a\": 1},\n {\"a\": }]}");
    got = json_array();
    assert_int_equal(jm_json_load_items(p, "frames", collect, got, &n), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s:2:", p);
    assert_true(strncmp(jm_last_error(), want, strlen(want)) == 0);
    json_decref(got);
    jm_test_write(p, "{\"frames\": [{\"a\": 1} {\"a\": 2}]}");
    got = json_array();
    assert_int_equal(jm_json_load_items(p, "frames", collect, got, &n), JM_ERR_INPUT);
    snprintf(want, sizeof want, "%s:1: expected , or ] after item 1", p);
    assert_string_equal(jm_last_error(), want);
    json_decref(got);
    for (int i = 0; i < 3; i++) free(items[i]);
    json_decref(orig);
    jm_remove_tree(tmp);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_atomic_write_roundtrip),
        cmocka_unit_test(test_atomic_abort_leaves_nothing),
        cmocka_unit_test(test_killed_writer_leaves_no_target),
        cmocka_unit_test(test_write_into_missing_folder_fails),
        cmocka_unit_test(test_mkdir_remove_tree),
        cmocka_unit_test(test_list_files_sorted_filtered),
        cmocka_unit_test(test_path_helpers),
        cmocka_unit_test(test_path_fold),
        cmocka_unit_test(test_path_resolve),
        cmocka_unit_test(test_json_roundtrip_exact),
        cmocka_unit_test(test_json_items_as_tree),
        cmocka_unit_test(test_json_load_items),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
