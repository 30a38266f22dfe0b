/* jolimas batch's capture lists (shell-like quoting, options, names). */
#include "fuzz_common.h"
#include "pipeline/batch/batch.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_write("list.txt", data, size);
    char p[256];
    snprintf(p, sizeof p, "%s/list.txt", fuzz_dir());
    jm_batch b;
    if (jm_batch_parse(p, "/nonexistent/root", NULL, &b) == 0) jm_batch_free(&b);
    return 0;
}
