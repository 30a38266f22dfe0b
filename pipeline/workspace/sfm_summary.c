#include "sfm_summary.h"

#include "../../core/status.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "workspace.h"

#define SUMMARY_FILE "sfm/summary.json"

int jm_sfm_summary_save(const char *ws, const json_t *summary)
{
    char p[4096];
    int rc = jm_ws_path(p, sizeof p, ws, SUMMARY_FILE);
    return rc ? rc : jm_json_save(summary, p);
}

int jm_sfm_summary_load(const char *ws, json_t **summary)
{
    char p[4096];
    *summary = NULL;
    int rc = jm_ws_path(p, sizeof p, ws, SUMMARY_FILE);
    if (!rc && jm_is_file(p)) rc = jm_json_load(p, summary);
    return rc;
}
