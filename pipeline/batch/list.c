/* jolimas batch's capture list: parsing LIST, ROOT/batch.json, and each capture's state. */
#include "list.h"

#include "../../core/status.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../core/log.h"
#include "../run/config.h"
#include "../workspace/guard.h"
#include "../workspace/workspace.h"

#include <ctype.h>
#include <stdarg.h>
#include <libgen.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

const char *const jm_batch_state_names[4] = {"pending", "running", "done", "failed"};

/* The words of one line as a shell splits them (quotes, backslashes; # starts a comment). */
static int split_words(const char *line, char words[][4096], int max, int *n)
{
    *n = 0;
    const char *p = line;
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
        if (!*p || *p == '#') return JM_OK;
        if (*n == max) return jm_fail(JM_ERR_INPUT, "more than %d words", max);
        char *w = words[(*n)++];
        size_t k = 0;
        char q = 0;
        for (; *p && (q || !strchr(" \t\r\n", *p)); p++) {
            if (!q && (*p == '\'' || *p == '"')) q = *p;
            else if (q && *p == q) q = 0;
            else if (*p == '\\' && q != '\'' && p[1]) w[k++] = *++p;
            else w[k++] = *p;
            if (k >= 4095) return jm_fail(JM_ERR_INPUT, "a word longer than 4095 bytes");
        }
        if (q) return jm_fail(JM_ERR_INPUT, "unterminated %c quote", q);
        w[k] = '\0';
    }
}

/* path made absolute against dir (when relative), its "." and ".." folded. */
static int absolute(const char *dir, const char *path, char *out, size_t n)
{
    int rc = path[0] == '/' ? jm_path_fmt(out, n, "%s", path) : jm_path_join(out, n, dir, path);
    if (!rc) jm_path_fold(out);
    return rc;
}

/* A COLMAP project folder (images/ and sparse/0 or sparse/ with a model) sets input and model. */
static void colmap_project(jm_bcap *c)
{
    char img[4200], sp[4200], f[4300];
    if (jm_path_join(img, sizeof img, c->input, "images") || !jm_is_dir(img)) return;
    static const char *const subs[] = {"sparse/0", "sparse"};
    for (int k = 0; k < 2; k++) {
        if (jm_path_join(sp, sizeof sp, c->input, subs[k])) return;
        if ((!jm_path_join(f, sizeof f, sp, "cameras.bin") && jm_is_file(f)) || (!jm_path_join(f, sizeof f, sp, "cameras.txt") && jm_is_file(f))) {
            if (!c->colmap[0]) snprintf(c->colmap, sizeof c->colmap, "%s", sp);
            snprintf(c->input, sizeof c->input, "%s", img);
            return;
        }
    }
}

/* The capture's default name: the video's stem, or the folder's name (its parent's for images/). */
static void default_name(const jm_bcap *c, const char *given, char *out, size_t n)
{
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s", given);
    size_t L = strlen(tmp);
    while (L > 1 && tmp[L - 1] == '/') tmp[--L] = '\0';
    char *b = strrchr(tmp, '/') ? strrchr(tmp, '/') + 1 : tmp;
    if (!strcmp(b, "images") && b > tmp + 1) {
        b[-1] = '\0';
        b = strrchr(tmp, '/') ? strrchr(tmp, '/') + 1 : tmp;
    }
    char *dot = strrchr(b, '.');
    int is_video = jm_has_ext(b, jm_video_exts);
    if (!jm_is_file(c->input) && !is_video) dot = NULL; /* a folder's name keeps its dots */
    if (dot && dot != b) *dot = '\0';
    while (*b == '.') b++;
    for (char *q = b; *q; q++)
        if (!isalnum((unsigned char)*q) && !strchr("._-", *q)) *q = '_'; /* "cap three" -> "cap_three" */
    snprintf(out, n, "%s", *b ? b : "capture");
}

static int bad_name(const char *s)
{
    if (!*s || *s == '.' || strlen(s) > 100) return 1;
    for (; *s; s++)
        if (!isalnum((unsigned char)*s) && !strchr("._-", *s)) return 1;
    return 0;
}

