#include "json.h"

#include "../core/status.h"
#include "fs.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int jm_json_save(const json_t *j, const char *path)
{
    char *s = json_dumps(j, JSON_SORT_KEYS | JSON_INDENT(2) | JSON_REAL_PRECISION(17));
    if (!s) return jm_fail(JM_ERR_NOMEM, "%s: cannot serialise JSON", path);
    size_t n = strlen(s);
    s[n] = '\n';
    int rc = jm_write_file_atomic(path, s, n + 1);
    free(s);
    return rc;
}

int jm_json_load(const char *path, json_t **out)
{
    json_error_t e;
    *out = json_load_file(path, 0, &e);
    if (!*out && e.line < 1) return jm_fail(JM_ERR_INPUT, "%s: cannot read: %s", path, jm_is_file(path) ? e.text : "no such file");
    if (!*out) return jm_fail(JM_ERR_INPUT, "%s:%d: %s", path, e.line, e.text);
    return JM_OK;
}

json_t *jm_json_darray(const double *v, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++) json_array_append_new(a, json_real(v[i]));
    return a;
}

int jm_json_get_darray(const json_t *a, double *v, int n)
{
    if (!json_is_array(a) || (int)json_array_size(a) != n) return jm_fail(JM_ERR_INPUT, "expected an array of %d numbers", n);
    for (int i = 0; i < n; i++) {
        json_t *x = json_array_get(a, (size_t)i);
        if (!json_is_number(x)) return jm_fail(JM_ERR_INPUT, "expected an array of %d numbers", n);
        v[i] = json_number_value(x);
    }
    return JM_OK;
}

json_t *jm_json_path(const json_t *o, const char *path)
{
    char buf[256];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *save = NULL, *t = strtok_r(buf, ".", &save); t && o; t = strtok_r(NULL, ".", &save))
        o = json_is_array(o) ? json_array_get(o, strtoul(t, NULL, 10)) : json_object_get(o, t);
    return (json_t *)o;
}

double jm_json_num(const json_t *o, const char *path)
{
    const json_t *v = jm_json_path(o, path);
    return json_is_number(v) ? json_number_value(v) : NAN;
}
