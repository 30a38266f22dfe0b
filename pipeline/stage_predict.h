#ifndef JM_STAGE_PREDICT_H
#define JM_STAGE_PREDICT_H

#include <stddef.h>

/* The lights of lights.json: dual quadrics and per-frame state (0 out, 1 on, 2 off). */
typedef struct {
    int n;
    double *Q;               /* n x 16 */
    unsigned char **state;   /* n arrays of nframes */
} jm_lights;

int jm_lights_load(const char *path, size_t nframes, jm_lights *L);
void jm_lights_free(jm_lights *L);

#endif
