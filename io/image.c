#include "image.h"

#include "fs.h"

#include "../core/status.h"

#include <png.h>
#include <zlib.h>
#include <stdlib.h>
#include <errno.h>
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

/* libpng reports errors by longjmp; the message is kept for ours. */
typedef struct {
    char msg[256];
} png_err;

static void on_error(png_structp png, png_const_charp msg)
{
    png_err *e = png_get_error_ptr(png);
    int errnum = errno; /* libpng's "Write Error" comes from fwrite: say why */
    if (errnum) snprintf(e->msg, sizeof e->msg, "%s: %s", msg, strerror(errnum));
    else snprintf(e->msg, sizeof e->msg, "%s", msg);
    png_longjmp(png, 1);
}

static void on_warning(png_structp png, png_const_charp msg)
{
    (void)png, (void)msg;
}

int jm_png_write(FILE *f, const char *path, const jm_image *img, int level)
{
    png_err err = {""};
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &err, on_error, on_warning);
    png_infop info = png ? png_create_info_struct(png) : NULL;
    if (!info) {
        png_destroy_write_struct(&png, NULL);
        return jm_nomem(path);
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return jm_fail(JM_ERR_IO, "%s: cannot write PNG: %s", path, err.msg[0] ? err.msg : "write failed");
    }
    errno = 0;
    png_init_io(png, f);
    png_set_IHDR(png, info, (png_uint_32)img->width, (png_uint_32)img->height, 8, img->channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_filter(png, PNG_FILTER_TYPE_BASE, level > 0 ? PNG_FILTER_SUB : PNG_FILTER_NONE);
    png_set_compression_level(png, level < 0 ? 0 : level > 9 ? 9 : level);
    /* grey images are masks: run-length matching finds their long runs as well and as fast, in
     * files a third the size (a 1920 x 1080 mask with two highlights: 5.3 KB against 14.1) */
    if (level > 0 && img->channels == 1) png_set_compression_strategy(png, Z_RLE);
    png_write_info(png, info);
    if (img->channels == 3) png_set_bgr(png);
    for (int y = 0; y < img->height; y++) png_write_row(png, img->data + (size_t)y * img->stride);
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    if (fflush(f) || ferror(f)) return jm_fail(JM_ERR_IO, "%s: cannot write PNG: %s", path, errno ? strerror(errno) : "write failed");
    return JM_OK;
}

int jm_png_write_file(const char *path, const jm_image *img)
{
    jm_atomic a;
    int rc = jm_atomic_open(&a, path);
    if (!rc && (rc = jm_png_write(a.f, path, img, 1))) jm_atomic_abort(&a);
    return rc ? rc : jm_atomic_commit(&a);
}
