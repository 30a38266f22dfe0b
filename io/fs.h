/* File-system helpers: atomic writes (temp file in the same folder, then rename), folders. */
#ifndef JM_FS_H
#define JM_FS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

/* An output file being written: data goes to `tmp`, and only jm_atomic_commit makes `path` appear. */
typedef struct {
    FILE *f;
    char path[4096];
    char tmp[4096];
} jm_atomic;

/* Opens a temp file beside `path` for writing. On failure sets the message and returns JM_ERR_IO. */
int jm_atomic_open(jm_atomic *a, const char *path);
/* Flushes, fsyncs, closes and renames onto the target. On any failure removes the temp file. */
int jm_atomic_commit(jm_atomic *a);
/* Closes and removes the temp file (safe to call after a failed commit). */
void jm_atomic_abort(jm_atomic *a);

/* Writes `len` bytes to `path` atomically. */
int jm_write_file_atomic(const char *path, const void *data, size_t len);

/* Reads a whole file into a malloc'ed NUL-terminated buffer the caller frees; *len may be NULL. */
int jm_read_file(const char *path, char **data, size_t *len);

/* Creates a folder and its parents (like mkdir -p). */
int jm_mkdir_p(const char *path);

/* Removes a file or a folder tree; a missing path is success. */
int jm_remove_tree(const char *path);

/* Removes leftover temp files (`*.tmp.*` from jm_atomic, `tmp.<pid>*` from OpenEXR) in a folder. */
int jm_remove_temp_files(const char *dir);

bool jm_is_dir(const char *path);

/* The first entry of folder dir other than "." and ".." for which skip() is false (skip may be
 * NULL) into first; returns 1 when there is one, 0 when there is none or dir cannot be read. */
int jm_dir_first_entry(const char *dir, int (*skip)(const char *), char *first, size_t n);
bool jm_is_file(const char *path);

/* snprintf into out (size n) of a path; JM_ERR_INPUT ("<the start>...: path too long") if it
 * does not fit, never a silently cut path. */
int jm_path_fmt(char *out, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* snprintf into out (size n) of "a/b"; returns JM_ERR_INPUT if it does not fit. */
int jm_path_join(char *out, size_t n, const char *a, const char *b);

/* The absolute, canonical form of a path that may not exist yet: the longest existing prefix
 * through realpath (symlinks and `..` resolved), the rest appended with `.` and `..` folded.
 * Returns JM_ERR_INPUT with a message if it does not fit or cannot be resolved. */
int jm_path_resolve(const char *path, char *out, size_t n);

/* Folds path's "." and ".." components and repeated slashes in place, lexically (no link is
 * followed): "/a/b/../c/./d" -> "/a/c/d". */
void jm_path_fold(char *path);

/* Whether canonical path `p` is `dir` or lies below it (both as given by jm_path_resolve). */
bool jm_path_is_within(const char *p, const char *dir);

/* Pointer to the last component of a path (inside `path`). */
const char *jm_path_base(const char *path);

/* Copies the file name without its extension into out. */
void jm_path_stem(char *out, size_t n, const char *path);

/* The file endings jolimas reads as images (png, jpg, tiff) and as videos, lower case,
 * NULL-terminated; jm_has_ext: whether path's ending is one of exts, in any case. */
extern const char *const jm_image_exts[];
extern const char *const jm_video_exts[];
int jm_has_ext(const char *path, const char *const *exts);

/* Sorted list of the regular files in dir whose lower-cased extension is in `exts`
 * (a NULL-terminated list such as {".png", ".jpg", NULL}). The caller frees with jm_free_list. */
int jm_list_files(const char *dir, const char *const *exts, char ***names, size_t *count);
void jm_free_list(char **names, size_t count);

#endif
