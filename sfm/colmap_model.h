/* COLMAP sparse models (cameras, images, points3D) in text and binary form. Pure C.
 * Images are looked up by NAME, never by IMAGE_ID order. */
#ifndef JM_COLMAP_MODEL_H
#define JM_COLMAP_MODEL_H

#include "camera.h"

#include <stddef.h>

typedef struct {
    double x, y;
    long long point3d_id; /* -1: none */
} jm_point2d;

typedef struct {
    unsigned id, camera_id;
    double q[4]; /* world->camera rotation (w, x, y, z), unit */
    double t[3];
    char *name;
    size_t npoints2d;
    jm_point2d *points2d;
} jm_colmap_image;

typedef struct {
    long long id;
    double xyz[3];
    unsigned char rgb[3];
    double error;
    size_t track_len;
    unsigned *track; /* track_len pairs (image_id, point2d_idx) */
} jm_colmap_point;

typedef struct {
    size_t ncameras, nimages, npoints;
    jm_camera *cameras;
    jm_colmap_image *images;
    jm_colmap_point *points;
} jm_colmap_model;

/* Reads DIR/{cameras,images,points3D}.bin if all three exist, else the .txt files. Checks every
 * count against the bytes left, finite poses, known camera ids and models supported by jolimas,
 * and that tracks name existing images. Errors name the file (and line) and the reason.
 * The caller frees *m with jm_colmap_free. */
int jm_colmap_read(const char *dir, jm_colmap_model *m);
/* The cameras and the images' poses and names only: no 2D points, no points3D (a long video's
 * observations, ~35 KB a frame, are not loaded where only poses are needed). The same checks of
 * what it reads. */
int jm_colmap_read_poses(const char *dir, jm_colmap_model *m);

/* Writes the model as text (17 significant digits) or binary into an existing folder, atomically. */
int jm_colmap_write_text(const char *dir, const jm_colmap_model *m);
int jm_colmap_write_binary(const char *dir, const jm_colmap_model *m);

void jm_colmap_free(jm_colmap_model *m);

/* Lookups (NULL if absent); the pointers stay owned by the model. */
const jm_colmap_image *jm_colmap_image_by_name(const jm_colmap_model *m, const char *name);
const jm_camera *jm_colmap_camera_by_id(const jm_colmap_model *m, unsigned id);

/* Camera centre C = -R^T t of an image. */
void jm_colmap_image_center(const jm_colmap_image *im, double C[3]);

#endif
