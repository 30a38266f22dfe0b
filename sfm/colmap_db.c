#include "colmap_db.h"

#include "../core/status.h"

#include <ctype.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

void jm_colmap_db_free(jm_colmap_db *db)
{
    for (size_t i = 0; i < db->nimages; i++) free(db->images[i].name), free(db->images[i].xy), free(db->images[i].desc);
    for (size_t i = 0; i < db->npairs; i++) free(db->pairs[i].idx);
    free(db->images), free(db->pairs);
    memset(db, 0, sizeof *db);
}

const jm_db_image *jm_colmap_db_image(const jm_colmap_db *db, unsigned id)
{
    for (size_t i = 0; i < db->nimages; i++)
        if (db->images[i].id == id) return &db->images[i];
    return NULL;
}

static jm_db_image *image_mut(jm_colmap_db *db, unsigned id) { return (jm_db_image *)jm_colmap_db_image(db, id); }

/* Runs sql and calls row() for each result row; a failure names the database and the query. */
static int query(sqlite3 *h, const char *path, const char *sql, int (*row)(sqlite3_stmt *, jm_colmap_db *), jm_colmap_db *db)
{
    sqlite3_stmt *q;
    if (sqlite3_prepare_v2(h, sql, -1, &q, NULL) != SQLITE_OK)
        return jm_fail(JM_ERR_COLMAP, "%s: not a COLMAP database (%s)", path, sqlite3_errmsg(h));
    int rc = JM_OK, s;
    while (!rc && (s = sqlite3_step(q)) == SQLITE_ROW) rc = row(q, db);
    if (!rc && s != SQLITE_DONE) rc = jm_fail(JM_ERR_COLMAP, "%s: %s", path, sqlite3_errmsg(h));
    sqlite3_finalize(q);
    return rc;
}

static int image_row(sqlite3_stmt *q, jm_colmap_db *db)
{
    jm_db_image *im = realloc(db->images, (db->nimages + 1) * sizeof *im);
    if (!im) return jm_nomem("colmap database");
    db->images = im;
    im = &db->images[db->nimages];
    memset(im, 0, sizeof *im);
    im->id = (unsigned)sqlite3_column_int64(q, 0);
    const char *name = (const char *)sqlite3_column_text(q, 1);
    if (!(im->name = strdup(name ? name : ""))) return jm_nomem("colmap database");
    db->nimages++;
    return JM_OK;
}

/* A blob of rows x cols values of `size` bytes, checked against its stated shape. */
static const void *blob(sqlite3_stmt *q, int col, size_t rows, size_t cols, size_t size)
{
    const void *b = sqlite3_column_blob(q, col);
    return b && (size_t)sqlite3_column_bytes(q, col) == rows * cols * size ? b : NULL;
}

static int keypoint_row(sqlite3_stmt *q, jm_colmap_db *db)
{
    jm_db_image *im = image_mut(db, (unsigned)sqlite3_column_int64(q, 0));
    size_t rows = (size_t)sqlite3_column_int64(q, 1), cols = (size_t)sqlite3_column_int64(q, 2);
    const float *kp = blob(q, 3, rows, cols, sizeof(float));
    if (!im || (rows && (cols < 2 || !kp))) return jm_fail(JM_ERR_COLMAP, "colmap database: malformed keypoints");
    if (!(im->xy = malloc(2 * sizeof(float) * (rows ? rows : 1)))) return jm_nomem("colmap database");
    for (size_t r = 0; r < rows; r++) im->xy[2 * r] = kp[r * cols], im->xy[2 * r + 1] = kp[r * cols + 1];
    im->nkp = rows;
    return JM_OK;
}

static int descriptor_row(sqlite3_stmt *q, jm_colmap_db *db)
{
    jm_db_image *im = image_mut(db, (unsigned)sqlite3_column_int64(q, 0));
    size_t rows = (size_t)sqlite3_column_int64(q, 1), cols = (size_t)sqlite3_column_int64(q, 2);
    const unsigned char *d = blob(q, 3, rows, cols, 1);
    if (!im || (rows && cols != 128) || rows != im->nkp || (rows && !d)) return jm_fail(JM_ERR_COLMAP, "colmap database: malformed descriptors");
    if (!(im->desc = malloc(128 * (rows ? rows : 1)))) return jm_nomem("colmap database");
    if (rows) memcpy(im->desc, d, 128 * rows);
    return JM_OK;
}

