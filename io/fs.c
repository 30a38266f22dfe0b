#include "fs.h"

#include "../core/status.h"

#include <ctype.h>
#include <limits.h>
#include <stdarg.h>
#include <dirent.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

int jm_atomic_open(jm_atomic *a, const char *path)
{
    memset(a, 0, sizeof *a);
    if (snprintf(a->path, sizeof a->path, "%s", path) >= (int)sizeof a->path ||
        snprintf(a->tmp, sizeof a->tmp, "%s.tmp.XXXXXX", path) >= (int)sizeof a->tmp)
        return jm_fail(JM_ERR_IO, "%s: path too long", path);
    int fd = mkstemp(a->tmp);
    if (fd < 0) return jm_fail(JM_ERR_IO, "%s: cannot create file: %s", path, strerror(errno));
    fchmod(fd, 0644);
    a->f = fdopen(fd, "wb");
    if (!a->f) {
        close(fd);
        unlink(a->tmp);
        return jm_fail(JM_ERR_IO, "%s: cannot open file: %s", path, strerror(errno));
    }
    return JM_OK;
}

int jm_atomic_commit(jm_atomic *a)
{
    int bad = ferror(a->f) || fflush(a->f) != 0 || fsync(fileno(a->f)) != 0;
    int err = errno;
    if (fclose(a->f) != 0 && !bad) {
        bad = 1;
        err = errno;
    }
    a->f = NULL;
    if (!bad && rename(a->tmp, a->path) != 0) {
        bad = 1;
        err = errno;
    }
    if (bad) {
        unlink(a->tmp);
        return jm_fail(JM_ERR_IO, "%s: cannot write file: %s", a->path, strerror(err));
    }
    return JM_OK;
}

void jm_atomic_abort(jm_atomic *a)
{
    if (a->f) fclose(a->f);
    a->f = NULL;
    if (a->tmp[0]) unlink(a->tmp);
}

int jm_write_file_atomic(const char *path, const void *data, size_t len)
{
    jm_atomic a;
    int rc = jm_atomic_open(&a, path);
    if (rc) return rc;
    if (len && fwrite(data, 1, len, a.f) != len) {
        int err = errno;
        jm_atomic_abort(&a);
        return jm_fail(JM_ERR_IO, "%s: cannot write file: %s", path, strerror(err));
    }
    return jm_atomic_commit(&a);
}

int jm_read_file(const char *path, char **data, size_t *len)
{
    *data = NULL;
    FILE *f = fopen(path, "rb");
    if (!f) return jm_fail(JM_ERR_INPUT, "%s: cannot open: %s", path, strerror(errno));
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        n += fread(buf + n, 1, cap - n - 1, f);
        if (n < cap - 1) break;
        cap *= 2;
        char *nb = realloc(buf, cap);
        if (!nb) free(buf);
        buf = nb;
    }
    int bad = ferror(f);
    fclose(f);
    if (!buf) return jm_nomem(path);
    if (bad) {
        free(buf);
        return jm_fail(JM_ERR_INPUT, "%s: read error", path);
    }
    buf[n] = '\0';
    *data = buf;
    if (len) *len = n;
    return JM_OK;
}

int jm_mkdir_p(const char *path)
{
    char tmp[4096];
    if (snprintf(tmp, sizeof tmp, "%s", path) >= (int)sizeof tmp)
        return jm_fail(JM_ERR_IO, "%s: path too long", path);
    for (char *p = tmp + 1; *p; p++) {
        if (*p != '/') continue;
        *p = '\0';
        if (mkdir(tmp, 0755) != 0 && errno != EEXIST)
            return jm_fail(JM_ERR_IO, "%s: cannot create folder: %s", tmp, strerror(errno));
        *p = '/';
    }
    if (mkdir(tmp, 0755) != 0 && errno != EEXIST)
        return jm_fail(JM_ERR_IO, "%s: cannot create folder: %s", tmp, strerror(errno));
    if (!jm_is_dir(tmp)) return jm_fail(JM_ERR_IO, "%s: exists and is not a folder", tmp);
    return JM_OK;
}

