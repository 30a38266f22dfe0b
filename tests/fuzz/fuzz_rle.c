/* COCO RLE strings: whatever decodes re-encodes to a string that decodes to the same mask. */
#include "fuzz_common.h"
#include "io/rle.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 2) return 0;
    int w = 1 + data[0] % 64, h = 1 + data[1] % 64;
    char *s = malloc(size - 1);
    memcpy(s, data + 2, size - 2);
    s[size - 2] = '\0';
    unsigned char *a = malloc((size_t)w * h), *b = malloc((size_t)w * h);
    char *t = NULL;
    if (jm_rle_decode(s, w, h, a) == 0 && jm_rle_encode(a, w, h, (size_t)w, 127, &t, NULL) == 0) {
        if (jm_rle_decode(t, w, h, b) != 0 || memcmp(a, b, (size_t)w * h)) abort();
    }
    free(t), free(s), free(a), free(b);
    return 0;
}
