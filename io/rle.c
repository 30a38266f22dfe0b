#include "rle.h"

#include "../core/status.h"

#include <stdlib.h>
#include <string.h>

int jm_rle_encode(const unsigned char *mask, int w, int h, size_t stride, int threshold, char **out, size_t *area)
{
    size_t np = (size_t)w * h, m = 0, cap = 16, len = 0, set = 0;
    long *cnts = malloc((np + 1) * sizeof *cnts);
    char *s = malloc(cap);
    if (!cnts || !s) {
        free(cnts), free(s);
        return jm_nomem("rle");
    }
    int prev = 0;
    long run = 0;
    for (int x = 0; x < w; x++)
        for (int y = 0; y < h; y++) {
            int v = mask[(size_t)y * stride + (size_t)x] > threshold;
            set += (size_t)v;
            if (v != prev) cnts[m++] = run, run = 0, prev = v;
            run++;
        }
    cnts[m++] = run;
    for (size_t i = 0; i < m; i++) {
        long x = cnts[i];
        if (i > 2) x -= cnts[i - 2];
        for (int more = 1; more;) {
            long c = x & 0x1f;
            x >>= 5; /* arithmetic on negative differences, as in pycocotools */
            more = (c & 0x10) ? x != -1 : x != 0;
            if (more) c |= 0x20;
            if (len + 2 > cap) {
                char *ns = realloc(s, cap *= 2);
                if (!ns) {
                    free(cnts), free(s);
                    return jm_nomem("rle");
                }
                s = ns;
            }
            s[len++] = (char)(c + 48);
        }
    }
    s[len] = '\0';
    free(cnts);
    *out = s;
    if (area) *area = set;
    return JM_OK;
}

int jm_rle_decode(const char *s, int w, int h, unsigned char *mask)
{
    size_t np = (size_t)w * h, pos = 0, m = 0, cap = 64;
    long *cnts = malloc(cap * sizeof *cnts);
    if (!cnts) return jm_nomem("rle");
    for (const char *p = s; *p;) {
        long x = 0;
        int k = 0, more = 1;
        while (more) {
            if (!*p || *p < 48 || *p > 48 + 63 || k > 12) {
                free(cnts);
                return jm_fail(JM_ERR_INPUT, "rle: malformed string");
            }
            long c = *p++ - 48;
            x |= (c & 0x1f) << (5 * k);
            more = (int)(c & 0x20);
            k++;
            if (!more && (c & 0x10)) x |= (long)(~0UL << (5 * k)); /* sign extension, without shifting a negative */
        }
        if (m > 2) x += cnts[m - 2];
        if (m == cap) {
            long *nc = realloc(cnts, (cap *= 2) * sizeof *nc);
            if (!nc) {
                free(cnts);
                return jm_nomem("rle");
            }
            cnts = nc;
        }
        cnts[m++] = x;
    }
    int ok = 1;
    for (size_t i = 0; i < m && ok; i++) {
        if (cnts[i] < 0 || pos + (size_t)cnts[i] > np) ok = 0;
        for (long r = 0; ok && r < cnts[i]; r++, pos++) mask[(pos % (size_t)h) * (size_t)w + pos / (size_t)h] = (i & 1) ? 255 : 0;
    }
    free(cnts);
    if (!ok || pos != np) return jm_fail(JM_ERR_INPUT, "rle: the runs cover %zu of %zu pixels", pos, np);
    return JM_OK;
}
