#include "html.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int grow(jm_sbuf *b, size_t extra)
{
    if (b->nomem) return -1;
    if (b->s && b->n + extra < b->cap) return 0;
    size_t nc = (b->cap + extra + 1) * 2;
    char *ns = realloc(b->s, nc);
    if (!ns) {
        b->nomem = 1;
        return -1;
    }
    b->s = ns, b->cap = nc;
    return 0;
}

void jm_put(jm_sbuf *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    if (w < 0 || grow(b, (size_t)w)) return;
    va_start(ap, fmt);
    vsnprintf(b->s + b->n, b->cap - b->n, fmt, ap);
    va_end(ap);
    b->n += (size_t)w;
}

void jm_put_base64(jm_sbuf *b, const unsigned char *d, size_t n)
{
    static const char A[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    if (grow(b, 4 * ((n + 2) / 3))) return;
    char *o = b->s + b->n;
    for (size_t i = 0; i < n; i += 3) {
        unsigned v = (unsigned)d[i] << 16 | (i + 1 < n ? (unsigned)d[i + 1] << 8 : 0) | (i + 2 < n ? d[i + 2] : 0);
        *o++ = A[v >> 18 & 63], *o++ = A[v >> 12 & 63];
        *o++ = i + 1 < n ? A[v >> 6 & 63] : '=';
        *o++ = i + 2 < n ? A[v & 63] : '=';
    }
    b->n = (size_t)(o - b->s);
    b->s[b->n] = '\0';
}

const char *jm_html(char *out, size_t n, const char *in)
{
    size_t k = 0;
    for (; *in && k + 7 < n; in++) {
        const char *r = *in == '&' ? "&amp;" : *in == '<' ? "&lt;" : *in == '>' ? "&gt;" : *in == '"' ? "&quot;" : *in == '\'' ? "&#39;" : NULL;
        if (r) {
            memcpy(out + k, r, strlen(r));
            k += strlen(r);
        } else {
            out[k++] = *in;
        }
    }
    out[k] = '\0';
    return out;
}
