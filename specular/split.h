/* Merged highlights (two lights, or a highlight and a reflection) split at their concavities. */
#ifndef JM_SPLIT_H
#define JM_SPLIT_H

/* Splits the pixels with label `label` (bounding box x0,y0,w,h of a width-wide label image) at
 * concavities: while the deepest convexity defect of a part is at least min_depth pixels deep,
 * the part is cut along the shortest chord from that defect to a contour point at least an
 * eighth of the perimeter away on both sides; the two largest pieces are kept (the smaller at
 * least min_area pixels) and every pixel of the part goes to the nearer of them; at most
 * max_parts parts. Parts get labels `label` and next_label, next_label+1, ... in place; *nparts
 * gets their number (1: unchanged). */
int jm_split_concave(int *labels, int width, int label, int x0, int y0, int w, int h, double min_depth, int min_area, int max_parts,
                     int next_label, int *nparts);

#endif
