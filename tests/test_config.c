#include "testutil.h"

#include "io/fs.h"
#include "pipeline/run/config.h"
#include "core/status.h"

static char tmp[256];
static char path[512];

static int setup(void **s)
{
    (void)s;
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(path, sizeof path, "%s/c.ini", tmp);
    return 0;
}

static int teardown(void **s)
{
    (void)s;
    jm_remove_tree(tmp);
    return 0;
}

static void formatted(const jm_config *c, char *buf, size_t n) { assert_true(jm_config_format(c, NULL, buf, n) > 0); }

/* configs/default.ini names every key, with exactly the built-in default. */
static void test_default_ini_matches_builtin(void **s)
{
    (void)s;
    static char a[65536], b[65536];
    jm_config def, fromfile;
    jm_config_init(&def);
    memset(&fromfile, 0x5a, sizeof fromfile); /* garbage: every key must be overwritten */
    for (size_t i = 0; i < sizeof fromfile.sfm.camera_params; i++) fromfile.sfm.camera_params[i] = 'x';
    fromfile.sfm.camera_params[sizeof fromfile.sfm.camera_params - 1] = 0;
    assert_int_equal(jm_config_load(&fromfile, JM_SOURCE_DIR "/configs/default.ini"), 0);
    formatted(&def, a, sizeof a);
    formatted(&fromfile, b, sizeof b);
    assert_string_equal(a, b);

    char *text;
    assert_int_equal(jm_read_file(JM_SOURCE_DIR "/configs/default.ini", &text, NULL), 0);
    /* inih (Debian) truncates lines of 200 bytes or more */
    for (const char *l = text; *l;) {
        const char *e = strchr(l, '\n');
        size_t len = e ? (size_t)(e - l) + 1 : strlen(l);
        if (len >= 200) fail_msg("default.ini line too long for inih: %.40s...", l);
        l += len;
    }
    for (size_t i = 0; i < jm_config_key_count(); i++) {
        const char *sec, *key;
        jm_config_key_name(i, &sec, &key);
        char hs[64], hk[80];
        snprintf(hs, sizeof hs, "\n[%s]\n", sec);
        snprintf(hk, sizeof hk, "\n%s =", key);
        const char *ps = strstr(text, hs);
        if (!ps) fail_msg("default.ini lacks section [%s]", sec);
        const char *pk = strstr(ps, hk), *next = strstr(ps + 1, "\n[");
        if (!pk || (next && pk > next)) fail_msg("default.ini lacks %s.%s", sec, key);
        /* the key is documented by a comment line just above it */
        const char *prev = pk; /* pk is the newline ending the line above the key */
        while (prev > text && prev[-1] != '\n') prev--;
        if (prev[0] != ';') fail_msg("%s.%s has no comment line above it", sec, key);
    }
    free(text);
}

/* The configuration's [detect] section is the detector's own options: its defaults (from the key
 * table) agree with jm_detect_opts_init's, field by field. */
static void test_detect_defaults_agree(void **s)
{
    (void)s;
    jm_config c;
    jm_config_init(&c);
    jm_detect_opts o;
    memset(&o, 0, sizeof o);
    jm_detect_opts_init(&o);
    assert_memory_equal(&c.detect, &o, sizeof o);
}

static void test_presets_load(void **s)
{
    (void)s;
    jm_config c;
    jm_config_init(&c);
    assert_int_equal(jm_config_load(&c, JM_SOURCE_DIR "/configs/fast.ini"), 0);
    assert_int_equal(c.frames.target_count, 30);
    assert_int_equal(c.quadrics.refine, 0);
    jm_config_init(&c);
    assert_int_equal(jm_config_load(&c, JM_SOURCE_DIR "/configs/quality.ini"), 0);
    assert_int_equal(c.frames.target_count, 120);
    assert_int_equal(c.plane.ransac_iterations, 10000);
}

