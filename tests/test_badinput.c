/* Bad inputs through the real jolimas executable: each gives its documented exit code, exactly
 * one error line that names the file (and frame) and the reason, and leaves no partial output. */
#include "testutil.h"

#include "io/cv.h"
#include "io/fs.h"
#include "core/rng.h"
#include "core/status.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static char tmp[256], ws[512], err[16384];

static int run(const char *env, const char *args)
{
    char a[4096];
    snprintf(a, sizeof a, "%s -q", args);
    return jm_test_jolimas(tmp, env, a, err, sizeof err);
}

static void images(const char *dir, int n, int w, int h)
{
    jm_mkdir_p(dir);
    jm_rng r;
    jm_rng_seed(&r, 1);
    for (int i = 0; i < n; i++) {
        jm_image im;
        jm_image_alloc(&im, w, h, 3);
        for (size_t q = 0; q < (size_t)w * h * 3; q++) im.data[q] = (unsigned char)jm_rng_below(&r, 256);
        char p[1024];
        snprintf(p, sizeof p, "%s/img_%02d.png", dir, i + 1);
        jm_image_write(p, &im);
        jm_image_free(&im);
    }
}

static void put(const char *path, const void *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (n) fwrite(data, 1, n, f);
    fclose(f);
}

/* exit code, one error line containing every needle, nothing left of the failed stage */
static void expect(const char *env, const char *args, int code, const char *n1, const char *n2, const char *const *absent)
{
    int rc = run(env, args);
    if (rc != code) fail_msg("jolimas %s: exit %d, expected %d; stderr: %s", args, rc, code, err);
    /* warnings may come first; the error is one line, the last */
    const char *e = strstr(err, "jolimas: error: "), *nl = e ? strchr(e, '\n') : NULL;
    if (!e || (e != err && e[-1] != '\n') || !nl || nl[1] || strstr(e + 1, "jolimas: error: "))
        fail_msg("jolimas %s: not one error line: %s", args, err);
    for (const char *l = err; l < e; l = strchr(l, '\n') + 1)
        if (strncmp(l, "jolimas: warning: ", 18)) fail_msg("jolimas %s: stray output before the error: %s", args, err);
    if (n1 && !strstr(err, n1)) fail_msg("jolimas %s: '%s' missing in: %s", args, n1, err);
    if (n2 && !strstr(err, n2)) fail_msg("jolimas %s: '%s' missing in: %s", args, n2, err);
    for (const char *const *a = absent; a && *a; a++) {
        char p[1024];
        snprintf(p, sizeof p, "%s/%s", ws, *a);
        if (jm_is_file(p) || jm_is_dir(p)) fail_msg("jolimas %s: partial output %s left behind", args, *a);
    }
}

static const char *const FRAMES_OUT[] = {"images", "frames.json", NULL};
static const char *const SFM_OUT[] = {"sparse", "sfm", NULL};
static const char *const PLANE_OUT[] = {"plane.json", NULL};
static const char *const ALL[] = {"images", "config.ini", "manifest.json", NULL};

static int setup(void **s)
{
    (void)s;
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    return 0;
}
static int teardown(void **s)
{
    (void)s;
    jm_remove_tree(tmp);
    return 0;
}

