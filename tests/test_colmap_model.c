#include "testutil.h"

#include "io/fs.h"
#include "core/status.h"
#include "sfm/colmap_db.h"
#include "sfm/colmap_model.h"

#include <sqlite3.h>

#include <unistd.h>

static char dir[256];

static int setup(void **s)
{
    (void)s;
    jm_test_tmpdir(dir, sizeof dir);
    return 0;
}
static int teardown(void **s)
{
    (void)s;
    jm_remove_tree(dir);
    return 0;
}

/* Two cameras, three images whose ids do not follow name order, four points with tracks. */
static void make_model(jm_colmap_model *m)
{
    memset(m, 0, sizeof *m);
    m->ncameras = 2;
    m->cameras = calloc(2, sizeof(jm_camera));
    m->cameras[0] = (jm_camera){1, 2, 640, 480, 4, {531.7999999999999, 320, 240, -0.0021}};
    m->cameras[1] = (jm_camera){7, 4, 1920, 1080, 8, {1500.1, 1499.9, 960.5, 540.25, -0.1, 0.01, 1e-4, -2e-4}};
    m->nimages = 3;
    m->images = calloc(3, sizeof(jm_colmap_image));
    const char *names[3] = {"frame_0030.png", "frame_0029.png", "sub/a.png"};
    unsigned ids[3] = {29, 30, 5};
    for (int i = 0; i < 3; i++) {
        jm_colmap_image *im = &m->images[i];
        im->id = ids[i], im->camera_id = i == 2 ? 7 : 1, im->name = strdup(names[i]);
        double q[4] = {0.9 + 0.01 * i, 0.1, -0.2 * i, 0.3}, n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        for (int k = 0; k < 4; k++) im->q[k] = q[k] / n;
        im->t[0] = 0.1 * i, im->t[1] = -1.0 / 3.0, im->t[2] = 2.5;
        im->npoints2d = (size_t)i; /* 0, 1 and 2 points: the first has an EMPTY points line */
        im->points2d = calloc(3, sizeof(jm_point2d));
        for (int k = 0; k < i; k++) im->points2d[k] = (jm_point2d){100.25 + k, 200.5 - k, k ? -1 : 3};
    }
    m->npoints = 4;
    m->points = calloc(4, sizeof(jm_colmap_point));
    for (int i = 0; i < 4; i++) {
        jm_colmap_point *p = &m->points[i];
        p->id = i + 1, p->xyz[0] = 0.1 * i, p->xyz[1] = 1e-17, p->xyz[2] = -3.25;
        p->rgb[0] = (unsigned char)(10 * i), p->rgb[1] = 200, p->rgb[2] = 255;
        p->error = 0.4 + i;
        p->track_len = (size_t)(i % 3);
        p->track = calloc(4, sizeof(unsigned));
        for (size_t k = 0; k < p->track_len; k++) p->track[2 * k] = 30, p->track[2 * k + 1] = 0;
    }
}

static void expect_equal(const jm_colmap_model *a, const jm_colmap_model *b)
{
    assert_int_equal(a->ncameras, b->ncameras);
    for (size_t i = 0; i < a->ncameras; i++) assert_memory_equal(&a->cameras[i], &b->cameras[i], sizeof(jm_camera));
    assert_int_equal(a->nimages, b->nimages);
    for (size_t i = 0; i < a->nimages; i++) {
        const jm_colmap_image *x = &a->images[i], *y = &b->images[i];
        assert_int_equal(x->id, y->id);
        assert_int_equal(x->camera_id, y->camera_id);
        assert_string_equal(x->name, y->name);
        assert_memory_equal(x->q, y->q, sizeof x->q);
        assert_memory_equal(x->t, y->t, sizeof x->t);
        assert_int_equal(x->npoints2d, y->npoints2d);
        if (x->npoints2d) assert_memory_equal(x->points2d, y->points2d, x->npoints2d * sizeof(jm_point2d));
    }
    assert_int_equal(a->npoints, b->npoints);
    for (size_t i = 0; i < a->npoints; i++) {
        const jm_colmap_point *x = &a->points[i], *y = &b->points[i];
        assert_true(x->id == y->id);
        assert_memory_equal(x->xyz, y->xyz, sizeof x->xyz);
        assert_memory_equal(x->rgb, y->rgb, 3);
        assert_true(x->error == y->error);
        assert_int_equal(x->track_len, y->track_len);
        if (x->track_len) assert_memory_equal(x->track, y->track, 2 * x->track_len * sizeof(unsigned));
    }
}

