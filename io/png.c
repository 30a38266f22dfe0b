/* PNG over libdeflate: whole-buffer DEFLATE, about twice zlib's speed in both directions (a
 * 1920 x 1080 frame: compressed in 20 ms against 42, inflated in 8 ms against 18). */
#include "png.h"

#include "fs.h"

#include "../core/status.h"

#include <errno.h>
#include <libdeflate.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static const unsigned char SIGNATURE[8] = {137, 'P', 'N', 'G', '\r', '\n', 26, '\n'};

static void put32(unsigned char *p, uint32_t v) { p[0] = (unsigned char)(v >> 24), p[1] = (unsigned char)(v >> 16), p[2] = (unsigned char)(v >> 8), p[3] = (unsigned char)v; }
static uint32_t get32(const unsigned char *p) { return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3]; }

/* One chunk: its length, type, data and the CRC of type and data. */
static void put_chunk(FILE *f, const char *type, const unsigned char *data, size_t n)
{
    unsigned char head[8], crc[4];
    put32(head, (uint32_t)n);
    memcpy(head + 4, type, 4);
    uint32_t c = libdeflate_crc32(0, head + 4, 4);
    fwrite(head, 1, 8, f);
    if (n) c = libdeflate_crc32(c, data, n), fwrite(data, 1, n, f); /* (IEND's data is NULL, which libdeflate reads as a restart) */
    put32(crc, c);
    fwrite(crc, 1, 4, f);
}

/* The rows as PNG stores them before compression: a filter byte (1, "sub", or 0 for level 0),
 * then the row in RGB order, each byte less the one a pixel to its left when filtered. */
static void filter_rows(const jm_image *img, int sub, unsigned char *out)
{
    const int C = img->channels;
    const size_t rb = (size_t)img->width * C;
    for (int y = 0; y < img->height; y++) {
        const unsigned char *r = img->data + (size_t)y * img->stride;
        unsigned char *o = out + (size_t)y * (rb + 1);
        *o++ = (unsigned char)sub;
        if (C == 3)
            for (size_t x = 0; x < rb; x += 3) o[x] = r[x + 2], o[x + 1] = r[x + 1], o[x + 2] = r[x];
        else memcpy(o, r, rb);
        for (size_t x = rb; sub && x-- > (size_t)C;) o[x] = (unsigned char)(o[x] - o[x - C]);
    }
}

/* Runs of equal bytes as DEFLATE (RFC 1951): one dynamic-Huffman block whose code is fixed for
 * masks (a 258-byte repeat of the byte before: 2 bits; the literals 0 and 255: 3 bits; every other
 * literal and length: 10 or 11), so that a mask's long runs cost a pass over its bytes rather than
 * a match search at every byte. */
typedef struct {
    unsigned char *o;
    size_t n, cap;
    uint64_t acc;
    int nb;
} bits_t;

static void put_bits(bits_t *b, uint32_t v, int n)
{
    b->acc |= (uint64_t)v << b->nb, b->nb += n;
    while (b->nb >= 8) {
        if (b->n < b->cap) b->o[b->n] = (unsigned char)b->acc;
        b->n++, b->acc >>= 8, b->nb -= 8;
    }
}

/* Canonical codes (RFC 1951 3.2.2) of the lengths len[0..n), bit-reversed for an LSB-first stream. */
static void canonical(const unsigned char *len, int n, uint16_t *code)
{
    int count[16] = {0}, next[16] = {0};
    for (int s = 0; s < n; s++) count[len[s]]++;
    count[0] = 0;
    for (int l = 1, c = 0; l < 16; l++) next[l] = c = (c + count[l - 1]) << 1;
    for (int s = 0; s < n; s++) {
        if (!len[s]) continue;
        unsigned c = (unsigned)next[len[s]]++, r = 0;
        for (int k = 0; k < len[s]; k++) r = r << 1 | (c >> k & 1);
        code[s] = (uint16_t)r;
    }
}

