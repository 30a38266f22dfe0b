#include "split.h"

#include "../core/status.h"
#include "../io/cv.h"

#include <stdlib.h>
#include <string.h>

static long dist2(const int *a, const int *b) { return (long)(a[0] - b[0]) * (a[0] - b[0]) + (long)(a[1] - b[1]) * (a[1] - b[1]); }

/* The cut of a part: the contour point nearest its deepest defect, and the contour point
 * nearest to that one among those at least an eighth of the perimeter away. *found = 0 when
 * the part has no defect min_depth deep. */
static int find_cut(const jm_image *part, double min_depth, int p[2], int q[2], int *found)
{
    int *c, n, deep[2];
    double depth;
    *found = 0;
    int rc = jm_cv_concavity(part, &c, &n, deep, &depth);
    if (rc || depth < 0 || depth < min_depth) {
        free(c);
        return rc;
    }
    int gap = n / 8, d0 = 0, bq = -1;
    for (int k = 1; k < n; k++)
        if (dist2(c + 2 * k, deep) < dist2(c + 2 * d0, deep)) d0 = k;
    long best = -1;
    for (int k = 0; k < n; k++) {
        int di = abs(k - d0);
        di = di < n - di ? di : n - di;
        if (di < gap) continue;
        long d = dist2(c + 2 * k, c + 2 * d0);
        if (bq < 0 || d < best) best = d, bq = k;
    }
    if (bq >= 0) {
        memcpy(p, c + 2 * d0, 2 * sizeof(int));
        memcpy(q, c + 2 * bq, 2 * sizeof(int));
        *found = 1;
    }
    free(c);
    return JM_OK;
}

/* Pixels equal to v in labels, as a 0/255 mask. */
static int label_mask(const int *labels, int w, int h, int v, jm_image *m)
{
    int rc = jm_image_alloc(m, w, h, 1);
    for (size_t i = 0; !rc && i < (size_t)w * h; i++) m->data[i] = labels[i] == v ? 255 : 0;
    return rc;
}

/* Cuts `part` along p-q; on a cut whose two largest pieces are both at least min_area pixels,
 * moves the pixels nearer the second piece into `second` (allocated) and returns *cut = 1. */
static int cut_part(jm_image *part, const int p[2], const int q[2], int min_area, jm_image *second, int *cut)
{
    const int W = part->width, H = part->height;
    const size_t N = (size_t)W * H;
    jm_image cm = {0}, ma = {0}, mb = {0};
    int *lab = NULL, k = 0, a = -1, b = -1;
    long *area = NULL;
    float *da = NULL, *db = NULL;
    *cut = 0;
    int rc = jm_image_alloc(&cm, W, H, 1);
    if (!rc) memcpy(cm.data, part->data, N);
    if (!rc) rc = jm_cv_draw_line(&cm, p[0], p[1], q[0], q[1], 0, 2);
    if (!rc) rc = jm_cv_components(&cm, 4, &lab, &k);
    if (!rc && !(area = calloc((size_t)k, sizeof *area))) rc = jm_nomem("split");
    for (size_t i = 0; !rc && i < N; i++) area[lab[i]]++;
    /* the two largest pieces; smaller crumbs and the cut line join the nearest */
    for (int j = 1; !rc && j < k; j++) {
        if (a < 0 || area[j] > area[a]) b = a, a = j;
        else if (b < 0 || area[j] > area[b]) b = j;
    }
    if (!rc && b >= 0 && area[b] >= min_area) {
        da = malloc(N * sizeof *da), db = malloc(N * sizeof *db);
        if (!da || !db) rc = jm_nomem("split");
        if (!rc && !(rc = label_mask(lab, W, H, a, &ma)) && !(rc = label_mask(lab, W, H, b, &mb)) && !(rc = jm_cv_distance_to(&ma, da)) &&
            !(rc = jm_cv_distance_to(&mb, db)) && !(rc = jm_image_alloc(second, W, H, 1))) {
            for (size_t i = 0; i < N; i++)
                if (part->data[i] && da[i] > db[i]) second->data[i] = 255, part->data[i] = 0;
            *cut = 1;
        }
    }
    free(da), free(db), free(area), free(lab);
    jm_image_free(&cm), jm_image_free(&ma), jm_image_free(&mb);
    return rc;
}

int jm_split_concave(int *labels, int width, int label, int x0, int y0, int w, int h, double min_depth, int min_area, int max_parts,
                     int next_label, int *nparts)
{
    *nparts = 1;
    if (max_parts < 1) max_parts = 1;
    jm_image *parts = calloc((size_t)max_parts, sizeof *parts);
    if (!parts) return jm_nomem("split");
    /* parts as 0/255 masks in a box padded by one pixel */
    int rc = jm_image_alloc(&parts[0], w + 2, h + 2, 1), np = 1;
    for (int y = 0; !rc && y < h; y++)
        for (int x = 0; x < w; x++)
            if (labels[(size_t)(y0 + y) * width + x0 + x] == label) parts[0].data[(size_t)(y + 1) * parts[0].stride + x + 1] = 255;
    for (int i = 0; !rc && i < np && np < max_parts;) {
        int p[2], q[2], found, cut;
        if ((rc = find_cut(&parts[i], min_depth, p, q, &found)) || !found) { i++; continue; }
        if ((rc = cut_part(&parts[i], p, q, min_area, &parts[np], &cut)) || !cut) { i++; continue; }
        np++;
    }
    for (int i = 1; !rc && i < np; i++)
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++)
                if (parts[i].data[(size_t)(y + 1) * parts[i].stride + x + 1]) labels[(size_t)(y0 + y) * width + x0 + x] = next_label + i - 1;
    if (!rc) *nparts = np;
    for (int i = 0; i < max_parts; i++) jm_image_free(&parts[i]);
    free(parts);
    return rc;
}