static void test_good_file_values(void **s)
{
    (void)s;
    jm_config c;
    jm_config_init(&c);
    jm_test_write(path, "; comment\n# other comment\n[detect]\nmin_area = 120\nsaturation_max=70.5 ; inline\n"
                        "[sfm]\ncamera_model = OPENCV\nsingle_thread = no\ncamera_params = 500,320,240,0\n");
    assert_int_equal(jm_config_load(&c, path), 0);
    assert_int_equal(c.detect.min_area, 120);
    assert_near(c.detect.saturation_max, 70.5, 0);
    assert_string_equal(c.sfm.camera_model, "OPENCV");
    assert_int_equal(c.sfm.single_thread, 0);
    assert_string_equal(c.sfm.camera_params, "500,320,240,0");
    assert_int_equal(c.plane.min_inliers, 30); /* untouched keys keep defaults */
    /* a retired key (a workspace's config.ini from an earlier version) loads, with a warning */
    jm_config_init(&c);
    jm_test_write(path, "[tracks]\noff_frames = 3\nswitch_cost = 2\n[detect]\nmap_exposure = true\n");
    assert_int_equal(jm_config_load(&c, path), 0);
    assert_near(c.tracks.switch_cost, 2, 0);
    assert_near(c.detect.map_exposure_spread, 0.04, 0);
}

/* Each bad file gives JM_ERR_USAGE and exactly "FILE:LINE: reason". */
static void expect_error(const char *text, const char *reason)
{
    jm_config c;
    jm_config_init(&c);
    jm_test_write(path, text);
    assert_int_equal(jm_config_load(&c, path), JM_ERR_USAGE);
    char want[1024];
    snprintf(want, sizeof want, "%s:%s", path, reason);
    assert_string_equal(jm_last_error(), want);
}

static void test_bad_files(void **s)
{
    (void)s;
    expect_error("[detect]\nmin_area = 10\nfoo = 1\n", "3: unknown key 'detect.foo'");
    expect_error("[detect]\n\nmin_area = -3\n", "3: detect.min_area = -3 is out of range [1, 100000000]");
    expect_error("[detect]\nsaturation_max = abc\n", "2: detect.saturation_max = 'abc' is not a number");
    expect_error("[detect]\nmin_area = 1.5\n", "2: detect.min_area = '1.5' is not an integer");
    expect_error("[detect]\nsaturation_max = nan\n", "2: detect.saturation_max = 'nan' is not a number");
    expect_error("[detector]\nmin_area = 10\n", "2: unknown section [detector]");
    expect_error("min_area = 10\n", "1: key 'min_area' outside a [section]");
    expect_error("[sfm]\ncamera_model = FISHEYE\n",
                 "2: sfm.camera_model = 'FISHEYE' is not one of SIMPLE_PINHOLE|PINHOLE|SIMPLE_RADIAL|RADIAL|OPENCV");
    /* string keys are checked when read, not when their stage runs */
    expect_error("[plane]\ngiven = 1,2\n", "2: plane.given = '1,2': expected nx,ny,nz,d");
    expect_error("[plane]\ngiven = 0,0,0,1\n", "2: plane.given = '0,0,0,1': the normal is zero");
    expect_error("[quadrics]\nfit_frames = 1-x\n", "2: quadrics.fit_frames = '1-x': bad range");
    expect_error("[sfm]\ncamera_params = 500,abc\n", "2: sfm.camera_params = '500,abc': expected comma-separated numbers such as 500,320,240");
    expect_error("[export]\nformats = colmap,ply\n", "2: export.formats: unknown format 'ply' (colmap, nerfstudio, undistorted)");
    expect_error("[sfm]\nsingle_thread = maybe\n", "2: sfm.single_thread = 'maybe' is not a boolean (true/false)");
    expect_error("[detect]\nmin_area = 10\n  20\n",
                 "3: key 'detect.min_area' given twice (an indented line continues the previous value)");
    expect_error("[detect]\nmin_area = 10\nmin_area = 11\n",
                 "3: key 'detect.min_area' given twice (an indented line continues the previous value)");
    expect_error("[detect]\nthis line has no equals sign\n", "2: syntax error (expected 'key = value' or '[section]')");
    expect_error("[detect]\nsaturation_max = 300\n", "2: detect.saturation_max = 300 is out of range [0, 255]");
    /* '#' is not an inline comment in inih: the value is taken whole and rejected */
    expect_error("[detect]\nmin_area = 10 # ten\n", "2: detect.min_area = '10 # ten' is not an integer");
}

