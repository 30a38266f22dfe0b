/* 8-bit images in memory (PNG files: png.h). No OpenCV here. */
#ifndef JM_IMAGE_H
#define JM_IMAGE_H

#include <stddef.h>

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

#ifdef __cplusplus
}
#endif

#endif