static void test_text_roundtrip_exact(void **s)
{
    (void)s;
    jm_colmap_model m, r;
    make_model(&m);
    assert_int_equal(jm_colmap_write_text(dir, &m), 0);
    assert_int_equal(jm_colmap_read(dir, &r), 0);
    expect_equal(&m, &r);
    /* join on NAME: id 30 is frame_0029 */
    const jm_colmap_image *im = jm_colmap_image_by_name(&r, "frame_0029.png");
    assert_non_null(im);
    assert_int_equal(im->id, 30);
    assert_null(jm_colmap_image_by_name(&r, "frame_0031.png"));
    assert_int_equal(jm_colmap_camera_by_id(&r, 7)->model, 4);
    jm_colmap_free(&m);
    jm_colmap_free(&r);
}

static void test_binary_roundtrip_exact_and_preferred(void **s)
{
    (void)s;
    jm_colmap_model m, r;
    make_model(&m);
    assert_int_equal(jm_colmap_write_binary(dir, &m), 0);
    /* a stale text model beside it is ignored when all three .bin exist */
    char p[512];
    snprintf(p, sizeof p, "%s/cameras.txt", dir);
    jm_test_write(p, "garbage\n");
    assert_int_equal(jm_colmap_read(dir, &r), 0);
    expect_equal(&m, &r);
    jm_colmap_free(&r);
    /* size on disk: the documented packed record sizes */
    char *data;
    size_t len;
    snprintf(p, sizeof p, "%s/points3D.bin", dir);
    assert_int_equal(jm_read_file(p, &data, &len), 0);
    free(data);
    assert_int_equal(len, 8 + 4 * 51 + 8 * (0 + 1 + 2 + 0));
    jm_colmap_free(&m);
}

/* jm_colmap_read_poses, text and binary: the same cameras, ids, names and poses, no 2D points
 * and no points3D. */
static void test_read_poses(void **s)
{
    (void)s;
    jm_colmap_model m, r;
    make_model(&m);
    for (int bin = 0; bin < 2; bin++) {
        jm_remove_tree(dir);
        jm_mkdir_p(dir);
        assert_int_equal(bin ? jm_colmap_write_binary(dir, &m) : jm_colmap_write_text(dir, &m), 0);
        assert_int_equal(jm_colmap_read_poses(dir, &r), 0);
        assert_int_equal(r.ncameras, m.ncameras);
        for (size_t i = 0; i < m.ncameras; i++) assert_memory_equal(&r.cameras[i], &m.cameras[i], sizeof(jm_camera));
        assert_int_equal(r.nimages, m.nimages);
        for (size_t i = 0; i < m.nimages; i++) {
            assert_true(r.images[i].id == m.images[i].id && r.images[i].camera_id == m.images[i].camera_id);
            assert_string_equal(r.images[i].name, m.images[i].name);
            assert_memory_equal(r.images[i].q, m.images[i].q, sizeof m.images[i].q);
            assert_memory_equal(r.images[i].t, m.images[i].t, sizeof m.images[i].t);
            assert_true(r.images[i].npoints2d == 0 && r.images[i].points2d == NULL);
        }
        assert_true(r.npoints == 0 && r.points == NULL);
        jm_colmap_free(&r);
    }
    jm_colmap_free(&m);
}

static void put_file(const char *file, const char *content, size_t len)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, file);
    FILE *f = fopen(p, "wb");
    fwrite(content, 1, len, f);
    fclose(f);
}

static void expect_read_error(const char *file, const char *content, size_t len, const char *want)
{
    char msg[1024];
    put_file(file, content, len);
    jm_colmap_model r;
    assert_int_equal(jm_colmap_read(dir, &r), JM_ERR_INPUT);
    snprintf(msg, sizeof msg, want, dir);
    assert_string_equal(jm_last_error(), msg);
}

