#include "guided.h"

#include "../core/numeric.h"
#include "../core/status.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RATIO2 0.64 /* Lowe's ratio 0.8, squared */
/* Descriptor distance limit (COLMAP's descriptors are unit vectors scaled by 512): 160, an angle of
 * 0.31 rad. Within a few pixels of the prediction the ratio test often has no competitor; this
 * keeps the keypoint that is merely nearby when the true one was not detected (on the dev
 * captures, matches more than 1 px off the true plane homography: 1.4 % at 8-10 frames apart,
 * against 5 % without it, and COLMAP's own matches 1-2 %). */
#define MAX_DIST2 (160 * 160)

/* Keypoints of an image bucketed in cells of `cell` px: first[c] .. first[c + 1] index order[]. */
typedef struct {
    int cols, rows;
    double cell;
    size_t *first, *order;
} grid_t;

static int grid_build(const jm_db_image *im, double cell, grid_t *g)
{
    float mx = 1, my = 1;
    for (size_t i = 0; i < im->nkp; i++) mx = fmaxf(mx, im->xy[2 * i]), my = fmaxf(my, im->xy[2 * i + 1]);
    g->cell = cell, g->cols = (int)(mx / cell) + 1, g->rows = (int)(my / cell) + 1;
    size_t nc = (size_t)g->cols * g->rows;
    g->first = calloc(nc + 1, sizeof(size_t));
    g->order = malloc((im->nkp ? im->nkp : 1) * sizeof(size_t));
    if (!g->first || !g->order) return jm_nomem("guided matching");
    for (size_t i = 0; i < im->nkp; i++) g->first[(size_t)(int)(im->xy[2 * i + 1] / cell) * g->cols + (int)(im->xy[2 * i] / cell) + 1]++;
    for (size_t c = 0; c < nc; c++) g->first[c + 1] += g->first[c];
    size_t *fill = malloc((nc ? nc : 1) * sizeof(size_t));
    if (!fill) return jm_nomem("guided matching");
    memcpy(fill, g->first, nc * sizeof(size_t));
    for (size_t i = 0; i < im->nkp; i++) g->order[fill[(size_t)(int)(im->xy[2 * i + 1] / cell) * g->cols + (int)(im->xy[2 * i] / cell)]++] = i;
    free(fill);
    return JM_OK;
}

static void grid_free(grid_t *g) { free(g->first), free(g->order); }

static int dist2(const unsigned char *a, const unsigned char *b)
{
    int s = 0;
    for (int k = 0; k < 128; k++) s += (a[k] - b[k]) * (a[k] - b[k]);
    return s;
}

/* For each keypoint of a, its match in b (or -1) and the descriptor distance. */
static void match_pair(const jm_db_image *a, const jm_db_image *b, const grid_t *g, const double H[9], double radius, long *best, int *bestd)
{
    for (size_t i = 0; i < a->nkp; i++) {
        best[i] = -1;
        double px, py;
        if (!(jm_homography_apply(H, a->xy[2 * i], a->xy[2 * i + 1], &px, &py) > 1e-12)) continue;
        int c0 = (int)floor((px - radius) / g->cell), c1 = (int)floor((px + radius) / g->cell);
        int r0 = (int)floor((py - radius) / g->cell), r1 = (int)floor((py + radius) / g->cell);
        int d1 = 1 << 30, d2 = 1 << 30;
        long j1 = -1;
        for (int r = r0 < 0 ? 0 : r0; r <= r1 && r < g->rows; r++)
            for (int c = c0 < 0 ? 0 : c0; c <= c1 && c < g->cols; c++) {
                size_t cell = (size_t)r * g->cols + c;
                for (size_t k = g->first[cell]; k < g->first[cell + 1]; k++) {
                    size_t j = g->order[k];
                    if (hypot(b->xy[2 * j] - px, b->xy[2 * j + 1] - py) > radius) continue;
                    int d = dist2(a->desc + 128 * i, b->desc + 128 * j);
                    if (d < d1) d2 = d1, d1 = d, j1 = (long)j;
                    else if (d < d2) d2 = d;
                }
            }
        if (j1 >= 0 && d1 <= MAX_DIST2 && (double)d1 < RATIO2 * (double)d2) best[i] = j1, bestd[i] = d1;
    }
}

int jm_guided_match(const jm_colmap_db *db, char *const *names, size_t n, const jm_klt *k, int overlap, double radius,
                    const char *matches_path, size_t *total)
{
    *total = 0;
    const jm_db_image **im = calloc(n ? n : 1, sizeof *im);
    if (!im) return jm_nomem("guided matching");
    int rc = JM_OK;
    size_t maxkp = 1;
    for (size_t f = 0; f < n && !rc; f++) {
        for (size_t i = 0; i < db->nimages && !im[f]; i++)
            if (!strcmp(db->images[i].name, names[f])) im[f] = &db->images[i];
        /* an image without features (a black frame) matches nothing, as with COLMAP's matcher */
        if (!im[f] || (im[f]->nkp && !im[f]->desc)) rc = jm_fail(JM_ERR_COLMAP, "%s: not in the COLMAP database, or without descriptors", names[f]);
        else if (im[f]->nkp > maxkp) maxkp = im[f]->nkp;
    }
    long *best = malloc(maxkp * sizeof(long));
    int *bestd = malloc(maxkp * sizeof(int)), *owner_d = malloc(maxkp * sizeof(int));
    long *owner = malloc(maxkp * sizeof(long));
    FILE *fp = rc ? NULL : fopen(matches_path, "w");
    if (!rc && (!best || !bestd || !owner || !owner_d)) rc = jm_nomem("guided matching");
    if (!rc && !fp) rc = jm_fail(JM_ERR_IO, "%s: cannot write: %s", matches_path, strerror(errno));
    for (size_t b = 1; b < n && !rc; b++) {
        grid_t g = {0};
        if ((rc = grid_build(im[b], radius, &g))) {
            grid_free(&g);
            break;
        }
        for (size_t a = 0; a < b; a++) {
            /* like COLMAP's sequential matcher: the previous `overlap` frames, and those 2^k back */
            size_t d = b - a;
            if (d > (size_t)overlap && (d & (d - 1))) continue;
            double H[9];
            if (!jm_klt_chain(k, a, b, H)) continue;
            match_pair(im[a], im[b], &g, H, radius, best, bestd);
            /* one match per keypoint of b: the closest of those that chose it */
            for (size_t j = 0; j < im[b]->nkp; j++) owner[j] = -1;
            for (size_t i = 0; i < im[a]->nkp; i++)
                if (best[i] >= 0 && (owner[best[i]] < 0 || bestd[i] < owner_d[best[i]])) owner[best[i]] = (long)i, owner_d[best[i]] = bestd[i];
            size_t m = 0;
            for (size_t j = 0; j < im[b]->nkp; j++) {
                if (owner[j] < 0) continue;
                if (!m++) fprintf(fp, "%s %s\n", names[a], names[b]);
                fprintf(fp, "%ld %zu\n", owner[j], j);
            }
            if (m) fprintf(fp, "\n");
            *total += m;
        }
        grid_free(&g);
    }
    if (fp && fclose(fp) && !rc) rc = jm_fail(JM_ERR_IO, "%s: cannot write: %s", matches_path, strerror(errno));
    free(im), free(best), free(bestd), free(owner), free(owner_d);
    return rc;
}
