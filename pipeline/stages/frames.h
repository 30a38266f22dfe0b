/* The frames stage: choose and write the frames of a video, or take an image folder as is. */
#ifndef JM_FRAMES_H
#define JM_FRAMES_H

#include <stddef.h>

typedef struct {
    int stride;             /* 0: from target_count */
    int target_count;
    int sharpness_window;   /* neighbours each side; 0 = no blur test */
    double min_sharpness;   /* fraction of the neighbours' median */
    double duplicate_diff;  /* mean abs grey difference of thumbnails (0-255) */
} jm_frames_opts;

/* Pure selection over n decoded frames: sharpness[i] and a grey thumbnail of tw*th bytes per frame
 * (thumbs + i*tw*th). Picks the sharpest frame of each stride window, drops blurry frames
 * (sharpness below min_sharpness x the median of the neighbouring picks) and near-duplicates.
 * keep[i] = 1 for chosen frames; *kept gets their number. */
int jm_frames_select(size_t n, const double *sharpness, const unsigned char *thumbs, int tw, int th,
                     const jm_frames_opts *o, unsigned char *keep, size_t *kept);

#endif