static void test_bad_images_and_videos(void **s)
{
    (void)s;
    char d[512], p[1024], a[2048];
    /* 1-2: zero-byte PNG and JPEG among good images */
    snprintf(d, sizeof d, "%s/zero", tmp);
    images(d, 3, 64, 48);
    snprintf(p, sizeof p, "%s/img_00.png", d);
    put(p, "", 0);
    snprintf(a, sizeof a, "run %s -o %s", d, ws);
    expect(NULL, a, 3, p, "empty file", FRAMES_OUT);
    unlink(p);
    snprintf(p, sizeof p, "%s/img_00.jpg", d);
    put(p, "", 0);
    expect(NULL, a, 3, p, "empty file", FRAMES_OUT);
    unlink(p);
    /* 3: truncated PNG */
    char *data;
    size_t len;
    snprintf(p, sizeof p, "%s/img_01.png", d);
    jm_read_file(p, &data, &len);
    snprintf(p, sizeof p, "%s/img_00.png", d);
    put(p, data, len / 3);
    free(data);
    expect(NULL, a, 3, p, "truncated PNG (no IEND chunk)", FRAMES_OUT);
    unlink(p);
    /* 3b: truncated JPEG (libjpeg would decode half of it) */
    {
        jm_image j;
        jm_image_alloc(&j, 64, 48, 3);
        char jp[1024];
        snprintf(jp, sizeof jp, "%s/full.jpg", tmp);
        jm_image_write(jp, &j);
        jm_image_free(&j);
        char *jd;
        size_t jl;
        jm_read_file(jp, &jd, &jl);
        snprintf(jp, sizeof jp, "%s/img_00.jpg", d);
        put(jp, jd, jl / 2);
        free(jd);
        expect(NULL, a, 3, jp, "truncated JPEG (no end-of-image marker)", FRAMES_OUT);
        unlink(jp);
    }
    /* 4: a PNG whose header declares 100000 x 100000 pixels: refused before decoding */
    unsigned char huge[33] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R', 0, 1, 0x86, 0xa0, 0, 1, 0x86, 0xa0, 8, 2};
    put(p, huge, sizeof huge);
    expect(NULL, a, 3, p, "100000x100000, larger than frames.max_dim = 8192", FRAMES_OUT);
    unlink(p);
    /* 5: mixed sizes (the frame is named) */
    snprintf(d, sizeof d, "%s/mixed", tmp);
    images(d, 3, 64, 48);
    jm_image im;
    jm_image_alloc(&im, 80, 48, 3);
    snprintf(p, sizeof p, "%s/img_09.png", d);
    jm_image_write(p, &im);
    jm_image_free(&im);
    snprintf(a, sizeof a, "run %s -o %s", d, ws);
    expect(NULL, a, 3, p, "frame 4 is 80x48 but the first image is 64x48", FRAMES_OUT);
    /* 6-7: empty folder, too few images */
    snprintf(d, sizeof d, "%s/empty", tmp);
    jm_mkdir_p(d);
    snprintf(a, sizeof a, "run %s -o %s", d, ws);
    expect(NULL, a, 3, d, "no images (png, jpg, tiff) in the folder", FRAMES_OUT);
    snprintf(d, sizeof d, "%s/two", tmp);
    images(d, 2, 64, 48);
    snprintf(a, sizeof a, "run %s -o %s", d, ws);
    expect(NULL, a, 3, d, "2 images; jolimas needs at least 3", FRAMES_OUT);
    /* 8: a name with a space */
    snprintf(d, sizeof d, "%s/space", tmp);
    images(d, 3, 64, 48);
    char q[1024];
    snprintf(p, sizeof p, "%s/img_01.png", d);
    snprintf(q, sizeof q, "%s/my img.png", d);
    rename(p, q);
    snprintf(a, sizeof a, "run %s -o %s", d, ws);
    expect(NULL, a, 3, "my img.png", "names with spaces", FRAMES_OUT);
    /* 51: a name that is not UTF-8 (Latin-1) */
    snprintf(p, sizeof p, "%s/img_\xe9.png", d);
    rename(q, p);
    expect(NULL, a, 3, "img_\xe9.png", "the image name is not UTF-8", FRAMES_OUT);
    /* 9-11: zero-byte, truncated and fake videos */
    snprintf(p, sizeof p, "%s/zero.mp4", tmp);
    put(p, "", 0);
    snprintf(a, sizeof a, "run %s -o %s", p, ws);
    expect(NULL, a, 3, p, "cannot open video", FRAMES_OUT);
    assert_int_equal(jm_read_file(JM_SOURCE_DIR "/samples/sample.mp4", &data, &len), 0);
    snprintf(p, sizeof p, "%s/cut.mp4", tmp);
    put(p, data, 2000);
    free(data);
    snprintf(a, sizeof a, "run %s -o %s", p, ws);
    expect(NULL, a, 3, p, NULL, FRAMES_OUT);
    snprintf(p, sizeof p, "%s/text.mp4", tmp);
    put(p, "this is not a video\n", 20);
    snprintf(a, sizeof a, "run %s -o %s", p, ws);
    expect(NULL, a, 3, p, "cannot open video", FRAMES_OUT);
    /* 52: a video longer than frames.max_frames (the same limit as for image folders) */
    snprintf(a, sizeof a, "run %s/samples/sample.mp4 -o %s --set frames.max_frames=10", JM_SOURCE_DIR, ws);
    expect(NULL, a, 3, "sample.mp4: more than frames.max_frames = 10 video frames", NULL, FRAMES_OUT);
    /* 12-13: missing input, not a video: refused before the workspace is created */
    jm_remove_tree(ws);
    snprintf(a, sizeof a, "run %s/nothing -o %s", tmp, ws);
    expect(NULL, a, 3, "nothing", "no such file or folder", ALL);
    snprintf(p, sizeof p, "%s/notes.txt", tmp);
    put(p, "x", 1);
    snprintf(a, sizeof a, "run %s -o %s", p, ws);
    expect(NULL, a, 3, p, "not a video", ALL);
}

