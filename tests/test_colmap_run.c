/* sfm/colmap_run against a stand-in colmap on PATH that records its arguments (one per line) and
 * answers like COLMAP: the exact command lines, option names by version, argv paths kept whole,
 * the largest sub-model taken, and each failure's message. The real COLMAP runs in test_e2e,
 * test_workspace and test_colmap_masks. */
#include "testutil.h"

#include "core/status.h"
#include "io/fs.h"
#include "sfm/colmap_run.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

static char tmp[256], bin[512], calls[600], oldpath[8192];

/* The stand-in: `colmap help` prints VERSION's banner; every other call appends "<cmd>" and
 * its arguments, one per line, then "--" to calls.txt; `mapper` writes two sub-models (0 with
 * one image, 1 with two); FAIL=<cmd> makes that command exit 1. */
static void stand_in(const char *version)
{
    char p[700], script[4096];
    snprintf(p, sizeof p, "%s/colmap", bin);
    snprintf(script, sizeof script,
             "#!/bin/sh\n"
             "if [ \"$1\" = help ]; then echo 'COLMAP %s -- Structure-from-Motion and Multi-View Stereo'; exit 0; fi\n"
             "for a in \"$@\"; do printf '%%s\\n' \"$a\" >> '%s'; done; echo -- >> '%s'\n"
             "if [ \"$1\" = \"$FAIL\" ]; then echo 'E1216 something broke'; exit 1; fi\n"
             "if [ \"$1\" = mapper ] && [ -n \"$SLOW\" ]; then echo 'Registering image #1 (1)'; sleep 1; echo 'Registering image #2 (2)'; sleep 1; fi\n"
             "if [ \"$1\" = mapper ]; then\n"
             "  while [ $# -gt 0 ]; do [ \"$1\" = --output_path ] && out=\"$2\"; shift; done\n"
             "  for k in 0 1; do mkdir -p \"$out/$k\"; echo '1 PINHOLE 64 48 50 50 32 24' > \"$out/$k/cameras.txt\"; : > \"$out/$k/points3D.txt\"; done\n"
             "  printf '1 1 0 0 0 0 0 2 1 a.png\\n\\n' > \"$out/0/images.txt\"\n"
             "  printf '1 1 0 0 0 0 0 2 1 a.png\\n\\n2 1 0 0 0 0.1 0 2 1 b.png\\n\\n' > \"$out/1/images.txt\"\n"
             "fi\n",
             version, calls, calls);
    jm_test_write(p, script);
    chmod(p, 0755);
    unlink(calls);
}

static int setup(void **s)
{
    (void)s;
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(bin, sizeof bin, "%s/bin", tmp);
    snprintf(calls, sizeof calls, "%s/calls.txt", tmp);
    jm_mkdir_p(bin);
    snprintf(oldpath, sizeof oldpath, "%s", getenv("PATH") ? getenv("PATH") : "/usr/bin:/bin");
    char path[8800];
    snprintf(path, sizeof path, "%s:%s", bin, oldpath);
    setenv("PATH", path, 1);
    unsetenv("FAIL");
    unsetenv("SLOW");
    return 0;
}

static int teardown(void **s)
{
    (void)s;
    setenv("PATH", oldpath, 1);
    jm_remove_tree(tmp);
    return 0;
}

static char *recorded(void)
{
    char *t = NULL;
    if (jm_read_file(calls, &t, NULL)) fail_msg("%s", jm_last_error());
    return t;
}

static void job_in(jm_colmap_job *j, char *db, char *imgs, char *models, char *log)
{
    sprintf(db, "%s/my db.db", tmp); /* a space: argv keeps it whole */
    sprintf(imgs, "%s/-images $(x)", tmp);
    sprintf(models, "%s/models", tmp);
    sprintf(log, "%s/colmap.log", tmp);
    *j = (jm_colmap_job){db, imgs, models, log, "SIMPLE_RADIAL", "", 0, 0, 10, 8192, 3200, 2, 1, 7, 3, NULL, NULL, NULL, NULL, 0};
}

