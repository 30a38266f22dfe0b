/* OpenEXR files through the OpenEXR Core C API: single part, scanline, lossless compression
 * (bench/bench_exr measures the choices), written atomically (temp file renamed by exr_finish). */
#ifndef JM_EXR_H
#define JM_EXR_H

#include <stdint.h>

typedef struct {
    const char *name;     /* e.g. "R", "spec.Y", "light_0.Y" */
    const float *data;    /* width*height, row-major; stored as HALF */
    const uint16_t *half; /* instead of data: the HALF bit patterns themselves (no conversion) */
} jm_exr_plane;

/* The HALF bit pattern nearest to f (round to even), as OpenEXR stores it. */
uint16_t jm_exr_half(float f);

enum { JM_EXR_STRING, JM_EXR_M44D, JM_EXR_M44F, JM_EXR_M33D, JM_EXR_INT, JM_EXR_DOUBLE, JM_EXR_V3D };

typedef struct {
    const char *name;
    int type;       /* JM_EXR_* */
    const char *s;  /* string value */
    double m[16];   /* matrix / vector / double value (row-major as given) */
    int i;
} jm_exr_attr;

/* Lossless compressions: PIZ (wavelet; best for photographic planes), ZIP (16 lines) and ZIPS
 * (1 line), RLE (runs: near-binary masks), none. */
enum { JM_EXR_PIZ, JM_EXR_ZIP, JM_EXR_ZIPS, JM_EXR_RLE, JM_EXR_NONE };

/* Writes the planes and attributes to `path` with compression (JM_EXR_PIZ ...). The inputs stay
 * owned by the caller. */
int jm_exr_write(const char *path, int width, int height, const jm_exr_plane *planes, int nplanes,
                 const jm_exr_attr *attrs, int nattrs, int compression);
/* The same with a data window smaller than the image (its display window): window = x0, y0, x1,
 * y1 (inclusive) within it, or NULL for the whole image. The planes are still width x height; only
 * their pixels in the window are stored (readers take the others as 0). */
int jm_exr_write_window(const char *path, int width, int height, const int window[4], const jm_exr_plane *planes, int nplanes,
                        const jm_exr_attr *attrs, int nattrs, int compression);

#define JM_EXR_MAX_CHANNELS 64

typedef struct {
    int width, height, nchannels;
    char names[JM_EXR_MAX_CHANNELS][64];
    float *data[JM_EXR_MAX_CHANNELS]; /* width*height each, malloc'ed */
} jm_exr_image;

/* Reads every channel of a scanline file as float, the image being its display window (0 where
 * the data window leaves a pixel out); rejects tiled/deep/multi-part files, sampling other than 1,
 * a data window beyond the display window and images over max_dim (0 = no limit) before
 * allocating. Free with jm_exr_free. */
int jm_exr_read(const char *path, int max_dim, jm_exr_image *img);
void jm_exr_free(jm_exr_image *img);
/* The channel named `name`, or NULL. */
const float *jm_exr_channel(const jm_exr_image *img, const char *name);

/* Reads a string attribute, whole, into *out (malloc'ed, NUL-terminated; the caller frees), or a
 * numeric one of type JM_EXR_M44D (16 values), JM_EXR_V3D (3 values), JM_EXR_DOUBLE or
 * JM_EXR_INT (1 value) into v. */
int jm_exr_read_attr_string(const char *path, const char *name, char **out);
int jm_exr_read_attr_num(const char *path, const char *name, int type, double *v);

#endif
