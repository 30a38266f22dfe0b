#include "guard.h"

#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../core/status.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define LOCK_NAME "jolimas.lock"

#define MANIFEST "manifest.json"

const char jm_guard_eval_file[] = "eval.json";
const char *const jm_guard_root_files[] = {MANIFEST, "config.ini", LOCK_NAME, "logs", jm_guard_eval_file, NULL};

/* A folder holding only a lock file (and temp files of its manifest or its config.ini) is a
 * workspace another run is creating right now, or one killed then: the lock decides. */
static int is_lock_or_temp(const char *name)
{
    return !strcmp(name, LOCK_NAME) || (!strncmp(name, MANIFEST ".tmp.", 18) && strlen(name) == 24) ||
           (!strncmp(name, "config.ini.tmp.", 15) && strlen(name) == 21);
}

int jm_manifest_load(const char *ws, json_t **m)
{
    char path[4096];
    *m = NULL;
    int rc = jm_path_join(path, sizeof path, ws, MANIFEST);
    if (rc) return rc;
    if (!jm_is_file(path)) {
        *m = json_object();
        return *m ? JM_OK : jm_nomem(NULL);
    }
    json_t *j = NULL;
    if (jm_json_load(path, &j) != JM_OK || !json_is_object(j)) {
        if (j) json_decref(j);
        return jm_fail(JM_ERR_INPUT, "%s: unreadable manifest, so jolimas cannot tell which files it wrote; give -o a new folder",
                       path);
    }
    *m = j;
    return JM_OK;
}

int jm_manifest_save(const char *ws, const json_t *m)
{
    char path[4096];
    int rc = jm_path_join(path, sizeof path, ws, MANIFEST);
    return rc ? rc : jm_json_save(m, path);
}

static int take_lock(jm_guard *g)
{
    char path[4200];
    int rc = jm_path_join(path, sizeof path, g->root, LOCK_NAME);
    if (rc) return rc;
    for (int tries = 0; tries < 10; tries++) {
        int fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd < 0) return jm_fail(JM_ERR_IO, "%s: cannot create the lock file: %s", path, strerror(errno));
        struct flock fl = {.l_type = F_WRLCK, .l_whence = SEEK_SET};
        if (fcntl(fd, F_SETLK, &fl) != 0) {
            int err = errno;
            struct flock q = {.l_type = F_WRLCK, .l_whence = SEEK_SET};
            long holder = fcntl(fd, F_GETLK, &q) == 0 && q.l_type != F_UNLCK ? (long)q.l_pid : 0;
            close(fd);
            if (err != EAGAIN && err != EACCES) return jm_fail(JM_ERR_IO, "%s: cannot lock: %s", path, strerror(err));
            return jm_fail(JM_ERR_USAGE, "%s: in use by another jolimas process (pid %ld); wait for it to end or give -o another folder",
                           g->root, holder);
        }
        /* the holder before us may have removed the file (jm_guard_close): lock the one at the path */
        struct stat a, b;
        if (fstat(fd, &a) != 0 || stat(path, &b) != 0 || a.st_ino != b.st_ino || a.st_dev != b.st_dev) {
            close(fd);
            continue;
        }
        g->lock_fd = fd; /* empty: the kernel knows the holder (F_GETLK) */
        return JM_OK;
    }
    return jm_fail(JM_ERR_IO, "%s: the lock file keeps being replaced", path);
}

int jm_guard_open(jm_guard *g, const char *path, const char *command, int adopt)
{
    g->lock_fd = -1;
    g->created = 0;
    g->root[0] = '\0';
    struct stat st;
    char resolved[4096];
    int rc = jm_path_resolve(path, resolved, sizeof resolved), existed = stat(path, &st) == 0;
    if (rc) return rc;
    if (strlen(resolved) > JM_WS_ROOT_MAX)
        return jm_fail(JM_ERR_USAGE, "%.80s...: %zu bytes long; a workspace path may have at most %d", resolved, strlen(resolved), JM_WS_ROOT_MAX);
    if (existed && !S_ISDIR(st.st_mode)) return jm_fail(JM_ERR_USAGE, "%s: exists and is not a folder; give -o a folder", path);
    if ((rc = jm_mkdir_p(path))) return rc;
    if (!realpath(path, g->root)) return jm_fail(JM_ERR_IO, "%s: cannot resolve path: %s", path, strerror(errno));
    char mp[4200], first[256];
    if ((rc = jm_path_join(mp, sizeof mp, g->root, MANIFEST))) return rc;
    if (jm_is_file(mp)) {
        json_t *m;
        if ((rc = jm_manifest_load(g->root, &m))) return rc;
        const char *made = json_string_value(json_object_get(m, "command"));
        char made_by[32];
        snprintf(made_by, sizeof made_by, "%s", made ? made : "run");
        json_decref(m);
        if (strcmp(made_by, command))
            return jm_fail(JM_ERR_USAGE, "%s: a folder made by jolimas %s, not by jolimas %s; give -o another folder", path, made_by,
                           command);
    } else if (existed && jm_dir_first_entry(g->root, is_lock_or_temp, first, sizeof first)) {
        if (!adopt)
            return jm_fail(JM_ERR_USAGE,
                           "%s: not empty (%s) and not a jolimas workspace (no manifest.json); give -o a new folder, or --adopt "
                           "to write beside what is there (jolimas never removes what it did not write)",
                           path, first);
        for (const char *const *f = jm_guard_root_files; *f; f++) {
            char p[4200];
            struct stat fs;
            if (strcmp(*f, LOCK_NAME) && !jm_path_join(p, sizeof p, g->root, *f) && lstat(p, &fs) == 0)
                return jm_fail(JM_ERR_USAGE, "%s: --adopt: %s exists and jolimas did not write it; move it away or give -o a new folder",
                               path, *f);
        }
    }
    g->created = !existed;
    return take_lock(g);
}

