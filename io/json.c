#include "json.h"

#include "../core/status.h"
#include "fs.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SAVE_FLAGS (JSON_SORT_KEYS | JSON_INDENT(2) | JSON_REAL_PRECISION(17))

char *jm_json_dump(const json_t *j) { return json_dumps(j, SAVE_FLAGS); }

int jm_json_save_items(const char *path, const char *key, char *const *items, size_t n)
{
    size_t len = strlen(key) + 32, at = 0;
    for (size_t i = 0; i < n; i++) {
        len += strlen(items[i]) + 8;
        for (const char *c = items[i]; *c; c++) len += 4 * (*c == '\n');
    }
    char *s = malloc(len);
    if (!s) return jm_fail(JM_ERR_NOMEM, "%s: cannot serialise JSON", path);
    at += (size_t)sprintf(s, "{\n  \"%s\": [", key);
    for (size_t i = 0; i < n; i++) {
        at += (size_t)sprintf(s + at, "%s\n    ", i ? "," : "");
        for (const char *c = items[i]; *c; c++) { /* one level deeper: 4 more spaces after every line break */
            s[at++] = *c;
            if (*c == '\n') memcpy(s + at, "    ", 4), at += 4;
        }
    }
    at += (size_t)sprintf(s + at, "%s]\n}\n", n ? "\n  " : "");
    int rc = jm_write_file_atomic(path, s, at);
    free(s);
    return rc;
}

int jm_json_save(const json_t *j, const char *path)
{
    char *s = jm_json_dump(j);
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

static const char *skip_ws(const char *p, const char *end)
{
    while (p < end && (*p == ' ' || *p == '\n' || *p == '\t' || *p == '\r')) p++;
    return p;
}

/* The 1-based line of byte p of text. */
static int line_of(const char *text, const char *p)
{
    int line = 1;
    for (const char *c = text; c < p; c++) line += *c == '\n';
    return line;
}

int jm_json_load_items(const char *path, const char *key, int (*fn)(void *user, size_t i, const json_t *item), void *user, size_t *n)
{
    char *text;
    size_t len;
    *n = 0;
    int rc = jm_read_file(path, &text, &len);
    if (rc) return rc;
    const char *p = skip_ws(text, text + len), *end = text + len;
    json_error_t e;
    json_t *k = NULL;
    if (p < end && *p == '{') p = skip_ws(p + 1, end), k = json_loadb(p, (size_t)(end - p), JSON_DECODE_ANY | JSON_DISABLE_EOF_CHECK, &e);
    int ok = json_is_string(k) && !strcmp(json_string_value(k), key);
    json_decref(k);
    if (ok) p = skip_ws(p + e.position, end), ok = p < end && *p == ':';
    if (ok) p = skip_ws(p + 1, end), ok = p < end && *p == '[';
    if (!ok) { /* not laid out as {"key": [...]} first: the whole tree */
        free(text);
        json_t *j;
        if ((rc = jm_json_load(path, &j))) return rc;
        const json_t *a = json_object_get(j, key);
        if (!json_is_array(a)) rc = jm_fail(JM_ERR_INPUT, "%s: no array \"%s\"", path, key);
        for (size_t i = 0; !rc && i < json_array_size(a); i++) rc = fn(user, i, json_array_get(a, i)), *n = i + 1;
        json_decref(j);
        return rc;
    }
    for (p = skip_ws(p + 1, end); !rc && p < end && *p != ']';) { /* one item's tree at a time */
        json_t *item = json_loadb(p, (size_t)(end - p), JSON_DECODE_ANY | JSON_DISABLE_EOF_CHECK, &e);
        if (!item) {
            rc = jm_fail(JM_ERR_INPUT, "%s:%d: %s", path, line_of(text, p) + e.line - 1, e.text);
            break;
        }
        rc = fn(user, (*n)++, item);
        json_decref(item);
        p = skip_ws(p + e.position, end);
        if (p < end && *p == ',') p = skip_ws(p + 1, end);
        else if (p >= end || *p != ']') rc = rc ? rc : jm_fail(JM_ERR_INPUT, "%s:%d: expected , or ] after item %zu", path, line_of(text, p), *n);
    }
    if (!rc && p >= end) rc = jm_fail(JM_ERR_INPUT, "%s: unterminated array \"%s\"", path, key);
    free(text);
    return rc;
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