static void test_corrupt_text(void **s)
{
    (void)s;
    jm_colmap_model m;
    make_model(&m);
    assert_int_equal(jm_colmap_write_text(dir, &m), 0);
    jm_colmap_free(&m);
    expect_read_error("cameras.txt", "1 OPENCV_FISHEYE 640 480 1 2 3 4 5 6 7 8\n", 40,
                      "%s/cameras.txt:1: camera 1: unsupported camera model OPENCV_FISHEYE (jolimas handles SIMPLE_PINHOLE, "
                      "PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV)");
    expect_read_error("cameras.txt", "# c\n1 PINHOLE 640 480 500 500 320\n", 33, "%s/cameras.txt:2: camera 1: PINHOLE needs 4 parameters");
    expect_read_error("cameras.txt", "1 WEIRD 640 480 1\n", 18, "%s/cameras.txt:1: camera 1: unknown camera model WEIRD");
    expect_read_error("cameras.txt", "1 SIMPLE_RADIAL 640 480 nan 320 240 0\n", 38, "%s/cameras.txt:1: camera 1: parameter 1 is not finite");
    const char cams[] = "1 SIMPLE_RADIAL 640 480 500 320 240 0\n7 SIMPLE_RADIAL 640 480 500 320 240 0\n";
    put_file("cameras.txt", cams, sizeof cams - 1);
    jm_colmap_model r;
    assert_int_equal(jm_colmap_read(dir, &r), 0);
    jm_colmap_free(&r);
}

static void test_corrupt_images_points(void **s)
{
    (void)s;
    jm_colmap_model m, r;
    make_model(&m);
    assert_int_equal(jm_colmap_write_text(dir, &m), 0);
    jm_colmap_free(&m);
    const char nan[] = "1 nan 0 0 0 0 0 1 1 a.png\n\n";
    expect_read_error("images.txt", nan, sizeof nan - 1, "%s/images.txt:1: image 1 'a.png': pose is not finite or the quaternion is zero");
    const char cam9[] = "1 1 0 0 0 0 0 1 9 a.png\n\n";
    expect_read_error("images.txt", cam9, sizeof cam9 - 1, "%s/images.txt: image 1 'a.png' refers to camera 9, which cameras.txt lacks");
    const char space[] = "1 1 0 0 0 0 0 1 1 my photo.png\n\n";
    expect_read_error("images.txt", space, sizeof space - 1, "%s/images.txt:1: image 1: name with spaces or extra fields ('my ...')");
    const char ok[] = "1 1 0 0 0 0 0 1 1 a.png\n10 20 -1\n";
    const char track[] = "1 0 0 0 1 2 3 0.5 77 0\n";
    char p[512];
    snprintf(p, sizeof p, "%s/images.txt", dir);
    jm_test_write(p, ok);
    expect_read_error("points3D.txt", track, sizeof track - 1, "%s/points3D.txt: point 1: track names image 77, which images.txt lacks");
    snprintf(p, sizeof p, "%s/points3D.txt", dir);
    unlink(p);
    assert_int_equal(jm_colmap_read(dir, &r), JM_ERR_INPUT);
    char want[600];
    snprintf(want, sizeof want, "%s: not a COLMAP model (no points3D.bin or points3D.txt)", dir);
    assert_string_equal(jm_last_error(), want);
}

static void test_corrupt_binary(void **s)
{
    (void)s;
    jm_colmap_model m;
    make_model(&m);
    assert_int_equal(jm_colmap_write_binary(dir, &m), 0);
    jm_colmap_free(&m);
    char p[512], *data;
    size_t len;
    snprintf(p, sizeof p, "%s/images.bin", dir);
    assert_int_equal(jm_read_file(p, &data, &len), 0);
    /* truncated: counts are checked against the bytes left before anything is allocated */
    expect_read_error("images.bin", data, 120, "%s/images.bin: image count 3 exceeds the file size");
    expect_read_error("images.bin", data, len - 10, "%s/images.bin: image 5: 2D point count 2 exceeds the file size");
    char nonul[8 + 64 + 10] = {1};
    memset(nonul + 8 + 64, 'a', 10); /* a name without its NUL */
    expect_read_error("images.bin", nonul, sizeof nonul, "%s/images.bin: truncated (image name at byte 72)");
    /* a huge count is rejected before allocating */
    char huge[16] = {(char)0xff, (char)0xff, (char)0xff, (char)0xff, (char)0xff, (char)0xff, 0, 0};
    expect_read_error("images.bin", huge, 16, "%s/images.bin: image count 281474976710655 exceeds the file size");
    expect_read_error("images.bin", data, 0, "%s/images.bin: truncated (image count at byte 0)");
    /* trailing bytes */
    char *more = malloc(len + 3);
    memcpy(more, data, len);
    memset(more + len, 0, 3);
    expect_read_error("images.bin", more, len + 3, "%s/images.bin: 3 bytes of trailing data");
    free(more);
    /* restore, then break cameras.bin with an unknown model id */
    put_file("images.bin", data, len);
    free(data);
    snprintf(p, sizeof p, "%s/cameras.bin", dir);
    assert_int_equal(jm_read_file(p, &data, &len), 0);
    data[12] = 99;
    expect_read_error("cameras.bin", data, len, "%s/cameras.bin: camera 1: unknown camera model id 99 (cannot read further)");
    free(data);
}