/* A minimal COLMAP text model of the three images img_01..03. */
static void model(const char *dir, const char *cams, const char *imgs, const char *pts)
{
    char p[1024];
    jm_mkdir_p(dir);
    snprintf(p, sizeof p, "%s/cameras.txt", dir);
    if (cams) put(p, cams, strlen(cams));
    snprintf(p, sizeof p, "%s/images.txt", dir);
    if (imgs) put(p, imgs, strlen(imgs));
    snprintf(p, sizeof p, "%s/points3D.txt", dir);
    if (pts) put(p, pts, strlen(pts));
}

static const char CAMS[] = "1 PINHOLE 64 48 50 50 32 24\n";
static const char IMGS[] = "1 1 0 0 0 0 0 2 1 img_01.png\n\n2 1 0 0 0 0.1 0 2 1 img_02.png\n\n3 1 0 0 0 0.2 0 2 1 img_03.png\n\n";

static void test_bad_models(void **s)
{
    (void)s;
    char d[512], m[512], a[2048], p[1024];
    snprintf(d, sizeof d, "%s/imgs", tmp);
    images(d, 3, 64, 48);
    snprintf(m, sizeof m, "%s/model", tmp);
    snprintf(a, sizeof a, "run %s --colmap %s -o %s", d, m, ws);
    /* 14: no such folder (checked before anything is written) */
    jm_remove_tree(ws);
    char bad[2048];
    snprintf(bad, sizeof bad, "run %s --colmap %s/none -o %s", d, tmp, ws);
    expect(NULL, bad, 3, "/none", "--colmap: no such folder", ALL);
    /* 15: no model files */
    jm_mkdir_p(m);
    expect(NULL, a, 3, m, "not a COLMAP model (no cameras.bin or cameras.txt)", SFM_OUT);
    /* 16: unknown camera model */
    model(m, "1 OPENCV_FISHEYE 64 48 1 2 3 4 5 6 7 8\n", IMGS, "");
    snprintf(p, sizeof p, "%s/cameras.txt:1", m);
    expect(NULL, a, 3, p, "unsupported camera model OPENCV_FISHEYE", SFM_OUT);
    /* 17: NaN pose */
    model(m, CAMS, "1 nan 0 0 0 0 0 2 1 img_01.png\n\n", "");
    snprintf(p, sizeof p, "%s/images.txt:1", m);
    expect(NULL, a, 3, p, "pose is not finite", SFM_OUT);
    /* 18: image refers to a missing camera */
    model(m, CAMS, "1 1 0 0 0 0 0 2 5 img_01.png\n\n", "");
    expect(NULL, a, 3, "images.txt", "refers to camera 5, which cameras.txt lacks", SFM_OUT);
    /* 19: track names a missing image */
    model(m, CAMS, IMGS, "1 0 0 0 1 2 3 0.5 9 0\n");
    expect(NULL, a, 3, "points3D.txt", "track names image 9, which images.txt lacks", SFM_OUT);
    /* 20: points3D missing */
    snprintf(p, sizeof p, "%s/points3D.txt", m);
    unlink(p);
    expect(NULL, a, 3, m, "no points3D.bin or points3D.txt", SFM_OUT);
    /* 21: names that match no frame */
    model(m, CAMS, "1 1 0 0 0 0 0 2 1 other.png\n\n", "");
    expect(NULL, a, 3, "only 0 of 3 frames are registered", m, SFM_OUT);
    /* 22: truncated binary model */
    snprintf(p, sizeof p, "%s/cameras.txt", m);
    unlink(p);
    snprintf(p, sizeof p, "%s/images.txt", m);
    unlink(p);
    snprintf(p, sizeof p, "%s/points3D.txt", m);
    unlink(p);
    static const char *const bins[3] = {"cameras.bin", "images.bin", "points3D.bin"};
    unsigned char cb[8 + 24 + 32] = {1, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 64, 0, 0, 0, 0, 0, 0, 0, 48};
    for (int k = 0; k < 3; k++) {
        snprintf(p, sizeof p, "%s/%s", m, bins[k]);
        put(p, k == 0 ? (const char *)cb : "\0\0\0\0\0\0\0\0", k == 0 ? 40 : 8);
    }
    snprintf(p, sizeof p, "%s/cameras.bin", m);
    expect(NULL, a, 3, p, "truncated (camera parameters at byte 32)", SFM_OUT);
    /* 23: no 3D points and no given plane */
    model(m, CAMS, IMGS, "");
    for (int k = 0; k < 3; k++) {
        snprintf(p, sizeof p, "%s/%s", m, bins[k]);
        unlink(p);
    }
    expect(NULL, a, 5, "no 3D points", "plane.given", PLANE_OUT);
    /* 24: points with no plane in them */
    char pts[20000] = "";
    jm_rng r;
    jm_rng_seed(&r, 3);
    for (int i = 0; i < 200; i++) {
        char line[128];
        snprintf(line, sizeof line, "%d %f %f %f 1 2 3 0.5\n", i + 1, 20 * jm_rng_uniform(&r), 20 * jm_rng_uniform(&r), 5 + 20 * jm_rng_uniform(&r));
        strcat(pts, line);
    }
    model(m, CAMS, IMGS, pts);
    expect(NULL, a, 5, "no plane has enough support", "sparse", PLANE_OUT);
}

