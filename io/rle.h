/* COCO's run-length encoding of binary masks, in the compressed string form pycocotools writes
 * (maskApi's rleToString): runs over the column-major pixels, starting with a run of zeros. */
#ifndef JM_RLE_H
#define JM_RLE_H

#include <stddef.h>

/* The RLE string of a w x h mask (row-major, rows `stride` bytes apart; set where > threshold)
 * into *out (malloc'ed, NUL-terminated); *area gets the set pixels. */
int jm_rle_encode(const unsigned char *mask, int w, int h, size_t stride, int threshold, char **out, size_t *area);

/* Decodes an RLE string into a w x h row-major mask (255 set, 0 not); JM_ERR_INPUT when the runs
 * do not cover exactly w * h pixels or the string is malformed. */
int jm_rle_decode(const char *s, int w, int h, unsigned char *mask);

#endif
