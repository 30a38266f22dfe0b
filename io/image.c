#include "image.h"

#include "../core/status.h"

#include <stdlib.h>
#include <string.h>

int jm_image_alloc(jm_image *img, int width, int height, int channels)
{
    memset(img, 0, sizeof *img);
    if (width <= 0 || height <= 0 || (channels != 1 && channels != 3))
        return jm_fail(JM_ERR_INTERNAL, "bad image size %dx%dx%d", width, height, channels);
    img->stride = (size_t)width * (size_t)channels;
    img->data = calloc((size_t)height, img->stride);
    if (!img->data) return jm_fail(JM_ERR_NOMEM, "out of memory for a %dx%d image", width, height);
    img->width = width;
    img->height = height;
    img->channels = channels;
    return JM_OK;
}

void jm_image_free(jm_image *img)
{
    if (!img) return;
    free(img->data);
    memset(img, 0, sizeof *img);
}
