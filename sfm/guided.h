/* SIFT matching guided by the plane's tracked homographies: a keypoint's match is searched only
 * within a few pixels of where the chained frame-to-frame homography puts it, so a repetitive
 * texture (tiles, bricks, weave) cannot pair it with the same corner one period away. */
#ifndef JM_GUIDED_H
#define JM_GUIDED_H

#include "colmap_db.h"
#include "klt.h"

/* Matches every pair of frames at most `overlap` apart (names: the frames in k's order, as named
 * in db, which holds their keypoints and descriptors) and writes them as matches_importer "raw"
 * matches to matches_path. A match: the nearest descriptor within radius px of the prediction,
 * passing the ratio test against the others there, and the best for its partner too. *total gets
 * the number written. */
int jm_guided_match(const jm_colmap_db *db, char *const *names, size_t n, const jm_klt *k, int overlap, double radius,
                    const char *matches_path, size_t *total);

#endif
