/* COLMAP text models: the input is cameras.txt, images.txt and points3D.txt separated by '\x01'. */
#include "fuzz_common.h"
#include "sfm/colmap_model.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const uint8_t *p[3];
    size_t n[3];
    fuzz_split3(data, size, 1, p, n);
    static const char *const names[3] = {"cameras.txt", "images.txt", "points3D.txt"};
    for (int k = 0; k < 3; k++) fuzz_write(names[k], p[k], n[k]);
    jm_colmap_model m;
    if (jm_colmap_read(fuzz_dir(), &m) == 0) {
        for (size_t i = 0; i < m.nimages; i++) (void)jm_colmap_image_by_name(&m, m.images[i].name);
        jm_colmap_free(&m);
    }
    return 0;
}
