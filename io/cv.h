/* C interface to the few OpenCV calls jolimas needs. Only io/cv.cpp includes OpenCV.
 * Every call returns 0 or a negative jm_status with the thread-local message set. */
#ifndef JM_CV_H
#define JM_CV_H

#include "image.h"

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Reads an image file ignoring EXIF orientation (as COLMAP does); channels 1 or 3. Images larger
 * than max_dim in either direction are rejected before decoding (0 = no limit). */
int jm_image_read(const char *path, int channels, int max_dim, jm_image *out);

/* Width and height: from the file header for PNG and JPEG; other formats are decoded. */
int jm_image_size(const char *path, int *width, int *height);

/* Writes JPEG for a .jpg or .jpeg path, otherwise PNG (jm_png_write, zlib level 1), atomically
 * (temp file, rename). */
int jm_image_write(const char *path, const jm_image *img);

/* Video decoding through the FFMPEG backend. Frames come out upright (rotation metadata applied). */
typedef struct jm_video jm_video;
typedef struct {
    int width, height;  /* of the decoded (rotated) frames */
    double fps;
    long frame_count;   /* from the container; may be approximate */
    int rotation;       /* degrees from the metadata */
} jm_video_info;

int jm_video_open(const char *path, jm_video **v, jm_video_info *info);
/* Reads the next frame into *frame (allocated by the shim). Returns 1 for a frame, 0 at the end. */
int jm_video_read(jm_video *v, jm_image *frame);
void jm_video_close(jm_video *v);

/* Variance of the Laplacian of the grey image (sharpness). */
int jm_cv_sharpness(const jm_image *img, double *out);

/* In-place morphological closing of a 0/255 mask with an elliptic kernel of this radius. */
int jm_cv_close(jm_image *mask, int radius);
/* In-place dilation of a 0/255 mask by `radius` pixels (elliptic kernel). */
int jm_cv_dilate(jm_image *mask, int radius);

/* 8-connected components of a 0/255 mask: labels (int32 per pixel, 0 = background, row-major
 * width*height, malloc'ed) and the number of labels including background. */
int jm_cv_components(const jm_image *mask, int **labels, int *count);

/* Outer boundary of the pixels with label `label` in `labels` (bounding box x0,y0,w,h), as
 * COLMAP-convention points (OpenCV coordinates + 0.5); with hull != 0 its convex hull.
 * *pts is malloc'ed: 2 doubles per point. */
int jm_cv_outer_contour(const int *labels, int width, int height, int label, int x0, int y0, int w, int h,
                        int hull, double **pts, int *npts);

/* Splits the pixels with label `label` (bounding box x0,y0,w,h) at concavities: while the deepest
 * convexity defect of a part is at least min_depth pixels deep, the part is cut along the
 * shortest chord from that defect to the far side of its contour (at most max_parts parts, each
 * at least min_area pixels). Parts get labels `label` and next_label, next_label+1, ... in place.
 * Returns the number of parts in *nparts (1: unchanged). */
int jm_cv_split_concave(int *labels, int width, int height, int label, int x0, int y0, int w, int h, double min_depth,
                        int min_area, int max_parts, int next_label, int *nparts);

/* Fills masked (nonzero) pixels of a BGR image by Telea inpainting with this radius. */
int jm_cv_inpaint(const jm_image *bgr, const jm_image *mask, double radius, jm_image *out);

/* Draws an ellipse outline (COLMAP-convention centre, semi-axes, angle in radians) in place. */
int jm_cv_draw_ellipse(jm_image *bgr, double cx, double cy, double a, double b, double angle,
                       unsigned char r, unsigned char g, unsigned char bl, int thickness);

/* Limits OpenCV's internal threads (benchmarks measure one core). */
void jm_cv_set_threads(int n);

/* Quiets OpenCV's own logging (called once by main). */
void jm_cv_quiet(void);

#ifdef __cplusplus
}
#endif
#endif
