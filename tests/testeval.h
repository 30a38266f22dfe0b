/* For tests that judge a workspace: jolimas eval run on it, and the JSON it wrote. */
#ifndef JM_TESTEVAL_H
#define JM_TESTEVAL_H

#include "testutil.h"

#include "io/json.h"
#include "core/status.h"

/* jolimas eval WS GT -o dir/eval.json; fails the test unless it exits 0. The caller frees. */
static inline json_t *jm_test_eval(const char *dir, const char *ws, const char *gt)
{
    char args[2048], p[1024], err[4096];
    json_t *r;
    snprintf(p, sizeof p, "%s/eval.json", dir);
    snprintf(args, sizeof args, "eval %s %s -o %s -q", ws, gt, p);
    int rc = jm_test_jolimas(dir, NULL, args, err, sizeof err);
    if (rc) fail_msg("jolimas %s: exit %d: %s", args, rc, err);
    if (jm_json_load(p, &r)) fail_msg("%s", jm_last_error());
    return r;
}

#endif