int jm_remove_tree(const char *path)
{
    struct stat st;
    if (lstat(path, &st) != 0) return errno == ENOENT ? JM_OK : jm_fail(JM_ERR_IO, "%s: %s", path, strerror(errno));
    if (S_ISDIR(st.st_mode)) {
        DIR *d = opendir(path);
        if (!d) return jm_fail(JM_ERR_IO, "%s: cannot open folder: %s", path, strerror(errno));
        struct dirent *e;
        int rc = JM_OK;
        while (rc == JM_OK && (e = readdir(d))) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
            char sub[4096];
            rc = jm_path_join(sub, sizeof sub, path, e->d_name);
            if (rc == JM_OK) rc = jm_remove_tree(sub);
        }
        closedir(d);
        if (rc) return rc;
        if (rmdir(path) != 0) return jm_fail(JM_ERR_IO, "%s: cannot remove: %s", path, strerror(errno));
        return JM_OK;
    }
    if (unlink(path) != 0) return jm_fail(JM_ERR_IO, "%s: cannot remove: %s", path, strerror(errno));
    return JM_OK;
}

int jm_remove_temp_files(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d) return JM_OK;
    struct dirent *e;
    int rc = JM_OK;
    while ((e = readdir(d))) {
        if (strstr(e->d_name, ".tmp.") || !strncmp(e->d_name, "tmp.", 4)) {
            char sub[4096];
            if (jm_path_join(sub, sizeof sub, dir, e->d_name) == JM_OK && jm_is_file(sub) && unlink(sub) != 0)
                rc = jm_fail(JM_ERR_IO, "%s: cannot remove: %s", sub, strerror(errno));
        }
    }
    closedir(d);
    return rc;
}

