/* jolimas eval: a finished workspace against ground truth in the layout of ../shared/dev-data
 * (gt/scene.json, gt/mask_L<i>_<NNNN>.png, optional gt/spec_L<i>_<NNNN>.png and
 * gt/diffuse_<NNNN>.png), as written by the synthetic generator too. */
#ifndef JM_EVAL_H
#define JM_EVAL_H

#include <jansson.h>
#include <stdio.h>

/* Evaluates workspace ws against gt (a capture folder holding gt/, or the gt folder itself).
 * Per true light, its masks are split into the frames used to fit the matched light (its
 * fit_frames in lights.json) and the others ("unfitted": with quadrics.fit_frames, these hold the
 * held-out frames). On success *out is a new JSON object the caller releases with json_decref. */
int jm_eval(const char *ws, const char *gt, json_t **out);

/* The readable table of an evaluation. */
void jm_eval_print(FILE *f, const json_t *r);

#endif