/* jm_colmap_db_renumber on a database laid out as COLMAP 3.8 makes it (its CHECK on ids
 * included): images numbered in the order COLMAP's threads finished become 1..n in name order,
 * their keypoints and descriptors with them; a second call changes nothing. */
static void test_db_renumber(void **s)
{
    (void)s;
    char p[600];
    snprintf(p, sizeof p, "%s/database.db", dir);
    sqlite3 *h;
    assert_int_equal(sqlite3_open(p, &h), SQLITE_OK);
    const char *sql = "CREATE TABLE images (image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, name TEXT NOT NULL UNIQUE, camera_id INTEGER NOT NULL,"
                      " CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647));"
                      "CREATE TABLE keypoints (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB);"
                      "CREATE TABLE descriptors (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB);"
                      "CREATE TABLE two_view_geometries (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB, config INTEGER);"
                      "INSERT INTO images VALUES (1, 'c.png', 1), (2, 'a.png', 1), (3, 'b.png', 1);"
                      "INSERT INTO keypoints VALUES (1, 30, 2, NULL), (2, 10, 2, NULL), (3, 20, 2, NULL);"
                      "INSERT INTO descriptors VALUES (1, 30, 128, NULL), (2, 10, 128, NULL), (3, 20, 128, NULL);";
    assert_int_equal(sqlite3_exec(h, sql, NULL, NULL, NULL), SQLITE_OK);
    sqlite3_close(h);
    for (int pass = 0; pass < 2; pass++) {
        assert_int_equal(jm_colmap_db_renumber(p), JM_OK);
        assert_int_equal(sqlite3_open(p, &h), SQLITE_OK);
        sqlite3_stmt *q;
        assert_int_equal(sqlite3_prepare_v2(h, "SELECT i.image_id, i.name, k.rows, d.rows FROM images i JOIN keypoints k USING (image_id) "
                                               "JOIN descriptors d USING (image_id) ORDER BY i.image_id", -1, &q, NULL), SQLITE_OK);
        static const char *const names[] = {"a.png", "b.png", "c.png"};
        for (int k = 0; k < 3; k++) {
            assert_int_equal(sqlite3_step(q), SQLITE_ROW);
            assert_int_equal(sqlite3_column_int(q, 0), k + 1);
            assert_string_equal((const char *)sqlite3_column_text(q, 1), names[k]);
            assert_int_equal(sqlite3_column_int(q, 2), 10 * (k + 1));
            assert_int_equal(sqlite3_column_int(q, 3), 10 * (k + 1));
        }
        assert_int_equal(sqlite3_step(q), SQLITE_DONE);
        sqlite3_finalize(q);
        sqlite3_close(h);
    }
    /* no database: nothing to do; a file that is no database: COLMAP's error */
    snprintf(p, sizeof p, "%s/none.db", dir);
    assert_int_equal(jm_colmap_db_renumber(p), JM_OK);
    snprintf(p, sizeof p, "%s/junk.db", dir);
    jm_test_write(p, "not a database, not at all, no, not sqlite");
    assert_int_equal(jm_colmap_db_renumber(p), JM_ERR_COLMAP);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_text_roundtrip_exact, setup, teardown),
        cmocka_unit_test_setup_teardown(test_binary_roundtrip_exact_and_preferred, setup, teardown),
        cmocka_unit_test_setup_teardown(test_read_poses, setup, teardown),
        cmocka_unit_test_setup_teardown(test_corrupt_text, setup, teardown),
        cmocka_unit_test_setup_teardown(test_corrupt_images_points, setup, teardown),
        cmocka_unit_test_setup_teardown(test_corrupt_binary, setup, teardown),
        cmocka_unit_test_setup_teardown(test_db_renumber, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