static int pair_row(sqlite3_stmt *q, jm_colmap_db *db)
{
    const long long kMax = 2147483647; /* COLMAP's pair id: a * kMax + b */
    long long id = sqlite3_column_int64(q, 0);
    size_t rows = (size_t)sqlite3_column_int64(q, 1), cols = (size_t)sqlite3_column_int64(q, 2);
    if (!rows) return JM_OK;
    const uint32_t *m = blob(q, 3, rows, cols, sizeof(uint32_t));
    if (cols != 2 || !m) return jm_fail(JM_ERR_COLMAP, "colmap database: malformed matches");
    jm_db_pair *p = realloc(db->pairs, (db->npairs + 1) * sizeof *p);
    if (!p) return jm_nomem("colmap database");
    db->pairs = p;
    p = &db->pairs[db->npairs];
    p->a = (unsigned)(id / kMax), p->b = (unsigned)(id % kMax), p->n = rows;
    if (!(p->idx = malloc(2 * sizeof(uint32_t) * rows))) return jm_nomem("colmap database");
    memcpy(p->idx, m, 2 * sizeof(uint32_t) * rows);
    db->npairs++;
    return JM_OK;
}

int jm_colmap_db_read(const char *path, int descriptors, jm_colmap_db *db)
{
    memset(db, 0, sizeof *db);
    sqlite3 *h = NULL;
    /* immutable: a read writes nothing beside the database (no -shm or -wal file); the path
     * percent-encoded into the URI */
    size_t len = strlen(path);
    char *enc = malloc(3 * len + 1), *uri;
    if (!enc) return jm_nomem("colmap database");
    char *e = enc;
    for (const unsigned char *c = (const unsigned char *)path; *c; c++)
        if (isalnum(*c) || strchr("/._-~", *c)) *e++ = (char)*c;
        else e += sprintf(e, "%%%02X", *c);
    *e = '\0';
    uri = sqlite3_mprintf("file:%s?immutable=1", enc);
    free(enc);
    if (!uri) return jm_nomem("colmap database");
    int orc = sqlite3_open_v2(uri, &h, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, NULL);
    sqlite3_free(uri);
    if (orc != SQLITE_OK) {
        int rc = jm_fail(JM_ERR_COLMAP, "%s: cannot open the COLMAP database: %s", path, h ? sqlite3_errmsg(h) : "out of memory");
        sqlite3_close(h);
        return rc;
    }
    int rc = query(h, path, "SELECT image_id, name FROM images", image_row, db);
    if (!rc) rc = query(h, path, "SELECT image_id, rows, cols, data FROM keypoints", keypoint_row, db);
    if (!rc && descriptors) rc = query(h, path, "SELECT image_id, rows, cols, data FROM descriptors", descriptor_row, db);
    if (!rc) rc = query(h, path, "SELECT pair_id, rows, cols, data FROM two_view_geometries", pair_row, db);
    sqlite3_close(h);
    if (rc) jm_colmap_db_free(db);
    return rc;
}

int jm_colmap_db_renumber(const char *path)
{
    sqlite3 *h = NULL;
    if (access(path, F_OK) != 0) return JM_OK; /* none written: the mapper will say so */
    if (sqlite3_open_v2(path, &h, SQLITE_OPEN_READWRITE, NULL) != SQLITE_OK) {
        int rc = jm_fail(JM_ERR_COLMAP, "%s: cannot open the COLMAP database: %s", path, h ? sqlite3_errmsg(h) : "out of memory");
        sqlite3_close(h);
        return rc;
    }
    /* through ids shifted by 10^9 (COLMAP's check: 0 <= id < 2^31 - 1), so no two rows ever share one */
    static const char sql[] = "BEGIN;"
                              "CREATE TEMP TABLE jm_ids AS SELECT image_id AS old, ROW_NUMBER() OVER (ORDER BY name) AS new FROM images;"
                              "UPDATE images SET image_id = image_id + 1000000000;"
                              "UPDATE images SET image_id = (SELECT new FROM jm_ids WHERE old = images.image_id - 1000000000);"
                              "UPDATE keypoints SET image_id = image_id + 1000000000;"
                              "UPDATE keypoints SET image_id = (SELECT new FROM jm_ids WHERE old = keypoints.image_id - 1000000000);"
                              "UPDATE descriptors SET image_id = image_id + 1000000000;"
                              "UPDATE descriptors SET image_id = (SELECT new FROM jm_ids WHERE old = descriptors.image_id - 1000000000);"
                              "DROP TABLE jm_ids;"
                              "COMMIT;";
    char *msg = NULL;
    int rc = JM_OK;
    if (sqlite3_exec(h, sql, NULL, NULL, &msg) != SQLITE_OK) {
        rc = jm_fail(JM_ERR_COLMAP, "%s: cannot renumber the images: %s", path, msg ? msg : "?");
        sqlite3_exec(h, "ROLLBACK;", NULL, NULL, NULL);
    }
    sqlite3_free(msg);
    sqlite3_close(h);
    return rc;
}
