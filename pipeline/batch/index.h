/* ROOT/index.json and ROOT/index.html of a batch. */
#ifndef JM_BATCH_INDEX_H
#define JM_BATCH_INDEX_H

#include "list.h"

/* ROOT/index.json and ROOT/index.html; active[i] (NULL: none) overrides a capture's state with
 * what the scheduler says (JM_BATCH_RUNNING or JM_BATCH_PENDING), or is -1. */
int jm_batch_write_index(const jm_batch *b, const int *active);

#endif
