/* HDR video (PQ, SMPTE ST 2084, or HLG, ARIB STD-B67; BT.2020 primaries, 10-bit) decoded to
 * linear light (libavcodec): each frame's BT.709 radiance in units of the format's
 * reference white (BT.2408: 203 cd/m2 for PQ, a 75 % signal for HLG, whose scene light is taken
 * without the display's OOTF: radiance, as the model wants), times an exposure, sRGB-encoded to
 * the 8-bit BGR frames the rest of jolimas reads. Frames come out upright (the display matrix's
 * rotation applied, as OpenCV does for SDR video). */
#ifndef JM_HDR_H
#define JM_HDR_H

#include "cv.h"
#include "image.h"

#include <stdbool.h>

typedef struct jm_hdr jm_hdr;

/* Opens the first video stream of path, whose transfer must be PQ or HLG (JM_ERR_INPUT naming the
 * file otherwise, or when it cannot be decoded); info as jm_video_open gives it (the upright
 * frames' size, the rotation, the stream's average frame rate and frame count). */
int jm_hdr_open(const char *path, jm_hdr **h, jm_video_info *info);

/* The next frame: its radiance times exposure, sRGB-encoded (clipped at 1) into *frame (allocated
 * here, BGR), *bright (may be NULL) the 90th percentile of the frame's max(R, G, B) radiance in
 * reference whites, before the exposure (within 1 %): its bright surfaces, which highlights rarely
 * fill, and *linear (may be NULL; malloc'ed here) the radiance itself, not clipped: the planes B,
 * G, R of the upright frame's pixels, one after the other. *got is false at the end. */
int jm_hdr_read(jm_hdr *h, double exposure, jm_image *frame, double *bright, float **linear, bool *got);
void jm_hdr_close(jm_hdr *h);

#endif