/* A run's workspace in which no stage got done: it holds only the root files the run wrote before
 * its first stage failed (the manifest with that stage's error, config.ini, an empty logs/). */
static int nothing_done(const char *root)
{
    json_t *m = NULL;
    if (jm_manifest_load(root, &m)) {
        jm_clear_error();
        return 0;
    }
    const char *cmd = json_string_value(json_object_get(m, "command"));
    int run = !cmd || !strcmp(cmd, "run"), done = 0;
    const char *k;
    json_t *r;
    json_object_foreach(json_object_get(m, "stages"), k, r) {
        const char *st = json_string_value(json_object_get(r, "status"));
        done |= st && !strcmp(st, "done");
    }
    json_decref(m);
    return run && !done;
}

void jm_guard_close(jm_guard *g)
{
    if (g->lock_fd < 0) return;
    /* a folder that did not become a workspace is left as it was found: one where no stage got done
     * (a run that failed on its input) loses the root files the run wrote, and the folder itself
     * if the run made it */
    char p[4200];
    int shell = !jm_path_join(p, sizeof p, g->root, MANIFEST) && jm_is_file(p) && nothing_done(g->root);
    if (shell) {
        static const char *const written[] = {MANIFEST, "config.ini", NULL};
        for (const char *const *f = written; *f; f++)
            if (!jm_path_join(p, sizeof p, g->root, *f)) unlink(p);
        if (!jm_path_join(p, sizeof p, g->root, "logs")) rmdir(p); /* only when empty */
    }
    if (shell || (!jm_path_join(p, sizeof p, g->root, MANIFEST) && !jm_is_file(p))) {
        if (!jm_path_join(p, sizeof p, g->root, LOCK_NAME)) unlink(p);
        if (g->created) rmdir(g->root);
    }
    close(g->lock_fd);
    g->lock_fd = -1;
}

int jm_guard_check_input(const char *ws, const char *const *rels, const char *input, const char *label)
{
    for (const char *const *r = rels; *r; r++) {
        char p[4200];
        if (jm_path_join(p, sizeof p, ws, *r)) continue;
        if (jm_path_is_within(input, p))
            return jm_fail(JM_ERR_USAGE, "%s: %s lies in %s, which jolimas rewrites; give -o a folder that does not hold it", input,
                           label, p);
    }
    return JM_OK;
}

typedef struct {
    char **v;
    size_t n, cap;
} strlist;

static int add(strlist *l, const char *s)
{
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 256;
        char **nv = realloc(l->v, cap * sizeof *nv);
        if (!nv) return jm_nomem(NULL);
        l->v = nv, l->cap = cap;
    }
    if (!(l->v[l->n] = strdup(s))) return jm_nomem(NULL);
    l->n++;
    return JM_OK;
}

/* rel and everything below it (lstat: links are entries, never followed). */
static int walk(const char *ws, const char *rel, strlist *out)
{
    char p[4200];
    struct stat st;
    int rc = jm_path_join(p, sizeof p, ws, rel);
    if (rc) return rc;
    if (lstat(p, &st) != 0) return errno == ENOENT ? JM_OK : jm_fail(JM_ERR_IO, "%s: %s", p, strerror(errno));
    if ((rc = add(out, rel))) return rc;
    if (!S_ISDIR(st.st_mode)) return JM_OK;
    DIR *d = opendir(p);
    if (!d) return jm_fail(JM_ERR_IO, "%s: cannot open folder: %s", p, strerror(errno));
    struct dirent *e;
    while (rc == JM_OK && (e = readdir(d))) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
        char sub[4200];
        if (snprintf(sub, sizeof sub, "%s/%s", rel, e->d_name) >= (int)sizeof sub) rc = jm_fail(JM_ERR_IO, "%s/%s: path too long", p, e->d_name);
        else rc = walk(ws, sub, out);
    }
    closedir(d);
    return rc;
}

