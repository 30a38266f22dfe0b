/* JSON files through jansson: stable (sorted keys, indented), atomic save and checked load. */
#ifndef JM_JSON_H
#define JM_JSON_H

#include <jansson.h>

/* Saves `j` to `path` atomically with sorted keys and 2-space indent. Does not take ownership. */
int jm_json_save(const json_t *j, const char *path);
/* j serialised as jm_json_save writes it (no final newline; caller frees). */
char *jm_json_dump(const json_t *j);
/* Writes {"key": [items]} byte for byte as jm_json_save would, from each item's jm_json_dump:
 * a long list is kept as text, not as a tree (key: plain, without characters to escape). */
int jm_json_save_items(const char *path, const char *key, char *const *items, size_t n);
/* Calls fn on each item of the array `key` of the object in `path`, in order, one item's tree at
 * a time (a file jm_json_save_items wrote, {"key": [...]} first, is never held as a whole tree;
 * another layout is loaded whole). *n gets the items seen; fn's error stops the walk. */
int jm_json_load_items(const char *path, const char *key, int (*fn)(void *user, size_t i, const json_t *item), void *user, size_t *n);

/* Loads `path`; on failure returns JM_ERR_INPUT with "path:line: reason". The caller owns *out. */
int jm_json_load(const char *path, json_t **out);

/* Array of n doubles (new reference). */
json_t *jm_json_darray(const double *v, int n);

/* Reads exactly n numbers from a JSON array into v; JM_ERR_INPUT ("expected an array of n
 * numbers") otherwise, which callers usually replace with their own message naming the file. */
int jm_json_get_darray(const json_t *a, double *v, int n);

/* The value at a dotted path of object keys and array indices ("lights.per_light.0.centre_error_m"),
 * or NULL when there is none. */
json_t *jm_json_path(const json_t *o, const char *path);
/* The number there, or NaN when there is none. */
double jm_json_num(const json_t *o, const char *path);

#endif
