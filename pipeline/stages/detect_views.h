/* Part of the detect stage: what one frame's detector cannot tell and the registered frames
 * together can (issue 37). Each frame's detector gives its highlights; these judge them over the
 * views, and the frames they change are detected again with their lists. */
#ifndef JM_DETECT_VIEWS_H
#define JM_DETECT_VIEWS_H

#include "../run/context.h"
#include "../workspace/scene.h"

#include <stddef.h>

/* A highlight or sharp-edged blob for jm_views_sharp_highlights: its centroid (x, y) in frame
 * pixels, undistorted (u, v), major semi-axis, and 1 when it is a sharp-edged blob the detector
 * rejected. */
enum { JM_OBS_DOUBLES = 6 };

/* The sharp-edged blobs that the other views show to be a light's highlight (a sharp panel on a
 * glossy top), from every frame's observations obs[i] (nobs[i], JM_OBS_DOUBLES each): their
 * centroids into keep[i] (nkeep[i]; the detector's keep_sharp). Returns how many frames keep one. */
size_t jm_views_sharp_highlights(const jm_ctx *ctx, const jm_scene *s, double *const *obs, const int *nobs, double **keep, int *nkeep);

/* The regions of the detected masks that are a lit surface, not a reflection (a box's lit top, a
 * white mark), from every frame's mask regions reg[i] (nreg[i], jm_detection_regions): their
 * centroids into drop[i] (ndrop[i]; the detector's drop_regions); *frames grows by the frames
 * that drop one. */
int jm_views_lit_surfaces(const jm_ctx *ctx, const jm_scene *s, double *const *reg, const int *nreg, double **drop, int *ndrop, size_t *frames);

#endif
