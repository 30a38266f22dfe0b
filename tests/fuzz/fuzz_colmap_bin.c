/* COLMAP binary models: the first 6 bytes give the lengths (2 bytes each, little-endian) of
 * cameras.bin and images.bin; points3D.bin is the rest. */
#include "fuzz_common.h"
#include "sfm/colmap_model.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 6) return 0;
    size_t a = (size_t)data[0] | (size_t)data[1] << 8, b = (size_t)data[2] | (size_t)data[3] << 8, off = 6;
    size -= 6;
    if (a > size) a = size;
    if (b > size - a) b = size - a;
    fuzz_write("cameras.bin", data + off, a);
    fuzz_write("images.bin", data + off + a, b);
    fuzz_write("points3D.bin", data + off + a + b, size - a - b);
    jm_colmap_model m;
    if (jm_colmap_read(fuzz_dir(), &m) == 0) jm_colmap_free(&m);
    return 0;
}