static void test_bad_config_and_outputs(void **s)
{
    (void)s;
    char d[512], a[2048], ini[512], want[1024];
    snprintf(d, sizeof d, "%s/imgs", tmp);
    images(d, 3, 64, 48);
    /* 25-29: config errors (nothing is created) */
    snprintf(ini, sizeof ini, "%s/c.ini", tmp);
    jm_test_write(ini, "[detect]\nmin_area = 5\nnot_a_key = 1\n");
    snprintf(a, sizeof a, "run %s -o %s -c %s", d, ws, ini);
    snprintf(want, sizeof want, "%s:3: unknown key 'detect.not_a_key'", ini);
    expect(NULL, a, 2, want, NULL, ALL);
    jm_test_write(ini, "[frames]\ntarget_count = 1\n");
    snprintf(want, sizeof want, "%s:2: frames.target_count = 1 is out of range [3, 100000]", ini);
    expect(NULL, a, 2, want, NULL, ALL);
    snprintf(a, sizeof a, "run %s -o %s --set detect.min_area", d, ws);
    expect(NULL, a, 2, "--set detect.min_area: expected section.key=value", NULL, ALL);
    snprintf(a, sizeof a, "run %s -o %s -c %s/missing.ini", d, ws, tmp);
    expect(NULL, a, 2, "missing.ini: cannot open config file", NULL, ALL);
    /* a malformed plane, an unknown export format: refused when the configuration is read,
     * before any stage runs */
    char m[512];
    snprintf(m, sizeof m, "%s/model", tmp);
    model(m, CAMS, IMGS, "");
    snprintf(a, sizeof a, "run %s --colmap %s -o %s --set plane.given=1,2", d, m, ws);
    expect(NULL, a, 2, "plane.given = '1,2': expected nx,ny,nz,d", NULL, ALL);
    jm_remove_tree(ws);
    snprintf(a, sizeof a, "run %s --colmap %s -o %s --set plane.given=0,0,-1,2 --set export.formats=colmap,ply", d, m, ws);
    expect(NULL, a, 2, "export.formats: unknown format 'ply' (colmap, nerfstudio, undistorted)", NULL, ALL);
    jm_remove_tree(ws);
    /* 30: the output is a file: a usage error (exit 2, issue 39: it was an I/O error, 6) */
    char f[512];
    snprintf(f, sizeof f, "%s/afile", tmp);
    jm_test_write(f, "x");
    snprintf(a, sizeof a, "run %s -o %s", d, f);
    expect(NULL, a, 2, f, "exists and is not a folder; give -o a folder", NULL);
    /* 31: an output folder that cannot be created */
    snprintf(a, sizeof a, "run %s -o /proc/jolimas-ws", d);
    expect(NULL, a, 6, "/proc/jolimas-ws", "cannot create folder", NULL);
    /* 32: colmap missing from PATH (the frames stage's outputs stay: it succeeded) */
    char env[600];
    snprintf(a, sizeof a, "run %s -o %s", d, ws);
    expect("PATH=/nonexistent", a, 4, "colmap: not found on PATH", NULL, SFM_OUT);
    /* 33: colmap failing: the message names the log, which is kept */
    char bin[512], script[600];
    snprintf(bin, sizeof bin, "%s/bin", tmp);
    jm_mkdir_p(bin);
    snprintf(script, sizeof script, "%s/colmap", bin);
    jm_test_write(script, "#!/bin/sh\nif [ \"$1\" = help ]; then echo 'COLMAP 3.8 -- Structure-from-Motion'; exit 0; fi\n"
                          "echo 'F1212 something broke'; exit 1\n");
    chmod(script, 0755);
    snprintf(env, sizeof env, "PATH=%s:/usr/bin:/bin", bin);
    char logp[600];
    snprintf(logp, sizeof logp, "%s/logs/colmap.log", ws);
    expect(env, a, 4, "colmap feature_extractor failed (exit 1)", "something broke", SFM_OUT);
    assert_true(jm_is_file(logp));
    assert_non_null(strstr(err, logp));
}