bool jm_is_dir(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

bool jm_is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

int jm_path_fmt(char *out, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(out, n, fmt, ap);
    va_end(ap);
    if (w < 0 || (size_t)w >= n) return jm_fail(JM_ERR_INPUT, "%.200s...: path too long", out);
    return JM_OK;
}

int jm_path_join(char *out, size_t n, const char *a, const char *b)
{
    size_t la = strlen(a);
    int w = (la && a[la - 1] == '/') ? snprintf(out, n, "%s%s", a, b) : snprintf(out, n, "%s/%s", a, b);
    if (w < 0 || (size_t)w >= n) return jm_fail(JM_ERR_INPUT, "%s/%s: path too long", a, b);
    return JM_OK;
}

/* Appends the components of `rest` to the canonical `out`, folding "." and "..". */
static int append_lexical(char *out, size_t n, const char *rest)
{
    size_t len = strlen(out);
    for (const char *p = rest; *p;) {
        while (*p == '/') p++;
        const char *e = strchr(p, '/');
        size_t cl = e ? (size_t)(e - p) : strlen(p);
        if (cl == 0) break;
        if (cl == 1 && p[0] == '.') {
        } else if (cl == 2 && p[0] == '.' && p[1] == '.') {
            char *s = strrchr(out, '/');
            len = s && s != out ? (size_t)(s - out) : 1;
            out[len] = '\0';
        } else {
            if (len + cl + 2 > n) return jm_fail(JM_ERR_INPUT, "%s: path too long", rest);
            if (len > 1) out[len++] = '/';
            memcpy(out + len, p, cl);
            len += cl;
            out[len] = '\0';
        }
        p += cl;
    }
    return JM_OK;
}

int jm_path_resolve(const char *path, char *out, size_t n)
{
    char abs[4096], head[4096], real[PATH_MAX];
    if (path[0] == '/') {
        if (snprintf(abs, sizeof abs, "%s", path) >= (int)sizeof abs) return jm_fail(JM_ERR_INPUT, "%s: path too long", path);
    } else {
        char cwd[4096];
        if (!getcwd(cwd, sizeof cwd)) return jm_fail(JM_ERR_INPUT, "%s: cannot read the current folder: %s", path, strerror(errno));
        if (snprintf(abs, sizeof abs, "%s/%s", cwd, path) >= (int)sizeof abs) return jm_fail(JM_ERR_INPUT, "%s: path too long", path);
    }
    /* the longest prefix that exists, cut at a '/' */
    snprintf(head, sizeof head, "%s", abs);
    size_t cut = strlen(head);
    for (;;) {
        if (realpath(head[0] ? head : "/", real)) break;
        char *s = strrchr(head, '/');
        if (!s) return jm_fail(JM_ERR_INPUT, "%s: cannot resolve path", path);
        *s = '\0';
        cut = (size_t)(s - head);
    }
    if (strlen(real) + 1 > n) return jm_fail(JM_ERR_INPUT, "%s: path too long", path);
    memcpy(out, real, strlen(real) + 1);
    return append_lexical(out, n, abs + cut);
}

void jm_path_fold(char *path)
{
    const int abs = path[0] == '/';
    char *out = path + abs, *p = path;
    size_t depth = 0; /* components written that a ".." may take back */
    while (*p) {
        while (*p == '/') p++;
        if (!*p) break;
        char *e = p;
        while (*e && *e != '/') e++;
        const size_t len = (size_t)(e - p);
        const int dot = len == 1 && p[0] == '.', up = len == 2 && p[0] == '.' && p[1] == '.';
        if (up && depth) { /* back over the last component and the slash before it */
            while (out > path + abs && out[-1] != '/') out--;
            if (out > path + abs) out--;
            depth--;
        } else if (!dot && !(up && abs)) { /* "/.." is "/"; a relative path keeps its leading ".." */
            if (out > path + abs) *out++ = '/';
            memmove(out, p, len);
            out += len;
            depth += !up;
        }
        p = e;
    }
    if (out == path) *out++ = '.';
    *out = '\0';
}

bool jm_path_is_within(const char *p, const char *dir)
{
    size_t ld = strlen(dir);
    if (ld == 1 && dir[0] == '/') return p[0] == '/';
    return !strncmp(p, dir, ld) && (p[ld] == '\0' || p[ld] == '/');
}

const char *jm_path_base(const char *path)
{
    const char *s = strrchr(path, '/');
    return s ? s + 1 : path;
}

void jm_path_stem(char *out, size_t n, const char *path)
{
    snprintf(out, n, "%s", jm_path_base(path));
    char *dot = strrchr(out, '.');
    if (dot && dot != out) *dot = '\0';
}

static int has_ext(const char *name, const char *const *exts)
{
    const char *dot = strrchr(name, '.');
    if (!dot) return 0;
    char low[16];
    size_t i = 0;
    for (; dot[i] && i < sizeof low - 1; i++) low[i] = (char)tolower((unsigned char)dot[i]);
    low[i] = '\0';
    for (; *exts; exts++)
        if (!strcmp(low, *exts)) return 1;
    return 0;
}

static int cmp_str(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

int jm_list_files(const char *dir, const char *const *exts, char ***names, size_t *count)
{
    *names = NULL;
    *count = 0;
    DIR *d = opendir(dir);
    if (!d) return jm_fail(JM_ERR_INPUT, "%s: cannot open folder: %s", dir, strerror(errno));
    size_t cap = 0, n = 0;
    char **v = NULL;
    struct dirent *e;
    int rc = JM_OK;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.' || !has_ext(e->d_name, exts)) continue;
        char full[4096];
        if (jm_path_join(full, sizeof full, dir, e->d_name) || !jm_is_file(full)) continue;
        if (n == cap) {
            cap = cap ? 2 * cap : 64;
            char **nv = realloc(v, cap * sizeof *v);
            if (!nv) { rc = JM_ERR_NOMEM; break; }
            v = nv;
        }
        if (!(v[n] = strdup(e->d_name))) { rc = JM_ERR_NOMEM; break; }
        n++;
    }
    closedir(d);
    if (rc) {
        jm_free_list(v, n);
        return jm_fail(rc, "%s: out of memory listing folder", dir);
    }
    if (n) qsort(v, n, sizeof *v, cmp_str);
    *names = v;
    *count = n;
    return JM_OK;
}

void jm_free_list(char **names, size_t count)
{
    for (size_t i = 0; names && i < count; i++) free(names[i]);
    free(names);
}

int jm_dir_first_entry(const char *dir, int (*skip)(const char *), char *first, size_t n)
{
    DIR *d = opendir(dir);
    if (!d) return 0;
    struct dirent *e;
    int found = 0;
    while (!found && (e = readdir(d)))
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..") && !(skip && skip(e->d_name))) {
            snprintf(first, n, "%s", e->d_name);
            found = 1;
        }
    closedir(d);
    return found;
}

const char *const jm_image_exts[] = {".png", ".jpg", ".jpeg", ".tif", ".tiff", NULL};
const char *const jm_video_exts[] = {".mp4", ".mov", ".avi", ".mkv", ".m4v", ".webm", NULL};

int jm_has_ext(const char *path, const char *const *exts)
{
    const char *slash = strrchr(path, '/'), *dot = strrchr(path, '.');
    if (!dot || (slash && dot < slash)) return 0;
    for (const char *const *e = exts; *e; e++)
        if (!strcasecmp(dot, *e)) return 1;
    return 0;
}
