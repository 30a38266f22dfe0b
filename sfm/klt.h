/* The plane's frame-to-frame homographies of an ordered sequence, robust to periodic texture:
 * corners tracked by pyramidal Lucas-Kanade give a first homography (RANSAC), then every corner is
 * tracked again from where it puts it with a two-level pyramid (a step of a few pixels, far below
 * any texture period, so no point slips by one) and the homography is refitted. They guide SIFT
 * matching (guided.h) where descriptors alone cannot tell one tile from the next. */
#ifndef JM_KLT_H
#define JM_KLT_H

#include <stddef.h>

typedef struct {
    size_t n;       /* frames */
    double *H;      /* n - 1 homographies (9 each, row-major, COLMAP's pixel convention): frame i -> i + 1 */
    int *inliers;   /* corners that support each; 0 where the step does not track (H undefined) */
} jm_klt;

/* Tracks through the n images at paths, in order, up to max_corners corners per frame. */
int jm_klt_track(char *const *paths, size_t n, int max_corners, jm_klt *out);
void jm_klt_free(jm_klt *k);

/* The chained homography from frame a to frame b > a; 0 if a step between them does not track. */
int jm_klt_chain(const jm_klt *k, size_t a, size_t b, double H[9]);

/* The step with the fewest inliers (its first frame in *at) and their count. */
int jm_klt_weakest(const jm_klt *k, size_t *at);

#endif
