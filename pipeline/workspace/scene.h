/* Everything the model stages need from a workspace: frames with poses and (mirrored) cameras,
 * the plane, and the detections. */
#ifndef JM_SCENE_H
#define JM_SCENE_H

#include "../../sfm/camera.h"
#include "../../sfm/plane.h"
#include "../../specular/conic.h"

#include <stddef.h>

typedef struct {
    double u, v;          /* undistorted centre (ellipse centre if fit_ok, else centroid) */
    int fit_ok, border, cut, area; /* cut: split from a merged blob */
    double free_frac;     /* share of its contour that is a real highlight edge */
    double clip_frac;     /* share of it left out because it is clipped (its edge only a lower bound) */
    double bbox[4];
    jm_ellipse e;         /* undistorted */
    double Cs[9];         /* its dual conic */
    int nsamples;
    double *samples;      /* undistorted contour samples */
} jm_det;

typedef struct {
    char *name;
    long source_index; /* in the video or the sorted image folder */
    double time;       /* seconds into the video; NAN for images */
    int key;           /* a keyframe (COLMAP saw it); the others were localised against those */
    int registered;
    double R[9], t[3], P[12], Pm[12]; /* P = K[R|t] (undistorted), Pm = P S */
    double C[3];
    int ndet;
    jm_det *dets;
    double threshold, diffuse_w; /* the detector's whiteness threshold and diffuse level (0-255) */
} jm_frame;

typedef struct {
    size_t n;
    jm_frame *frames;
    jm_camera cam;
    double K[9];
    int width, height;
    jm_plane plane;
    double S[16];
    double scale; /* median distance from the cameras to the plane */
} jm_scene;

/* Loads frames.json (names, source indices, times), sparse/, plane.json and (with_detections) detections.json. */
int jm_scene_load(const char *ws, int with_detections, jm_scene *s);
void jm_scene_free(jm_scene *s);

#endif
