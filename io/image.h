/* 8-bit images in memory and PNG writing (libpng). No OpenCV here: the synthetic-capture
 * generator and the math tests use it without loading OpenCV. */
#ifndef JM_IMAGE_H
#define JM_IMAGE_H

#include <stddef.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* An 8-bit image, BGR (3 channels) or grey (1), rows `stride` bytes apart. `data` is malloc'ed
 * by whoever created the image and released with jm_image_free. */
typedef struct {
    int width, height, channels;
    size_t stride;
    unsigned char *data;
} jm_image;

/* Allocates a zeroed image (stride = width*channels). */
int jm_image_alloc(jm_image *img, int width, int height, int channels);
void jm_image_free(jm_image *img);

/* Encodes img as PNG (BGR stored as RGB) into the open file f; `path` names it in messages.
 * level 0 stores the pixels unfiltered and uncompressed (fastest, ~3x larger); 1..9 are zlib
 * levels with the "sub" row filter (a grey image, a mask: zlib's run-length strategy). Returns 0
 * or JM_ERR_IO with the message set. */
int jm_png_write(FILE *f, const char *path, const jm_image *img, int level);

/* Writes img to path as PNG (zlib level 1, the sub filter), atomically: what jm_image_write does
 * for a .png path, without OpenCV. */
int jm_png_write_file(const char *path, const jm_image *img);

#ifdef __cplusplus
}
#endif

#endif
