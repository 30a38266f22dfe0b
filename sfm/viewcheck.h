/* A check of a reconstruction that asks nothing of what built it: neither the plane tracker that
 * guided the matching nor the matches. Each image is paired with the next by name and with its
 * nearest neighbour (camera centres); the homography that the model's two poses and its plane induce carries the second
 * image onto the first, both blurred until a periodic texture's pattern is gone, and the
 * translation of the carried image that makes the two agree best (median absolute difference) is
 * searched over JM_VIEW_RANGE sigmas of the blur (a Gaussian of JM_VIEW_SIGMA of the image
 * diagonal). With the right poses it is none. A model built on matches slipped by a period of a
 * tiled floor carries the shading, the objects and the highlights a period off, and the true
 * alignment, a period away, agrees far better than the model's own. On the seven dev captures'
 * true poses no translation improves on the poses' alignment by more than 15 % (a light switched
 * between two frames: 0.85); on dev_tiles_fine's slipped model it improves it fourfold. A texture
 * whose period is near the pixel size aliases, and its moire does not follow the plane: the check
 * then refuses true poses too. */
#ifndef JM_VIEWCHECK_H
#define JM_VIEWCHECK_H

#include "colmap_model.h"
#include "plane.h"

#include <stddef.h>

#define JM_VIEW_SIGMA 0.02 /* of the image diagonal: 16 px at 640 x 480 */
#define JM_VIEW_RANGE 6   /* the search, in blurs: +-96 px at 640 x 480 */

/* One pair's verdict. */
typedef struct {
    char a[256], b[256]; /* image names */
    double offset_px[2]; /* the best translation of b's content in a's pixels */
    double mad0, mad;    /* median |difference| (grey levels, blurred) at the model's alignment and at the best translation */
    double better_share; /* the share of the overlap where the best translation agrees better than the model's alignment */
    int disagrees;       /* the best translation is away from the model's (more than max(3 px, half the blur)), agrees
                            better than JM_VIEW_BETTER times the model's in the median, and better over most of the overlap */
} jm_view_pair;

#define JM_VIEW_BETTER 0.75

typedef struct {
    size_t pairs, disagree; /* pairs measured, and those that disagree */
    double sigma_px;        /* the blur */
    jm_view_pair worst;     /* the pair whose best translation improves most on the model's (lowest mad / mad0) */
} jm_view_check;

/* Measures model m (its registered images, read grey from image_dir/<name>) against plane pl. A
 * pair whose images overlap by less than 30 % is not measured. Errors name the image. */
int jm_view_check_run(const jm_colmap_model *m, const jm_plane *pl, const char *image_dir, jm_view_check *out);

#endif
