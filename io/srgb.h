/* 8-bit sRGB codes (0-255, real-valued) to linear radiance (0-1) and back (IEC 61966-2-1). */
#ifndef JM_SRGB_H
#define JM_SRGB_H

#include <math.h>

static inline double jm_srgb_to_linear(double code)
{
    double v = code / 255.0;
    return v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4);
}

/* t[c] = the linear radiance of code c, for every 8-bit code. */
static inline void jm_srgb_to_linear_table(double t[256])
{
    for (int c = 0; c < 256; c++) t[c] = jm_srgb_to_linear(c);
}

/* Clamped to the 0-255 range. */
static inline double jm_linear_to_srgb(double l)
{
    if (l <= 0) return 0;
    if (l >= 1) return 255;
    return 255.0 * (l <= 0.0031308 ? 12.92 * l : 1.055 * pow(l, 1 / 2.4) - 0.055);
}

#endif