static void signature(const jm_batch *b, jm_bcap *c)
{
    XXH3_state_t *st = XXH3_createState();
    XXH3_64bits_reset(st);
    XXH3_64bits_update(st, c->input, strlen(c->input) + 1);
    XXH3_64bits_update(st, c->colmap, strlen(c->colmap) + 1);
    for (int k = 0; k < c->nsets; k++) XXH3_64bits_update(st, c->sets[k], strlen(c->sets[k]) + 1);
    char *cfg = NULL;
    size_t n = 0;
    if (b->config[0] && jm_read_file(b->config, &cfg, &n) == JM_OK) XXH3_64bits_update(st, cfg, n);
    jm_clear_error();
    free(cfg);
    snprintf(c->sig, sizeof c->sig, "%016llx", (unsigned long long)XXH3_64bits_digest(st));
    XXH3_freeState(st);
}

/* One line's words into capture c (dir: the list's folder). */
static int parse_capture(const jm_batch *b, char words[][4096], int nw, const char *dir, jm_bcap *c)
{
    const char *name = NULL;
    memset(c, 0, sizeof *c);
    if (words[0][0] == '-') return jm_fail(JM_ERR_INPUT, "expected the capture's input first, not %s", words[0]);
    int rc = absolute(dir, words[0], c->input, sizeof c->input);
    for (int k = 1; k < nw && !rc; k += 2) {
        if (k + 1 >= nw) return jm_fail(JM_ERR_INPUT, "%s needs a value", words[k]);
        if (!strcmp(words[k], "--name")) name = words[k + 1];
        else if (!strcmp(words[k], "--colmap")) rc = absolute(dir, words[k + 1], c->colmap, sizeof c->colmap);
        else if (!strcmp(words[k], "--set") && c->nsets < JM_BATCH_MAX_SETS) snprintf(c->sets[c->nsets++], sizeof c->sets[0], "%s", words[k + 1]);
        else return jm_fail(JM_ERR_INPUT, "unknown option %s (a capture takes --name, --colmap and --set)", words[k]);
    }
    if (rc) return rc;
    colmap_project(c); /* a missing input is the capture's own failure, when it runs */
    if (name) snprintf(c->name, sizeof c->name, "%s", name);
    else default_name(c, words[0], c->name, sizeof c->name);
    if (bad_name(c->name)) return jm_fail(JM_ERR_INPUT, "'%s' is no capture name (letters, digits, . _ -; give --name)", c->name);
    static const char *const taken[] = {"logs", "index.json", "index.html", "batch.json", "batch.lock", "batch.sbatch", "slurm.json", NULL};
    for (const char *const *t = taken; *t; t++)
        if (!strcmp(c->name, *t)) return jm_fail(JM_ERR_INPUT, "'%s' is taken by the batch's own files (give --name)", c->name);
    signature(b, c);
    return JM_OK;
}

int jm_batch_parse(const char *list, const char *root, const char *config, jm_batch *b)
{
    memset(b, 0, sizeof *b);
    char lp[4096], dir[4096];
    if (!realpath(list, lp)) return jm_fail(JM_ERR_INPUT, "%s: cannot read the capture list", list);
    snprintf(b->list, sizeof b->list, "%s", lp);
    snprintf(b->root, sizeof b->root, "%s", root);
    if (config && !realpath(config, b->config)) return jm_fail(JM_ERR_INPUT, "%s: no such config file", config);
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s", lp);
    snprintf(dir, sizeof dir, "%s", dirname(tmp));
    FILE *f = fopen(lp, "r");
    if (!f) return jm_fail(JM_ERR_INPUT, "%s: cannot read the capture list", list);
    static char words[2 * JM_BATCH_MAX_SETS + 8][4096];
    char line[16384];
    int rc = JM_OK, ln = 0, nw;
    while (!rc && fgets(line, sizeof line, f)) {
        ln++;
        if ((rc = split_words(line, words, (int)(sizeof words / sizeof *words), &nw)) || !nw) continue;
        jm_bcap *nc = realloc(b->caps, (size_t)(b->n + 1) * sizeof *nc);
        if (!nc) rc = jm_nomem(NULL);
        else if (!(rc = parse_capture(b, words, nw, dir, &(b->caps = nc)[b->n]))) b->caps[b->n++].line = ln;
        for (int k = 0; !rc && k + 1 < b->n; k++)
            if (!strcmp(b->caps[k].name, b->caps[b->n - 1].name))
                rc = jm_fail(JM_ERR_INPUT, "capture name '%s' also on line %d (give --name)", b->caps[k].name, b->caps[k].line);
    }
    fclose(f);
    if (rc) {
        char msg[2048];
        snprintf(msg, sizeof msg, "%s", jm_last_error());
        jm_batch_free(b);
        return jm_fail(rc, "%s:%d: %s", list, ln, msg);
    }
    if (!b->n) return jm_fail(JM_ERR_INPUT, "%s: no captures listed", list);
    return JM_OK;
}