static void test_reconstruct_commands(void **s)
{
    (void)s;
    stand_in("3.8");
    char db[600], imgs[600], models[600], log[600], want[8192];
    jm_colmap_job j;
    job_in(&j, db, imgs, models, log);
    jm_colmap_model m;
    assert_int_equal(jm_colmap_reconstruct(&j, &m), JM_OK);
    assert_int_equal(m.nimages, 2); /* the larger sub-model */
    jm_colmap_free(&m);
    snprintf(want, sizeof want,
             "feature_extractor\n--database_path\n%s\n--image_path\n%s\n--SiftExtraction.use_gpu\n0\n--SiftExtraction.num_threads\n2\n"
             "--SiftExtraction.max_num_features\n8192\n--SiftExtraction.max_image_size\n3200\n--SiftExtraction.max_num_orientations\n1\n--ImageReader.single_camera\n1\n--ImageReader.camera_model\nSIMPLE_RADIAL\n--\n"
             "sequential_matcher\n--database_path\n%s\n--SiftMatching.use_gpu\n0\n--SiftMatching.num_threads\n2\n--SequentialMatching.overlap\n10\n--\n"
             "mapper\n--database_path\n%s\n--image_path\n%s\n--output_path\n%s\n--random_seed\n7\n--Mapper.min_model_size\n3\n"
             "--Mapper.num_threads\n1\n--\n",
             db, imgs, db, db, imgs, models);
    char *got = recorded();
    assert_string_equal(got, want);
    free(got);
}

/* Issue 19: a long COLMAP step shows its progress from its log while it runs (not a silent
 * minute): here the mapper's registrations so far. */
static void test_progress_while_running(void **s)
{
    (void)s;
    stand_in("3.8");
    setenv("SLOW", "1", 1);
    char db[600], imgs[600], models[600], log[600], err[600];
    jm_colmap_job j;
    job_in(&j, db, imgs, models, log);
    snprintf(err, sizeof err, "%s/stderr.txt", tmp);
    fflush(stderr);
    int saved = dup(2), fd = open(err, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 2);
    close(fd);
    jm_colmap_set_progress_every(0.3);
    jm_colmap_model m;
    int rc = jm_colmap_reconstruct(&j, &m);
    jm_colmap_set_progress_every(0);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    assert_int_equal(rc, JM_OK);
    jm_colmap_free(&m);
    char *text = NULL;
    assert_int_equal(jm_read_file(err, &text, NULL), 0);
    assert_non_null(strstr(text, "jolimas: sfm: colmap mapper\n"));
    assert_non_null(strstr(text, "jolimas: sfm: colmap mapper: 1 registered so far, "));
    assert_non_null(strstr(text, "jolimas: sfm: colmap mapper: 2 registered so far, "));
    assert_null(strstr(text, "feature_extractor: ")); /* the quick steps: no progress line */
    free(text);
}

/* Known intrinsics are passed and held fixed; exhaustive matching; all cores (-1) for threads 0;
 * SIFT from the image itself (first octave 0) when asked. */
static void test_reconstruct_known_intrinsics(void **s)
{
    (void)s;
    stand_in("3.8");
    char db[600], imgs[600], models[600], log[600];
    jm_colmap_job j;
    job_in(&j, db, imgs, models, log);
    j.camera_model = "PINHOLE", j.camera_params = "500,500,320,240", j.exhaustive = 1, j.threads = 0, j.single_thread = 0;
    j.no_upsampling = 1;
    jm_colmap_model m;
    assert_int_equal(jm_colmap_reconstruct(&j, &m), JM_OK);
    jm_colmap_free(&m);
    char *got = recorded();
    assert_non_null(strstr(got, "--ImageReader.camera_params\n500,500,320,240\n"));
    assert_non_null(strstr(got, "--\nexhaustive_matcher\n"));
    assert_null(strstr(got, "SequentialMatching"));
    assert_non_null(strstr(got, "--Mapper.ba_refine_focal_length\n0\n--Mapper.ba_refine_extra_params\n0\n"));
    assert_non_null(strstr(got, "--SiftExtraction.num_threads\n-1\n"));
    assert_non_null(strstr(got, "--Mapper.num_threads\n-1\n"));
    assert_non_null(strstr(got, "--SiftExtraction.max_num_orientations\n1\n--SiftExtraction.first_octave\n0\n")); /* no doubled image */
    free(got);
}

/* Guided matching: the hook runs between extraction and matches_importer (raw: COLMAP verifies
 * them), which replaces the sequential matcher; a failing hook stops before the importer. */
