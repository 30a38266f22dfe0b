/* Plain PNGs (io/png.c): whatever the bytes, the decoder takes them whole or leaves them to OpenCV,
 * read as colour and as grey. */
#include "fuzz_common.h"
#include "io/png.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_write("f.png", data, size);
    char p[256];
    snprintf(p, sizeof p, "%s/f.png", fuzz_dir());
    for (int c = 1; c <= 3; c += 2) {
        jm_image im;
        int done;
        if (jm_png_read_plain(p, c, &im, &done) == 0 && done) jm_image_free(&im);
    }
    return 0;
}