void jm_batch_free(jm_batch *b)
{
    free(b->caps);
    memset(b, 0, sizeof *b);
}

int jm_batch_save(const jm_batch *b)
{
    json_t *caps = json_array();
    for (int i = 0; i < b->n; i++) {
        const jm_bcap *c = &b->caps[i];
        json_t *sets = json_array();
        for (int k = 0; k < c->nsets; k++) json_array_append_new(sets, json_string(c->sets[k]));
        json_array_append_new(caps, json_pack("{s:s, s:s, s:s, s:o, s:i, s:s}", "name", c->name, "input", c->input, "colmap", c->colmap, "sets",
                                              sets, "line", c->line, "signature", c->sig));
    }
    json_t *j = json_pack("{s:i, s:s, s:s, s:o}", "version", 1, "list", b->list, "config", b->config, "captures", caps);
    char p[4200];
    int rc = jm_path_join(p, sizeof p, b->root, "batch.json");
    if (!rc) rc = jm_json_save(j, p);
    json_decref(j);
    return rc;
}

static void copy_str(char *dst, size_t n, const json_t *o, const char *k)
{
    const char *v = json_string_value(json_object_get(o, k));
    snprintf(dst, n, "%s", v ? v : "");
}

int jm_batch_load(const char *root, jm_batch *b)
{
    memset(b, 0, sizeof *b);
    char p[4200];
    json_t *j = NULL;
    int rc = jm_path_join(p, sizeof p, root, "batch.json");
    if (!rc && !jm_is_file(p)) return jm_fail(JM_ERR_INPUT, "%s: not a jolimas batch (no batch.json)", root);
    if (!rc) rc = jm_json_load(p, &j);
    if (rc) return rc;
    if (!realpath(root, b->root)) snprintf(b->root, sizeof b->root, "%s", root);
    copy_str(b->list, sizeof b->list, j, "list");
    copy_str(b->config, sizeof b->config, j, "config");
    json_t *caps = json_object_get(j, "captures");
    b->n = (int)json_array_size(caps);
    b->caps = calloc(b->n ? (size_t)b->n : 1, sizeof *b->caps);
    if (!b->caps) rc = jm_nomem(NULL);
    for (int i = 0; i < b->n && !rc; i++) {
        const json_t *o = json_array_get(caps, (size_t)i);
        jm_bcap *c = &b->caps[i];
        copy_str(c->name, sizeof c->name, o, "name");
        copy_str(c->input, sizeof c->input, o, "input");
        copy_str(c->colmap, sizeof c->colmap, o, "colmap");
        copy_str(c->sig, sizeof c->sig, o, "signature");
        c->line = (int)json_integer_value(json_object_get(o, "line"));
        const json_t *sets = json_object_get(o, "sets");
        for (size_t k = 0; k < json_array_size(sets) && k < JM_BATCH_MAX_SETS; k++)
            snprintf(c->sets[c->nsets++], sizeof c->sets[0], "%s", json_string_value(json_array_get(sets, k)));
        if (bad_name(c->name)) rc = jm_fail(JM_ERR_INPUT, "%s/batch.json: capture %d has no valid name", root, i);
    }
    json_decref(j);
    if (rc) jm_batch_free(b);
    return rc;
}

/* ROOT/<name>/manifest.json says every stage is done. */
static int manifest_done(const jm_batch *b, int i)
{
    char ws[4400];
    json_t *m = NULL;
    if (jm_path_fmt(ws, sizeof ws, "%s/%s", b->root, b->caps[i].name) || !jm_guard_is_workspace(ws) || jm_manifest_load(ws, &m)) {
        jm_clear_error();
        return 0;
    }
    int ok = 1;
    for (const char *const *sn = jm_stage_names; *sn; sn++) {
        const char *st = json_string_value(json_object_get(json_object_get(json_object_get(m, "stages"), *sn), "status"));
        ok &= st && !strcmp(st, "done");
    }
    json_decref(m);
    return ok;
}