static void test_missing_file(void **s)
{
    (void)s;
    jm_config c;
    jm_config_init(&c);
    assert_int_equal(jm_config_load(&c, "/nonexistent/x.ini"), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "/nonexistent/x.ini: cannot open config file");
}

static void test_set_overrides(void **s)
{
    (void)s;
    jm_config c;
    jm_config_init(&c);
    assert_int_equal(jm_config_set(&c, "tracks.min_views=5"), 0);
    assert_int_equal(c.tracks.min_views, 5);
    assert_int_equal(jm_config_set(&c, "quadrics.fit_frames=1-21,25"), 0);
    assert_string_equal(c.quadrics.fit_frames, "1-21,25");
    assert_int_equal(jm_config_set(&c, "tracks.nope=5"), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "--set tracks.nope=5: unknown key 'tracks.nope'");
    assert_int_equal(jm_config_set(&c, "min_views=5"), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "--set min_views=5: expected section.key=value");
    assert_int_equal(jm_config_set(&c, "tracks.min_views=2"), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "--set tracks.min_views=2: tracks.min_views = 2 is out of range [3, 1000000]");
    assert_int_equal(jm_config_set(&c, "tracks.off_frames=2"), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "--set tracks.off_frames=2: retired key: each light's state now weighs every frame's evidence over "
                                         "the sequence (tracks.switch_cost, tracks.absent_weight)");
    assert_int_equal(jm_config_set(&c, "detect.map_exposure=true"), JM_ERR_USAGE);
    assert_string_equal(jm_last_error(), "--set detect.map_exposure=true: retired key: a frame's gain is now read as exposure when it is "
                                         "uniform over the plane (detect.map_exposure_spread)");
}

/* The effective config written to a workspace reads back to the same configuration. */
static void test_write_roundtrip(void **s)
{
    (void)s;
    static char a[65536], b[65536];
    jm_config c, d;
    jm_config_init(&c);
    jm_config_set(&c, "detect.saturation_max=71.123456789012345");
    jm_config_set(&c, "sfm.camera_params=1,2,3");
    jm_config_set(&c, "export.exr=false");
    assert_int_equal(jm_config_write(&c, path), 0);
    jm_config_init(&d);
    assert_int_equal(jm_config_load(&d, path), 0);
    formatted(&c, a, sizeof a);
    formatted(&d, b, sizeof b);
    assert_string_equal(a, b);
    assert_true(d.detect.saturation_max == 71.123456789012345);
    /* per-section text, used for stage hashes, holds only that section */
    int n = jm_config_format(&c, "predict", a, sizeof a);
    assert_int_equal(n, (int)strlen("dilate_px = 0\nsoft_falloff = 0.5\nmasks = binary\n"));
    assert_string_equal(a, "dilate_px = 0\nsoft_falloff = 0.5\nmasks = binary\n");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_default_ini_matches_builtin, setup, teardown),
        cmocka_unit_test_setup_teardown(test_detect_defaults_agree, setup, teardown),
        cmocka_unit_test_setup_teardown(test_presets_load, setup, teardown),
        cmocka_unit_test_setup_teardown(test_good_file_values, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_files, setup, teardown),
        cmocka_unit_test_setup_teardown(test_missing_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_set_overrides, setup, teardown),
        cmocka_unit_test_setup_teardown(test_write_roundtrip, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