/* The mask code's length of literal/length symbol s (0..285): a complete prefix code. */
static unsigned char mask_code_len(int s) { return s == 285 ? 1 : s == 0 || s == 255 ? 3 : (s >= 201 && s <= 254) ? 11 : 10; }

/* rows[0..n) as a zlib stream into out (at most cap bytes); its length, or 0 when it would not fit. */
static size_t rle_deflate(const unsigned char *rows, size_t n, unsigned char *out, size_t cap)
{
    static const uint16_t base[29] = {3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
    static const unsigned char extra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
    unsigned char len[286], cl_len[19] = {0};
    uint16_t code[286], cl_code[19];
    for (int s = 0; s < 286; s++) len[s] = mask_code_len(s);
    canonical(len, 286, code);
    cl_len[1] = cl_len[3] = cl_len[10] = cl_len[11] = 2; /* the code lengths' own code: the four lengths used, 2 bits each */
    canonical(cl_len, 19, cl_code);
    static const unsigned char order[19] = {16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
    bits_t b = {out, 0, cap, 0, 0};
    put_bits(&b, 0x0178, 16); /* zlib: deflate, 32 KB window, no dictionary (0x78 0x01, a multiple of 31) */
    put_bits(&b, 1 | 2 << 1, 3);                       /* the final block, dynamic Huffman */
    put_bits(&b, 286 - 257, 5), put_bits(&b, 0, 5), put_bits(&b, 18 - 4, 4); /* 286 literal/lengths, 1 distance, 18 code-length codes */
    for (int k = 0; k < 18; k++) put_bits(&b, cl_len[order[k]], 3);
    for (int s = 0; s < 286; s++) put_bits(&b, cl_code[len[s]], 2);
    put_bits(&b, cl_code[1], 2); /* the one distance code, 1 (distance 1): 1 bit */
    for (size_t i = 0; i < n && b.n <= cap;) {
        const unsigned char c = rows[i];
        size_t j = i + 1;
        while (j + 8 <= n) { /* the run's end, eight bytes at a time */
            uint64_t w;
            memcpy(&w, rows + j, 8);
            if (w != 0x0101010101010101ull * c) break;
            j += 8;
        }
        while (j < n && rows[j] == c) j++;
        put_bits(&b, code[c], len[c]);
        size_t r = j - i - 1;
        for (; r >= 258; r -= 258) put_bits(&b, code[285] | 0u << 1, 2); /* length 258, distance 1 (code 0, one bit) */
        if (r >= 3) {
            int k = 27;
            while (base[k] > r) k--;
            put_bits(&b, code[257 + k], len[257 + k]), put_bits(&b, (uint32_t)(r - base[k]), extra[k]), put_bits(&b, 0, 1);
        } else
            for (; r; r--) put_bits(&b, code[c], len[c]);
        i = j;
    }
    put_bits(&b, code[256], len[256]);
    if (b.nb) put_bits(&b, 0, 8 - b.nb);
    const uint32_t a = libdeflate_adler32(1, rows, n);
    for (int k = 3; k >= 0; k--) put_bits(&b, a >> (8 * k) & 255, 8);
    return b.n <= cap ? b.n : 0;
}

int jm_png_write(FILE *f, const char *path, const jm_image *img, int level)
{
    level = level < 0 ? 0 : level > 9 ? 9 : level;
    const size_t n = (size_t)img->height * ((size_t)img->width * img->channels + 1);
    /* grey images are masks: their runs straight into DEFLATE, unfiltered (rle_deflate: a 1920 x
     * 1080 mask with two highlights written in 0.45 ms against libdeflate's 3.4 at level 2, 3.4 KB
     * against 5.5, and inflated in 0.32 ms against 0.93); a grey image that is no mask at level 2,
     * where libdeflate finds long runs in half the time of level 1 */
    unsigned char *rows = malloc(n ? n : 1), *zbuf = NULL;
    size_t z = 0;
    if (!rows) return jm_nomem(path);
    if (level > 0 && img->channels == 1) { /* not a mask when its runs take over an eighth */
        if (!(zbuf = malloc(n / 8 + 1))) return free(rows), jm_nomem(path);
        filter_rows(img, 0, rows), z = rle_deflate(rows, n, zbuf, n / 8);
    }
    if (!z) { /* libdeflate, allocated only here */
        struct libdeflate_compressor *c = libdeflate_alloc_compressor(level == 1 && img->channels == 1 ? 2 : level);
        const size_t bound = c ? libdeflate_zlib_compress_bound(c, n) : 0;
        free(zbuf);
        if (!c || !(zbuf = malloc(bound ? bound : 1))) {
            libdeflate_free_compressor(c), free(rows);
            return jm_nomem(path);
        }
        filter_rows(img, level > 0, rows), z = libdeflate_zlib_compress(c, rows, n, zbuf, bound);
        libdeflate_free_compressor(c);
    }
    free(rows);
    if (!z) {
        free(zbuf);
        return jm_fail(JM_ERR_INTERNAL, "%s: cannot write PNG: compression failed", path);
    }
    unsigned char ihdr[13] = {0};
    put32(ihdr, (uint32_t)img->width), put32(ihdr + 4, (uint32_t)img->height);
    ihdr[8] = 8, ihdr[9] = img->channels == 3 ? 2 : 0; /* 8 bits, RGB or grey; deflate, filters per row, not interlaced */
    errno = 0;
    fwrite(SIGNATURE, 1, sizeof SIGNATURE, f);
    put_chunk(f, "IHDR", ihdr, sizeof ihdr);
    put_chunk(f, "IDAT", zbuf, z);
    put_chunk(f, "IEND", NULL, 0);
    free(zbuf);
    if (fflush(f) || ferror(f)) return jm_fail(JM_ERR_IO, "%s: cannot write PNG: %s", path, errno ? strerror(errno) : "write failed");
    return JM_OK;
}

int jm_png_write_file(const char *path, const jm_image *img)
{
    jm_atomic a;
    int rc = jm_atomic_open(&a, path);
    if (!rc && (rc = jm_png_write(a.f, path, img, 1))) jm_atomic_abort(&a);
    return rc ? rc : jm_atomic_commit(&a);
}

static int paeth(int a, int b, int c)
{
    const int p = a + b - c, pa = abs(p - a), pb = abs(p - b), pc = abs(p - c);
    return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

/* Undoes the five row filters in place (rows of rb bytes after their filter byte, bpp bytes a
 * pixel; the row above the first is zero); 0 when a filter byte is not one of them. */
static int unfilter(unsigned char *buf, int height, size_t rb, int bpp)
{
    unsigned char *zero = calloc(rb ? rb : 1, 1);
    const unsigned char *up = zero;
    int ok = zero != NULL;
    for (int y = 0; y < height && ok; y++) {
        unsigned char *r = buf + (size_t)y * (rb + 1) + 1;
        const size_t p = (size_t)bpp;
        switch (r[-1]) {
        case 0: break;
        case 1: /* a running sum per channel, kept in a register: adding in memory waits on the store just made */
            for (size_t k = 0; k < p; k++) {
                unsigned char acc = 0;
                for (size_t x = k; x < rb; x += p) acc = r[x] = (unsigned char)(r[x] + acc);
            }
            break;
        case 2: for (size_t x = 0; x < rb; x++) r[x] = (unsigned char)(r[x] + up[x]); break;
        case 3:
            for (size_t x = 0; x < rb; x++) r[x] = (unsigned char)(r[x] + (((x >= p ? r[x - p] : 0) + up[x]) >> 1));
            break;
        case 4:
            for (size_t x = 0; x < rb; x++) r[x] = (unsigned char)(r[x] + (x >= p ? paeth(r[x - p], up[x], up[x - p]) : up[x]));
            break;
        default: ok = 0;
        }
        up = r;
    }
    free(zero);
    return ok;
}

/* The file's bytes, or NULL (nothing said: OpenCV reads it again and reports). */
static unsigned char *slurp(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    long len = f && fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    unsigned char *b = len > 0 && fseek(f, 0, SEEK_SET) == 0 ? malloc((size_t)len) : NULL;
    if (b && fread(b, 1, (size_t)len, f) != (size_t)len) free(b), b = NULL;
    if (f) fclose(f);
    *n = b ? (size_t)len : 0;
    return b;
}

/* The plain file's size, kind and compressed data (its IDAT chunks joined), or 0 when it is not
 * plain or any chunk's CRC is wrong. */
static int parse(const unsigned char *b, size_t n, int *w, int *h, int *C, unsigned char **z, size_t *zn)
{
    *z = NULL, *zn = 0;
    if (n < 8 || memcmp(b, SIGNATURE, 8)) return 0;
    size_t at = 8, cap = 0;
    int ihdr = 0, iend = 0;
    while (!iend && at + 12 <= n) {
        const size_t len = get32(b + at);
        const unsigned char *type = b + at + 4, *data = type + 4;
        if (len > n - at - 12 || libdeflate_crc32(0, type, len + 4) != get32(data + len)) break;
        if (!memcmp(type, "IHDR", 4)) {
            if (len != 13 || data[8] != 8 || (data[9] != 0 && data[9] != 2) || data[10] || data[11] || data[12]) break;
            *w = (int)get32(data), *h = (int)get32(data + 4), *C = data[9] == 2 ? 3 : 1, ihdr = 1;
        } else if (!memcmp(type, "IDAT", 4) && ihdr) {
            if (*zn + len > cap) {
                unsigned char *g = realloc(*z, cap = 2 * (*zn + len));
                if (!g) break;
                *z = g;
            }
            memcpy(*z + *zn, data, len), *zn += len;
        } else if (!memcmp(type, "IEND", 4)) iend = 1;
        else if (!memcmp(type, "tRNS", 4) || (!(type[0] & 32) && memcmp(type, "PLTE", 4))) break; /* transparency, an unknown critical chunk */
        at += len + 12;
    }
    if (iend && ihdr && *zn && *w > 0 && *h > 0 && (double)*w * *h <= (double)(1 << 30)) return 1; /* OpenCV's own limit on pixels */
    free(*z), *z = NULL;
    return 0;
}

int jm_png_read_plain(const char *path, int channels, jm_image *out, int *done)
{
    *done = 0;
    size_t n, zn;
    int w = 0, h = 0, C = 0, rc = JM_OK;
    unsigned char *b = slurp(path, &n), *z = NULL, *rows = NULL;
    const int plain = b && parse(b, n, &w, &h, &C, &z, &zn);
    free(b);
    if (!plain) return JM_OK;
    const size_t rb = (size_t)w * C, rn = (size_t)h * (rb + 1);
    struct libdeflate_decompressor *d = libdeflate_alloc_decompressor();
    size_t got = 0;
    if (!d || !(rows = malloc(rn))) rc = jm_nomem(path);
    else if (libdeflate_zlib_decompress(d, z, zn, rows, rn, &got) == LIBDEFLATE_SUCCESS && got == rn && unfilter(rows, h, rb, C) &&
             !(rc = jm_image_alloc(out, w, h, channels))) {
        for (int y = 0; y < h; y++) {
            const unsigned char *r = rows + (size_t)y * (rb + 1) + 1;
            unsigned char *o = out->data + (size_t)y * out->stride;
            if (C == channels && C == 1) memcpy(o, r, rb);
            else if (C == 1)
                for (int x = 0; x < w; x++) o[3 * x] = o[3 * x + 1] = o[3 * x + 2] = r[x];
            else if (channels == 3)
                for (int x = 0; x < w; x++) o[3 * x] = r[3 * x + 2], o[3 * x + 1] = r[3 * x + 1], o[3 * x + 2] = r[3 * x];
            else /* libpng's grey, as OpenCV asks for it: png_set_rgb_to_gray(0.299, 0.587), 15-bit weights, truncated */
                for (int x = 0; x < w; x++) o[x] = (unsigned char)((9797u * r[3 * x] + 19234u * r[3 * x + 1] + 3737u * r[3 * x + 2]) >> 15);
        }
        *done = 1;
    }
    libdeflate_free_decompressor(d);
    free(z), free(rows);
    return rc;
}