jm_batch_state jm_batch_capture_state(const jm_batch *b, int i, json_t **rec)
{
    char p[4400];
    *rec = NULL;
    if (!jm_path_fmt(p, sizeof p, "%s/logs/%s.json", b->root, b->caps[i].name) && jm_is_file(p) && jm_json_load(p, rec)) jm_clear_error();
    if (!*rec) return JM_BATCH_PENDING;
    const char *sig = json_string_value(json_object_get(*rec, "signature"));
    if (!sig || strcmp(sig, b->caps[i].sig)) return JM_BATCH_PENDING; /* run with other arguments: to run again */
    if (json_integer_value(json_object_get(*rec, "exit_code")) != 0) return JM_BATCH_FAILED;
    return manifest_done(b, i) ? JM_BATCH_DONE : JM_BATCH_PENDING;
}


/* One problem of capture c, logged as an error line naming LIST:line and the capture. */
static void problem(const jm_batch *b, const jm_bcap *c, int *bad, const char *fmt, ...) __attribute__((format(printf, 4, 5)));
static void problem(const jm_batch *b, const jm_bcap *c, int *bad, const char *fmt, ...)
{
    char msg[4096];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    jm_error("%s:%d: %s: %s", b->list, c->line, c->name, msg);
    (*bad)++;
}

/* One capture's problems that can be found without running it; the number found. */
static int capture_problems(const jm_batch *b, const jm_bcap *c, const jm_config *base)
{
    int bad = 0;
#define PROBLEM(...) problem(b, c, &bad, __VA_ARGS__)
    struct stat st;
    if (stat(c->input, &st) != 0) PROBLEM("%s: no such file or folder", c->input);
    else if (access(c->input, R_OK) != 0) PROBLEM("%s: cannot be read", c->input);
    else if (S_ISREG(st.st_mode) && !jm_has_ext(c->input, jm_video_exts))
        PROBLEM("%s: not a video (.mp4 .mov .avi .mkv .m4v .webm) or an image folder", c->input);
    else if (S_ISDIR(st.st_mode) && !c->colmap[0]) {
        char **names;
        size_t n;
        if (jm_list_files(c->input, jm_image_exts, &names, &n)) {
            PROBLEM("%s", jm_last_error());
            jm_clear_error();
        } else {
            if (n < 3) PROBLEM("%s: %zu images (png, jpg, tiff); a capture needs at least 3", c->input, n);
            jm_free_list(names, n);
        }
    }
    if (c->colmap[0] && !jm_is_dir(c->colmap)) PROBLEM("%s: --colmap: no such folder", c->colmap);
    jm_config cfg = *base;
    for (int k = 0; k < c->nsets; k++)
        if (jm_config_set(&cfg, c->sets[k])) {
            PROBLEM("%s", jm_last_error());
            jm_clear_error();
        }
#undef PROBLEM
    return bad;
}

int jm_batch_validate(const jm_batch *b)
{
    jm_config base;
    jm_config_init(&base);
    int bad = 0, caps = 0;
    if (b->config[0] && jm_config_load(&base, b->config)) {
        jm_error("%s", jm_last_error());
        jm_clear_error();
        bad++;
    }
    for (int i = 0; i < b->n; i++) {
        int k = capture_problems(b, &b->caps[i], &base);
        bad += k, caps += k > 0;
    }
    /* the root must be writable: the folder itself, or the nearest folder above that exists */
    char p[4096];
    if (jm_path_resolve(b->root, p, sizeof p)) {
        jm_error("%s", jm_last_error());
        jm_clear_error();
        bad++;
    } else {
        while (!jm_is_dir(p) && strrchr(p, '/') != p) *strrchr(p, '/') = '\0';
        if (!p[0]) snprintf(p, sizeof p, "/");
        if (access(p, W_OK) != 0) {
            jm_error("%s: cannot be written (the batch's folder goes there)", p);
            bad++;
        }
    }
    if (!bad) return JM_OK;
    return jm_fail(JM_ERR_USAGE, "%s: %d problem%s (above), in %d of %d captures; nothing was started", b->list, bad, bad > 1 ? "s" : "", caps, b->n);
}
