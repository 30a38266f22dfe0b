/* The commands of the jolimas executable that live outside main.c. */
#ifndef JM_CLI_H
#define JM_CLI_H

#include "../run/config.h"

/* `jolimas detect IMAGE... -o DIR`: masks, overlays and detections.json for single images. */
int jm_cmd_detect(int nimages, char **images, const char *outdir, const jm_config *cfg);

#endif
