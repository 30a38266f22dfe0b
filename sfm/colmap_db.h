/* Reads a COLMAP database (SQLite, read-only): images, keypoints, descriptors and two-view
 * matches; and renumbers its images. Only this module knows its tables. */
#ifndef JM_COLMAP_DB_H
#define JM_COLMAP_DB_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    unsigned id;
    char *name;
    size_t nkp;
    float *xy;           /* 2 per keypoint, COLMAP's pixel convention (first pixel's centre 0.5, 0.5) */
    unsigned char *desc; /* 128 per keypoint (with descriptors), else NULL */
} jm_db_image;

typedef struct {
    unsigned a, b;       /* image ids, a < b */
    size_t n;
    uint32_t *idx;       /* 2 per match: keypoint in a, keypoint in b */
} jm_db_pair;

typedef struct {
    size_t nimages, npairs;
    jm_db_image *images;
    jm_db_pair *pairs;   /* the geometrically verified matches (two_view_geometries) */
} jm_colmap_db;

/* Reads every image with its keypoints (and descriptors if asked) and the verified matches. */
int jm_colmap_db_read(const char *path, int descriptors, jm_colmap_db *db);
void jm_colmap_db_free(jm_colmap_db *db);
const jm_db_image *jm_colmap_db_image(const jm_colmap_db *db, unsigned id);

/* Renumbers the images of a database that has features but no matches yet 1..n in name order
 * (images, keypoints, descriptors), in one transaction: COLMAP's feature_extractor numbers them
 * in the order its threads finish, and its matcher and mapper follow the numbers, so the model
 * would change from run to run. Nothing to do when there is no database; JM_ERR_COLMAP with
 * SQLite's message on failure. */
int jm_colmap_db_renumber(const char *path);

#endif