/* 37-50 (51 is with the names above): jolimas never removes or replaces what it did not write, never writes where an input
 * lies, and writes a workspace from one process at a time. Each refusal is exit 2 and touches
 * nothing (every byte of the folders involved is compared). */
static void test_foreign_folders(void **s)
{
    (void)s;
    char proj[512], photos[512], other[512], m[512], a[4096], want[4096], p[1024];
    snprintf(proj, sizeof proj, "%s/project", tmp);
    snprintf(photos, sizeof photos, "%s/images", proj);
    snprintf(other, sizeof other, "%s/other", tmp);
    images(photos, 3, 64, 48);
    images(other, 3, 64, 48);
    char *before = jm_test_tree_state(proj);
    /* 37: the COLMAP project layout, -o the project: the photos are in what frames writes */
    snprintf(a, sizeof a, "run %s -o %s --until frames", photos, proj);
    snprintf(want, sizeof want, "%s: INPUT lies in %s, which jolimas rewrites; give -o a folder that does not hold it", photos, photos);
    expect(NULL, a, 2, want, NULL, NULL);
    assert_tree_unchanged(proj, before);
    /* 38: other photos into that project: its images/ is not jolimas's */
    snprintf(a, sizeof a, "run %s -o %s --until frames", other, proj);
    snprintf(want, sizeof want, "%s: not empty (images) and not a jolimas workspace (no manifest.json); give -o a new folder, or --adopt", proj);
    expect(NULL, a, 2, want, NULL, NULL);
    assert_tree_unchanged(proj, before);
    /* 39: the user's own COLMAP model and dense/ in the project, given as --colmap */
    free(before);
    snprintf(m, sizeof m, "%s/sparse/0", proj);
    jm_mkdir_p(m);
    model(m, CAMS, IMGS, "");
    snprintf(p, sizeof p, "%s/dense/stereo", proj);
    jm_mkdir_p(p);
    snprintf(p, sizeof p, "%s/dense/stereo/patch-match.cfg", proj);
    put(p, "img_01.png\n__auto__, 20\n", 25);
    before = jm_test_tree_state(proj);
    snprintf(a, sizeof a, "run %s --colmap %s -o %s", other, m, proj);
    snprintf(want, sizeof want, "%s: --colmap lies in %s/sparse, which jolimas rewrites", m, proj);
    expect(NULL, a, 2, want, NULL, NULL);
    assert_tree_unchanged(proj, before);
    /* 40: --adopt writes beside what is there, but refuses up front to replace dense/ (an output
     * of export): no manifest, lock or config is left behind */
    char cap[512];
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    images(cap, 3, 64, 48); /* photos beside the adopted workspace's entries */
    snprintf(p, sizeof p, "%s/dense", cap);
    jm_mkdir_p(p);
    snprintf(p, sizeof p, "%s/dense/fused.ply", cap);
    put(p, "ply\n", 4);
    char *cbefore = jm_test_tree_state(cap);
    snprintf(a, sizeof a, "run %s --colmap %s -o %s --adopt --set plane.given=0,0,-1,2", cap, m, cap);
    snprintf(want, sizeof want, "%s/dense: jolimas did not write it and will not replace it; move it away or give -o a new folder", cap);
    expect(NULL, a, 2, want, NULL, NULL);
    assert_tree_unchanged(cap, cbefore);
    /* 41: --adopt and a root file a workspace owns */
    unlink(p);
    snprintf(p, sizeof p, "%s/dense", cap);
    rmdir(p);
    snprintf(p, sizeof p, "%s/config.ini", cap);
    put(p, "[mine]\n", 7);
    free(cbefore);
    cbefore = jm_test_tree_state(cap);
    snprintf(want, sizeof want, "%s: --adopt: config.ini exists and jolimas did not write it", cap);
    expect(NULL, a, 2, want, NULL, NULL);
    assert_tree_unchanged(cap, cbefore);
    /* ... and without them it runs, and a forced re-run keeps the photos */
    unlink(p);
    assert_int_equal(run(NULL, a), 0);
    snprintf(a, sizeof a, "run %s --colmap %s -o %s --force --set plane.given=0,0,-1,2", cap, m, cap);
    assert_int_equal(run(NULL, a), 0);
    free(cbefore);
    for (int i = 1; i <= 3; i++) { /* images() makes the same bytes for every folder */
        char q[1024], *x, *y;
        size_t nx, ny;
        snprintf(p, sizeof p, "%s/img_%02d.png", cap, i);
        snprintf(q, sizeof q, "%s/img_%02d.png", other, i);
        assert_int_equal(jm_read_file(p, &x, &nx), 0);
        assert_int_equal(jm_read_file(q, &y, &ny), 0);
        assert_true(nx == ny && !memcmp(x, y, nx));
        free(x), free(y);
    }
    /* 42: a config file inside what a workspace rewrites */
    char nw[512], ini[600];
    snprintf(nw, sizeof nw, "%s/nw/logs", tmp);
    jm_mkdir_p(nw);
    snprintf(ini, sizeof ini, "%s/my.ini", nw);
    put(ini, "[detect]\nmin_area = 50\n", 23);
    snprintf(a, sizeof a, "run %s -o %s/nw -c %s", other, tmp, ini);
    snprintf(want, sizeof want, "%s: -c lies in %s, which jolimas rewrites", ini, nw);
    expect(NULL, a, 2, want, NULL, NULL);
    assert_true(jm_is_file(ini));
    /* 43: an input reached through a link into the workspace it would be written to */
    char alias[600];
    snprintf(a, sizeof a, "run %s --colmap %s -o %s --until frames", other, m, ws);
    assert_int_equal(run(NULL, a), 0);
    snprintf(alias, sizeof alias, "%s/alias", tmp);
    snprintf(p, sizeof p, "%s/images", ws);
    assert_int_equal(symlink(p, alias), 0);
    snprintf(a, sizeof a, "run %s -o %s --until frames", alias, ws);
    snprintf(want, sizeof want, "INPUT lies in %s/images, which jolimas rewrites", ws);
    expect(NULL, a, 2, want, NULL, NULL);
    /* 44: another process holds the workspace */
    char *wbefore = jm_test_tree_state(ws);
    snprintf(p, sizeof p, "%s/jolimas.lock", ws);
    int fd = open(p, O_RDWR);
    struct flock fl = {.l_type = F_WRLCK, .l_whence = SEEK_SET};
    assert_int_equal(fcntl(fd, F_SETLK, &fl), 0);
    snprintf(a, sizeof a, "run %s --colmap %s -o %s --force", other, m, ws);
    snprintf(want, sizeof want, "%s: in use by another jolimas process (pid %ld); wait for it to end or give -o another folder", ws,
             (long)getpid());
    expect(NULL, a, 2, want, NULL, NULL);
    close(fd);
    assert_tree_unchanged(ws, wbefore);
    free(wbefore);
    /* 45: jolimas detect writing into its input's folder */
    snprintf(p, sizeof p, "%s/img_01.png", other);
    char *obefore = jm_test_tree_state(other);
    snprintf(a, sizeof a, "detect %s -o %s", p, other);
    snprintf(want, sizeof want, "%s: lies in the output folder %s; give -o another folder", p, other);
    expect(NULL, a, 2, want, NULL, NULL);
    /* 46: ... or into someone else's folder */
    snprintf(a, sizeof a, "detect %s -o %s", p, proj);
    snprintf(want, sizeof want, "%s: not empty (", proj);
    expect(NULL, a, 2, want, "not a jolimas workspace", NULL);
    assert_tree_unchanged(proj, before);
    /* 47: a run into a detect folder, and a detect into a run workspace */
    char det[512];
    snprintf(det, sizeof det, "%s/det", tmp);
    snprintf(a, sizeof a, "detect %s -o %s", p, det);
    assert_int_equal(run(NULL, a), 0);
    snprintf(a, sizeof a, "run %s -o %s", other, det);
    snprintf(want, sizeof want, "%s: a folder made by jolimas detect, not by jolimas run; give -o another folder", det);
    expect(NULL, a, 2, want, NULL, NULL);
    snprintf(a, sizeof a, "detect %s -o %s", p, ws);
    snprintf(want, sizeof want, "%s: a folder made by jolimas run, not by jolimas detect; give -o another folder", ws);
    expect(NULL, a, 2, want, NULL, NULL);
    assert_tree_unchanged(other, obefore);
    free(obefore);
    /* 48: eval -o onto a file that is not an eval */
    char user[600], gt[600];
    snprintf(user, sizeof user, "%s/results.json", tmp);
    put(user, "{\"mine\": 1}", 11);
    snprintf(gt, sizeof gt, "%s/gt", tmp);
    jm_mkdir_p(gt);
    snprintf(a, sizeof a, "eval %s %s -o %s", ws, gt, user);
    snprintf(want, sizeof want, "%s: exists and is not a jolimas eval file; give -o another file", user);
    expect(NULL, a, 2, want, NULL, NULL);
    char *data;
    assert_int_equal(jm_read_file(user, &data, NULL), 0);
    assert_string_equal(data, "{\"mine\": 1}");
    free(data);
    /* 49: predict's model inside what the new workspace rewrites */
    char out[512], mdl[600];
    snprintf(out, sizeof out, "%s/out", tmp);
    snprintf(mdl, sizeof mdl, "%s/sfm/model", out);
    jm_mkdir_p(mdl);
    snprintf(p, sizeof p, "%s/lights.json", mdl);
    put(p, "{}", 2);
    snprintf(p, sizeof p, "%s/config.ini", mdl);
    put(p, "", 0);
    snprintf(a, sizeof a, "predict --model %s %s -o %s", mdl, other, out);
    snprintf(want, sizeof want, "%s: --model lies in %s/sfm, which jolimas rewrites", mdl, out);
    expect(NULL, a, 2, want, NULL, NULL);
    assert_true(jm_is_file(p));
    /* 53: a workspace path too long for every entry's path to fit: refused, nothing created */
    char deep[4096];
    int k = snprintf(deep, sizeof deep, "%s", tmp);
    while (k < 3100) k += snprintf(deep + k, sizeof deep - (size_t)k, "/%0200d", 0);
    snprintf(a, sizeof a, "run %s -o %s", other, deep);
    expect(NULL, a, 2, "bytes long; a workspace path may have at most 3072", NULL, NULL);
    snprintf(p, sizeof p, "%s/%0200d", tmp, 0);
    assert_false(jm_is_dir(p));
    /* 50: a file someone put into a finished workspace's masks/ stops a forced re-run */
    snprintf(p, sizeof p, "%s/masks/notes.txt", cap);
    put(p, "mine", 4);
    snprintf(a, sizeof a, "run %s --colmap %s -o %s --force --set plane.given=0,0,-1,2", cap, m, cap);
    snprintf(want, sizeof want, "%s: jolimas did not write it and will not replace it; move it away or give -o a new folder", p);
    expect(NULL, a, 2, want, NULL, NULL);
    assert_true(jm_is_file(p));
    free(before);
}

