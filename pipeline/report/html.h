/* A growing text buffer for HTML pages, HTML escaping and base64 (for data: URIs). */
#ifndef JM_HTML_H
#define JM_HTML_H

#include <stddef.h>

typedef struct {
    char *s;
    size_t n, cap;
    int nomem; /* set once an allocation failed: the text is incomplete */
} jm_sbuf;

/* Appends printf-style text. */
void jm_put(jm_sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Appends n bytes as base64 (RFC 4648, padded). */
void jm_put_base64(jm_sbuf *b, const unsigned char *data, size_t n);

/* in escaped for HTML element content and quoted attributes (& < > " '), cut to fit out's n bytes. */
const char *jm_html(char *out, size_t n, const char *in);

#endif
