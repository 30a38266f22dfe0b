/* What every stage of `jolimas run` sees: the workspace, the inputs and the configuration. */
#ifndef JM_CONTEXT_H
#define JM_CONTEXT_H

#include "config.h"

typedef struct jm_ctx {
    char ws[4096];         /* workspace folder (exists) */
    char input[4096];      /* video file or image folder */
    char colmap_dir[4096]; /* existing COLMAP model to import, or "" */
    char model_ws[4096];   /* jolimas predict: the fitted workspace whose model is applied, or "" */
    int input_is_video;
    jm_config cfg;
} jm_ctx;

#endif
