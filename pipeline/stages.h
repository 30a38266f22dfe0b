/* The stage table of `jolimas run`. */
#ifndef JM_STAGES_H
#define JM_STAGES_H

#include "runner.h"

extern const jm_stage jm_pipeline_stages[];
extern const size_t jm_pipeline_stage_count;

#endif