/* 36: the output disk fills up (a 200 KB tmpfs): I/O error, one line, nothing half-written */
static void test_disk_full(void **s)
{
    (void)s;
    char d[512], m[512], fs[512], a[2048], cmd[1024];
    snprintf(fs, sizeof fs, "%s/tiny", tmp);
    jm_mkdir_p(fs);
    snprintf(cmd, sizeof cmd, "mount -t tmpfs -o size=200k tmpfs %s 2> /dev/null", fs);
    if (system(cmd) != 0) jm_test_skip("cannot mount a small tmpfs here (needs root)");
    snprintf(d, sizeof d, "%s/imgs", tmp);
    images(d, 3, 320, 240);
    snprintf(m, sizeof m, "%s/model", tmp);
    model(m, "1 PINHOLE 320 240 250 250 160 120\n", IMGS, "");
    snprintf(ws, sizeof ws, "%s/ws", fs);
    snprintf(a, sizeof a, "run %s --colmap %s -o %s --set plane.given=0,0,-1,2", d, m, ws);
    static const char *const export_out[] = {"report.json", "exr", "colmap_masks", "overlays", "cleaned", NULL};
    expect(NULL, a, 6, ws, "No space left on device", export_out);
    snprintf(cmd, sizeof cmd, "test -z \"$(find %s -name '*.tmp.*' -o -name 'tmp.*')\"", fs);
    int clean = system(cmd) == 0;
    snprintf(cmd, sizeof cmd, "umount %s", fs);
    assert_int_equal(system(cmd), 0);
    assert_true(clean); /* no temp file left either */
    snprintf(ws, sizeof ws, "%s/ws", tmp);
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_bad_images_and_videos, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_models, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_config_and_outputs, setup, teardown),
        cmocka_unit_test_setup_teardown(test_disk_full, setup, teardown),
        cmocka_unit_test_setup_teardown(test_foreign_folders, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
