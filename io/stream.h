/* A video's stream as its container describes it (libavformat, no decoding): every frame's
 * presentation time, and the pixel format and transfer the decoder will see. The frames
 * themselves are decoded by io/cv.cpp (OpenCV), whose timestamps are not usable: OpenCV 4.6 reports
 * 0 for the frames a decoder with B-frames hands out after the last packet. */
#ifndef JM_STREAM_H
#define JM_STREAM_H

#include <stddef.h>

typedef struct {
    double *times;     /* n presentation times, seconds from the first frame, ascending */
    size_t n;
    int bits;          /* bits per sample of the stream's pixel format (8 for ordinary video) */
    int hdr;           /* transfer is PQ (SMPTE ST 2084) or HLG (ARIB STD-B67) */
    char pix_fmt[32];  /* e.g. "yuv420p10le" */
    char transfer[32]; /* e.g. "smpte2084"; "unknown" when the stream does not say */
    double focal_35mm; /* the lens's 35 mm equivalent focal length (mm) a phone recorded, 0 if none */
} jm_stream_info;

/* The QuickTime key an iPhone records its lens's 35 mm equivalent under ("26", "50.00mm"). */
#define JM_FOCAL_35MM_KEY "com.apple.quicktime.camera.focal_length.35mm_equivalent"

/* Reads the first video stream's packets of path (JM_ERR_INPUT naming the file when it has none
 * or cannot be read), and JM_FOCAL_35MM_KEY from the stream's or the container's metadata (a value
 * that is not a length from 1 to 1000 mm is none). Packets the container marks to be discarded (an
 * edit list's lead-in) are not frames. */
int jm_stream_probe(const char *path, jm_stream_info *s);
void jm_stream_info_free(jm_stream_info *s);

#endif