static int cmp_str(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

static void list_free(strlist *l)
{
    jm_free_list(l->v, l->n);
    memset(l, 0, sizeof *l);
}

static int scan(const char *ws, const char *const *rels, strlist *l)
{
    memset(l, 0, sizeof *l);
    int rc = JM_OK;
    for (const char *const *r = rels; r && *r && !rc; r++) rc = walk(ws, *r, l);
    if (rc) list_free(l);
    else if (l->n) qsort(l->v, l->n, sizeof *l->v, cmp_str);
    return rc;
}

int jm_guard_scan(const char *ws, const char *const *rels, json_t **out)
{
    strlist l;
    *out = NULL;
    int rc = scan(ws, rels, &l);
    json_t *a = rc ? NULL : json_array();
    if (!rc && !a) rc = jm_nomem(NULL);
    for (size_t i = 0; !rc && i < l.n; i++)
        if (json_array_append_new(a, json_string(l.v[i]))) rc = jm_fail(JM_ERR_INPUT, "%s/%s: the name is not UTF-8", ws, l.v[i]);
    if (!rc) *out = a;
    else json_decref(a);
    list_free(&l);
    return rc;
}

static int is_owned(const json_t *owned, const char *rel)
{
    /* owned is sorted: binary search */
    size_t lo = 0, hi = json_array_size(owned);
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        const char *s = json_string_value(json_array_get(owned, mid));
        int c = strcmp(s ? s : "", rel);
        if (!c) return 1;
        if (c < 0) lo = mid + 1;
        else hi = mid;
    }
    return 0;
}

static int is_empty_dir(const char *ws, const char *rel)
{
    char p[4200], first[256];
    struct stat st;
    return !jm_path_join(p, sizeof p, ws, rel) && lstat(p, &st) == 0 && S_ISDIR(st.st_mode) && !jm_dir_first_entry(p, NULL, first, sizeof first);
}

int jm_guard_check_owned(const char *ws, const char *const *rels, const json_t *owned)
{
    strlist l;
    int rc = scan(ws, rels, &l);
    for (size_t i = 0; i < l.n && !rc; i++)
        if (!is_owned(owned, l.v[i]) && !is_empty_dir(ws, l.v[i]))
            rc = jm_fail(JM_ERR_USAGE, "%s/%s: jolimas did not write it and will not replace it; move it away or give -o a new folder",
                         ws, l.v[i]);
    list_free(&l);
    return rc;
}

int jm_guard_remove_owned(const char *ws, const json_t *owned)
{
    /* sorted order puts a folder before what it holds: go backwards */
    for (size_t i = json_array_size(owned); i-- > 0;) {
        const char *rel = json_string_value(json_array_get(owned, i));
        char p[4200];
        struct stat st;
        if (!rel || jm_path_join(p, sizeof p, ws, rel) || lstat(p, &st) != 0) continue;
        if (S_ISDIR(st.st_mode)) {
            if (rmdir(p) != 0 && errno != ENOTEMPTY && errno != EEXIST)
                return jm_fail(JM_ERR_IO, "%s: cannot remove: %s", p, strerror(errno));
        } else if (unlink(p) != 0 && errno != ENOENT) {
            return jm_fail(JM_ERR_IO, "%s: cannot remove: %s", p, strerror(errno));
        }
    }
    return JM_OK;
}

int jm_guard_settle(const char *ws, const char *const *rels, int step_rc, json_t **paths)
{
    char msg[2048];
    snprintf(msg, sizeof msg, "%s", jm_last_error()); /* the step's message outlives the clean-up */
    int rc = jm_guard_scan(ws, rels, paths);
    if (!step_rc && !rc) return JM_OK;
    if (!rc) {
        jm_guard_remove_owned(ws, *paths);
        rc = jm_fail(step_rc, "%s", msg);
    }
    json_decref(*paths);
    *paths = json_array();
    return rc;
}

void jm_guard_remove_root_temps(const char *ws, const char *const *names)
{
    DIR *d = opendir(ws);
    if (!d) return;
    struct dirent *e;
    while ((e = readdir(d))) {
        /* NAME.tmp.XXXXXX (ours: mkstemp's six characters), or tmp.PIDNAME (OpenEXR's temp file) */
        const char *t = strstr(e->d_name, ".tmp."), *x = NULL;
        if (!strncmp(e->d_name, "tmp.", 4)) {
            for (x = e->d_name + 4; *x >= '0' && *x <= '9'; x++) {}
            if (x == e->d_name + 4) x = NULL;
        }
        if (!x && (!t || strlen(t) != 11)) continue;
        for (const char *const *n = names; *n; n++) {
            char p[4200];
            int ours = t && strlen(t) == 11 && strlen(*n) == (size_t)(t - e->d_name) && !strncmp(e->d_name, *n, strlen(*n));
            if ((ours || (x && !strcmp(x, *n))) && !jm_path_join(p, sizeof p, ws, e->d_name) && jm_is_file(p)) unlink(p);
        }
    }
    closedir(d);
}

int jm_guard_is_workspace(const char *ws)
{
    char p[4200];
    return !jm_path_join(p, sizeof p, ws, MANIFEST) && jm_is_file(p);
}
