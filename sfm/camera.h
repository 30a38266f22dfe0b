/* COLMAP camera models: projection with distortion, undistortion, intrinsics. Pure C. */
#ifndef JM_CAMERA_H
#define JM_CAMERA_H

#include <stdbool.h>
#include <stddef.h>

enum {
    JM_CAM_SIMPLE_PINHOLE = 0,
    JM_CAM_PINHOLE = 1,
    JM_CAM_SIMPLE_RADIAL = 2,
    JM_CAM_RADIAL = 3,
    JM_CAM_OPENCV = 4,
    JM_CAM_MAX_PARAMS = 12
};

typedef struct {
    unsigned id;
    int model;          /* COLMAP model id */
    long long width, height;
    int nparams;
    double params[JM_CAM_MAX_PARAMS];
} jm_camera;

/* Parameter count of COLMAP model ids 0..10, or -1 for an unknown id. */
int jm_camera_param_count(int model);
/* COLMAP name of a model id ("OPENCV"), or NULL if unknown. */
const char *jm_camera_model_name(int model);
/* Model id of a COLMAP name, or -1. */
int jm_camera_model_id(const char *name);
/* Whether jolimas handles the model (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV). */
bool jm_camera_is_supported(int model);

/* Pinhole intrinsics K (row-major 3x3) of the undistorted geometry. */
void jm_camera_K(const jm_camera *c, double K[9]);

/* Normalised undistorted (u, v) -> distorted pixel (x, y). */
void jm_camera_from_normalized(const jm_camera *c, double u, double v, double *x, double *y);
/* Distorted pixel (x, y) -> normalised undistorted (u, v) by Newton iteration. */
void jm_camera_to_normalized(const jm_camera *c, double x, double y, double *u, double *v);
/* Distorted pixel -> pixel of the undistorted pinhole image with the same K. */
void jm_camera_undistort_pixel(const jm_camera *c, double x, double y, double *xu, double *yu);
/* Undistorted pinhole pixel -> distorted pixel. */
void jm_camera_distort_pixel(const jm_camera *c, double xu, double yu, double *x, double *y);
/* The undistorted position of every pixel centre (x + 0.5, y + 0.5) of a w x h image, 2 floats
 * per pixel, row by row; *out = NULL for a pinhole (or no) camera. The caller frees *out. */
int jm_camera_undistort_table(const jm_camera *c, int w, int h, float **out);
/* The same in doubles: exactly jm_camera_undistort_pixel's values (16 bytes a pixel). */
int jm_camera_undistort_table_f64(const jm_camera *c, int w, int h, double **out);
/* The largest displacement (px) the distortion makes along the frame's border (where it is
 * largest for radial models): 0 for a pinhole. */
double jm_camera_distortion_px(const jm_camera *c);
/* COLMAP's comma list of c's parameters (its model's order) with the focal length(s) set to f, the
 * principal point kept and the distortion zero; -1 if it does not fit in n bytes. */
int jm_camera_params_with_focal(const jm_camera *c, double f, char *out, size_t n);
/* True if the model has no distortion terms (or they are all zero). */
bool jm_camera_is_pinhole(const jm_camera *c);

/* Rotation matrix (row-major) of a Hamilton unit quaternion (w, x, y, z), and back. */
void jm_quat_to_R(const double q[4], double R[9]);
void jm_R_to_quat(const double R[9], double q[4]);

/* P = K [R | t] (3x4 row-major). */
void jm_camera_P(const double K[9], const double R[9], const double t[3], double P[12]);

#endif