static int hook_calls;
static int hook(void *arg, const char *database, const char *matches)
{
    hook_calls++;
    assert_string_equal(database, (const char *)arg);
    assert_string_equal(matches, "/x/m.txt");
    char *t = recorded(); /* only the extractor ran so far */
    assert_non_null(strstr(t, "feature_extractor\n"));
    assert_null(strstr(t, "matches_importer"));
    free(t);
    return hook_calls > 1 ? jm_fail(JM_ERR_IO, "hook failed") : JM_OK;
}

static void test_guided_matching_hook(void **s)
{
    (void)s;
    stand_in("3.8");
    char db[600], imgs[600], models[600], log[600];
    jm_colmap_job j;
    job_in(&j, db, imgs, models, log);
    j.match = hook, j.match_arg = db, j.import_matches = "/x/m.txt";
    jm_colmap_model m;
    hook_calls = 0;
    assert_int_equal(jm_colmap_reconstruct(&j, &m), JM_OK);
    jm_colmap_free(&m);
    assert_int_equal(hook_calls, 1);
    char *got = recorded(), want[2048];
    snprintf(want, sizeof want, "--\nmatches_importer\n--database_path\n%s\n--SiftMatching.use_gpu\n0\n--SiftMatching.num_threads\n2\n"
             "--match_list_path\n/x/m.txt\n--match_type\nraw\n--\nmapper\n", db);
    assert_non_null(strstr(got, want));
    assert_null(strstr(got, "sequential_matcher"));
    free(got);
    unlink(calls);
    assert_int_equal(jm_colmap_reconstruct(&j, &m), JM_ERR_IO);
    assert_string_equal(jm_last_error(), "hook failed");
}

static void test_versions_and_failures(void **s)
{
    (void)s;
    char db[600], imgs[600], models[600], log[600], want[2048];
    jm_colmap_job j;
    jm_colmap_model m;
    job_in(&j, db, imgs, models, log);
    /* 3.13 moved the general options to FeatureExtraction / FeatureMatching, the image size
     * among them; SIFT's own (max_num_features, first_octave) stay under SiftExtraction (COLMAP's
     * option_manager.cc) */
    stand_in("3.13");
    int v;
    assert_int_equal(jm_colmap_version(&v), JM_OK);
    assert_int_equal(v, 313);
    assert_int_equal(jm_colmap_reconstruct(&j, &m), JM_OK);
    jm_colmap_free(&m);
    char *got = recorded();
    assert_non_null(strstr(got, "--FeatureExtraction.use_gpu\n0\n"));
    assert_non_null(strstr(got, "--FeatureMatching.use_gpu\n0\n"));
    assert_null(strstr(got, "SiftExtraction.use_gpu"));
    assert_null(strstr(got, "SiftMatching"));
    assert_non_null(strstr(got, "--SiftExtraction.max_num_features\n8192\n--FeatureExtraction.max_image_size\n3200\n"));
    assert_null(strstr(got, "SiftExtraction.max_image_size"));
    free(got);
    /* too old */
    stand_in("3.5");
    assert_int_equal(jm_colmap_reconstruct(&j, &m), JM_ERR_COLMAP);
    assert_string_equal(jm_last_error(), "colmap 3.5 is too old (jolimas needs 3.6 or newer)");
    /* a failing command names itself, its exit code, the log and the log's last line */
    stand_in("3.8");
    setenv("FAIL", "sequential_matcher", 1);
    assert_int_equal(jm_colmap_reconstruct(&j, &m), JM_ERR_COLMAP);
    snprintf(want, sizeof want, "colmap sequential_matcher failed (exit 1); see %s: E1216 something broke", log);
    assert_string_equal(jm_last_error(), want);
    unsetenv("FAIL");
    /* no colmap on PATH */
    setenv("PATH", "/nonexistent", 1);
    assert_int_equal(jm_colmap_version(&v), JM_ERR_COLMAP);
    assert_string_equal(jm_last_error(), "colmap: not found on PATH (install the Debian package 'colmap')");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_reconstruct_commands, setup, teardown),
        cmocka_unit_test_setup_teardown(test_reconstruct_known_intrinsics, setup, teardown),
        cmocka_unit_test_setup_teardown(test_progress_while_running, setup, teardown),
        cmocka_unit_test_setup_teardown(test_guided_matching_hook, setup, teardown),
        cmocka_unit_test_setup_teardown(test_versions_and_failures, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
