#include "status.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

static _Thread_local char jm_errbuf[2048];

int jm_fail(int status, const char *fmt, ...)
{
    /* format into a scratch buffer first: callers often prefix the current message,
     * jm_fail(rc, "%s: %s", path, jm_last_error()) */
    char tmp[sizeof jm_errbuf];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    memcpy(jm_errbuf, tmp, sizeof tmp);
    return status;
}

const char *jm_last_error(void) { return jm_errbuf; }

void jm_clear_error(void) { jm_errbuf[0] = '\0'; }

int jm_nomem(const char *where)
{
    return where ? jm_fail(JM_ERR_NOMEM, "%s: out of memory", where) : jm_fail(JM_ERR_NOMEM, "out of memory");
}

int jm_outcome_set(jm_outcome *o, int rc)
{
    o->rc = rc;
    if (rc) snprintf(o->msg, sizeof o->msg, "%s", jm_errbuf);
    return rc;
}

int jm_outcome_raise(const jm_outcome *o, size_t n, size_t *at)
{
    for (size_t i = 0; i < n; i++)
        if (o[i].rc) {
            if (at) *at = i;
            return jm_fail(o[i].rc, "%s", o[i].msg);
        }
    return JM_OK;
}

int jm_exit_code(int status)
{
    switch (status) {
    case JM_OK: return 0;
    case JM_ERR_USAGE: return 2;
    case JM_ERR_INPUT: return 3;
    case JM_ERR_COLMAP: return 4;
    case JM_ERR_GEOMETRY: return 5;
    case JM_ERR_IO: return 6;
    case JM_ERR_BATCH: return 8;
    default: return 1;
    }
}
