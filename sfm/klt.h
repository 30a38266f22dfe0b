/* The plane's frame-to-frame homographies of an ordered sequence, robust to periodic texture. A
 * pyramidal Lucas-Kanade over a tiled floor can settle a period off wherever a corner's window
 * holds only the pattern (tiles 3-4 degrees apart move by more than half a period), and the
 * homography most corners then support is the slipped one. So each step compares candidate
 * motions from every source (corners tracked on the local contrast and on the raw images, split
 * into the groups that move alike; the step before's motion; none), each refined by re-tracking
 * every corner from where it puts it with a two-level pyramid (a few pixels, far below a period),
 * and keeps the one under which the two images agree best: the wrong period lines up the pattern
 * but not what is not periodic (shading, objects, the tiles' own variations). They guide SIFT
 * matching (guided.h) where descriptors alone cannot tell one tile from the next. */
#ifndef JM_KLT_H
#define JM_KLT_H

#include <stddef.h>

/* How one step's motion was chosen. */
typedef struct {
    int inliers;     /* corners supporting the chosen motion (0: the step does not track) */
    int candidates;  /* distinct motions compared */
    double mad;      /* the chosen motion's photometric disagreement (jm_cv_warp_mad, grey levels) */
    double alt_mad;  /* the best other motion's (NAN: none) */
    int first;       /* the candidate the local contrast's best supported corners gave */
    int switched;    /* the chosen motion is not that one (a period slip avoided) */
} jm_klt_step;

typedef struct {
    size_t n;       /* frames */
    double *H;      /* n - 1 homographies (9 each, row-major, COLMAP's pixel convention): frame i -> i + 1 */
    int *inliers;   /* corners that support each; 0 where the step does not track (H undefined) */
    jm_klt_step *steps; /* n - 1: how each was chosen */
} jm_klt;

/* Tracks through the n images at paths, in order, up to max_corners corners per frame. */
int jm_klt_track(char *const *paths, size_t n, int max_corners, jm_klt *out);
void jm_klt_free(jm_klt *k);

/* The chained homography from frame a to frame b > a; 0 if a step between them does not track. */
int jm_klt_chain(const jm_klt *k, size_t a, size_t b, double H[9]);

/* The step with the fewest inliers (its first frame in *at) and their count. */
int jm_klt_weakest(const jm_klt *k, size_t *at);

#endif
