/* PNG files over libdeflate: the encoder of every PNG jolimas writes, and a decoder for plain
 * PNGs (8-bit grey or RGB, not interlaced, no transparency: every PNG jolimas writes), which
 * jm_image_read tries before OpenCV. No OpenCV here: the synthetic-capture generator and the math
 * tests use it without loading OpenCV. */
#ifndef JM_PNG_H
#define JM_PNG_H

#include "image.h"

#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Encodes img as PNG (BGR stored as RGB) into the open file f; `path` names it in messages.
 * level 0 stores the pixels unfiltered and uncompressed (fastest, ~3x larger); 1..9 are DEFLATE
 * levels with the "sub" row filter, except for a grey image whose runs of equal bytes compress it
 * to an eighth or less (a mask): those runs, unfiltered, as one DEFLATE block (any level above 0).
 * Returns 0 or JM_ERR_IO with the message set. */
int jm_png_write(FILE *f, const char *path, const jm_image *img, int level);

/* Writes img to path as PNG (level 1), atomically: what jm_image_write does for
 * a .png path. */
int jm_png_write_file(const char *path, const jm_image *img);

/* Decodes path into out (channels 3: BGR, 1: grey) when it is a plain PNG, as libpng decodes it
 * for OpenCV (an RGB file read as grey with libpng's weights, a grey one read as BGR repeated),
 * and sets *done. Anything else, or any damage (a wrong CRC or checksum, short data), leaves
 * *done = 0 and out empty, for OpenCV to read and report. Returns 0, or JM_ERR_NOMEM. */
int jm_png_read_plain(const char *path, int channels, jm_image *out, int *done);

#ifdef __cplusplus
}
#endif

#endif
