/* Our JSON files read back by later stages: frames.json and lights.json. */
#include "fuzz_common.h"
#include "io/fs.h"
#include "pipeline/workspace/lights_file.h"
#include "pipeline/workspace/frames_file.h"
#include "pipeline/workspace/workspace.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_write("frames.json", data, size);
    fuzz_write("lights.json", data, size);
    char **names;
    size_t n;
    if (jm_frames_file_names(fuzz_dir(), &names, &n) == 0) jm_free_list(names, n);
    jm_lights L;
    for (size_t frames = 0; frames < 4; frames += 3)
        if (jm_lights_load(fuzz_dir(), frames, &L) == 0) jm_lights_free(&L);
    unsigned char allowed[8];
    char *spec = malloc(size + 1);
    memcpy(spec, data, size);
    spec[size] = '\0';
    jm_parse_frame_ranges(spec, sizeof allowed, allowed);
    free(spec);
    return 0;
}
