#include "workspace.h"

#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../core/status.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const jm_stage_names[] = {JM_STAGES(JM_STAGE_NAME_) NULL};

int jm_ws_has_file(const char *ws, const char *rel)
{
    char p[4096];
    return !jm_path_join(p, sizeof p, ws, rel) && jm_is_file(p);
}

int jm_ws_path(char *out, size_t n, const char *ws, const char *rel)
{
    return jm_path_join(out, n, ws, rel) ? jm_fail(JM_ERR_IO, "%s/%s: path too long", ws, rel) : JM_OK;
}

int jm_ws_stem_path(char *out, size_t n, const char *dir, const char *image_name, const char *ext)
{
    char stem[1024], file[1100];
    jm_path_stem(stem, sizeof stem, image_name);
    snprintf(file, sizeof file, "%s%s", stem, ext);
    return jm_path_join(out, n, dir, file);
}

int jm_parse_frame_ranges(const char *spec, size_t nframes, unsigned char *allowed)
{
    if (!strcmp(spec, "all") || !spec[0]) {
        memset(allowed, 1, nframes);
        return JM_OK;
    }
    memset(allowed, 0, nframes);
    const char *p = spec;
    while (*p) {
        char *end;
        long a = strtol(p, &end, 10), b;
        if (end == p || a < 1) return jm_fail(JM_ERR_USAGE, "quadrics.fit_frames = '%s': expected ranges like 1-21,25", spec);
        p = end;
        b = a;
        if (*p == '-') {
            b = strtol(p + 1, &end, 10);
            if (end == p + 1 || b < a) return jm_fail(JM_ERR_USAGE, "quadrics.fit_frames = '%s': bad range", spec);
            p = end;
        }
        for (long i = a; i <= b && (size_t)i <= nframes; i++) allowed[i - 1] = 1;
        if (*p == ',') p++;
        else if (*p) return jm_fail(JM_ERR_USAGE, "quadrics.fit_frames = '%s': expected ranges like 1-21,25", spec);
    }
    return JM_OK;
}
