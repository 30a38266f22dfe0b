#include "runner.h"

#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../core/log.h"
#include "../../core/status.h"
#include "version.h"
#include "../workspace/guard.h"

#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <xxhash.h>

int jm_stage_index(const jm_stage *stages, size_t n, const char *name)
{
    for (size_t i = 0; i < n; i++)
        if (!strcmp(stages[i].name, name)) return (int)i;
    return -1;
}

/* Stage s's key after the previous stage's key prev ("" for the first, which hashes the inputs). */
static void stage_key(const jm_stage *s, const jm_runner_opts *o, const char *prev, int first, char key[17])
{
    char *sect = malloc(65536);
    XXH3_state_t *st = XXH3_createState();
    XXH3_64bits_reset(st);
    XXH3_64bits_update(st, JM_VERSION, strlen(JM_VERSION) + 1);
    XXH3_64bits_update(st, prev, strlen(prev) + 1);
    XXH3_64bits_update(st, s->name, strlen(s->name) + 1);
    /* the stage's config sections, comma separated */
    for (const char *p = s->section; p && *p && sect;) {
        const char *comma = strchr(p, ',');
        size_t len = comma ? (size_t)(comma - p) : strlen(p);
        char name[64];
        snprintf(name, sizeof name, "%.*s", (int)len, p);
        int tl = jm_config_format(o->config, name, sect, 65536);
        if (tl > 0) XXH3_64bits_update(st, sect, (size_t)tl);
        p = comma ? comma + 1 : p + len;
    }
    if (first && o->input_key) XXH3_64bits_update(st, o->input_key, strlen(o->input_key));
    snprintf(key, 17, "%016llx", (unsigned long long)XXH3_64bits_digest(st));
    XXH3_freeState(st);
    free(sect);
}

void jm_runner_keys(const jm_stage *stages, size_t n, const jm_runner_opts *o, char (*keys)[17])
{
    for (size_t i = 0; i < n; i++) stage_key(&stages[i], o, i ? keys[i - 1] : "", i == 0, keys[i]);
}

static void iso_now(char *buf, size_t n)
{
    time_t t = time(NULL);
    struct tm tm;
    gmtime_r(&t, &tm);
    strftime(buf, n, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

/* The first output is the one every run of the stage writes; the others may be optional. */
static int outputs_exist(const char *ws, const jm_stage *s)
{
    char path[4096];
    if (!s->outputs || !s->outputs[0]) return 1;
    return jm_path_join(path, sizeof path, ws, s->outputs[0]) == JM_OK && (jm_is_file(path) || jm_is_dir(path));
}

/* What a stage owns: the paths its record lists, or, for a record without them (a stage killed
 * while running, which started on clean outputs, or a manifest older than path lists),
 * everything at its outputs; nothing for a stage that never ran. */
static int owned_paths(const char *ws, const jm_stage *s, const json_t *rec, json_t **owned)
{
    json_t *paths = json_object_get(rec, "paths");
    if (json_is_array(paths)) {
        *owned = json_incref(paths);
        return JM_OK;
    }
    if (rec) return jm_guard_scan(ws, s->outputs, owned);
    *owned = json_array();
    return *owned ? JM_OK : jm_nomem(NULL);
}

/* Removes what the stage owns, and only that. */
static int remove_owned(const char *ws, const jm_stage *s, const json_t *rec)
{
    json_t *owned;
    int rc = owned_paths(ws, s, rec, &owned);
    if (!rc) rc = jm_guard_remove_owned(ws, owned);
    json_decref(owned);
    return rc;
}

/* Refuses a stage whose outputs hold anything it does not own. */
static int check_owned(const char *ws, const jm_stage *s, const json_t *rec)
{
    json_t *paths = json_object_get(rec, "paths");
    if (rec && !json_is_array(paths)) return JM_OK; /* owns everything there */
    json_t *none = json_array();
    int rc = jm_guard_check_owned(ws, s->outputs, rec ? paths : none);
    json_decref(none);
    return rc;
}

static int is_fresh(const char *ws, const jm_stage *s, const json_t *rec, const char *key)
{
    const char *st = json_string_value(json_object_get(rec, "status"));
    const char *h = json_string_value(json_object_get(rec, "hash"));
    return st && !strcmp(st, "done") && h && !strcmp(h, key) && outputs_exist(ws, s);
}

/* A stage's warnings, kept in its manifest record. */
static void keep_warning(void *user, const char *text)
{
    json_t *rec = user, *w = json_object_get(rec, "warnings");
    json_int_t total = json_integer_value(json_object_get(rec, "warnings_total")) + 1;
    json_object_set_new(rec, "warnings_total", json_integer(total));
    if (json_array_size(w) < 100) json_array_append_new(w, json_string(text));
}

static json_t *running_rec; /* the record of the stage that runs, for jm_runner_note */

void jm_runner_note(const char *key, double value)
{
    if (running_rec) json_object_set_new(running_rec, key, json_real(value));
}

/* Runs stage s over rec (already in the manifest m as "running"); records its paths or its error. */
static int run_stage(const jm_runner_opts *o, const jm_stage *s, json_t *m, json_t *rec, void *user)
{
    char t1[32];
    jm_info("%s: running", s->name);
    double c0 = jm_now();
    jm_clear_error();
    json_object_set_new(rec, "warnings", json_array());
    json_object_set_new(rec, "warnings_total", json_integer(0));
    jm_log_set_warn_hook(keep_warning, rec);
    running_rec = rec;
    int rc = s->run(user);
    running_rec = NULL;
    jm_log_set_warn_hook(NULL, NULL);
#ifdef __GLIBC__
    malloc_trim(0); /* what the stage freed goes back to the system, not on top of the next stage's peak */
#endif
    double secs = jm_now() - c0;
    iso_now(t1, sizeof t1);
    json_object_set_new(rec, "finished", json_string(t1));
    json_object_set_new(rec, "seconds", json_real(secs));
    struct rusage ru; /* the peak so far of this process (COLMAP's own not included) */
    if (getrusage(RUSAGE_SELF, &ru) == 0) json_object_set_new(rec, "peak_rss_mib", json_real((double)ru.ru_maxrss / 1024));
    json_t *paths;
    rc = jm_guard_settle(o->workspace, s->outputs, rc, &paths); /* everything at its outputs is this run's */
    json_object_set_new(rec, "paths", paths);
    if (rc) {
        char msg[2048];
        snprintf(msg, sizeof msg, "%s", jm_last_error());
        json_object_set_new(rec, "status", json_string("failed"));
        json_object_set_new(rec, "error", json_string(msg));
        jm_manifest_save(o->workspace, m);
        return jm_fail(rc, "%s", msg);
    }
    json_object_set_new(rec, "status", json_string("done"));
    rc = jm_manifest_save(o->workspace, m);
    if (!rc) jm_info("%s: done in %.2f s", s->name, secs);
    if (!rc && s->recorded) rc = s->recorded(o->workspace);
    return rc;
}

/* Everything before the first stage runs: stage keys, the manifest, the first stage to run,
 * and the check that it and every later one up to --until own what lies at their outputs. */
typedef struct {
    char (*keys)[17];
    json_t *m;
    int first, until;
} plan;

static void plan_free(plan *p)
{
    free(p->keys);
    json_decref(p->m);
    memset(p, 0, sizeof *p);
}

static int prepare(const jm_stage *stages, size_t n, const jm_runner_opts *o, plan *p)
{
    memset(p, 0, sizeof *p);
    int from = o->from ? jm_stage_index(stages, n, o->from) : 0;
    p->until = o->until ? jm_stage_index(stages, n, o->until) : (int)n - 1;
    if (from < 0) return jm_fail(JM_ERR_USAGE, "--from %s: unknown stage", o->from);
    if (p->until < 0) return jm_fail(JM_ERR_USAGE, "--until %s: unknown stage", o->until);
    if (p->until < from) return jm_fail(JM_ERR_USAGE, "--until %s comes before --from %s", o->until, o->from);
    if (!(p->keys = malloc(n * sizeof *p->keys))) return jm_nomem(NULL);
    jm_runner_keys(stages, n, o, p->keys);
    int rc = jm_manifest_load(o->workspace, &p->m);
    if (rc) {
        plan_free(p);
        return rc;
    }
    if (!json_is_object(json_object_get(p->m, "stages"))) json_object_set_new(p->m, "stages", json_object());
    if (!json_object_get(p->m, "command")) json_object_set_new(p->m, "command", json_string("run"));
    json_object_set_new(p->m, "version", json_integer(1));
    json_object_set_new(p->m, "jolimas", json_string(JM_VERSION));
    json_t *recs = json_object_get(p->m, "stages");
    p->first = (o->from || o->force) ? from : (int)n;
    for (int i = 0; i < p->first && i <= p->until; i++)
        if (!is_fresh(o->workspace, &stages[i], json_object_get(recs, stages[i].name), p->keys[i])) p->first = i;
    for (int i = p->first; i <= p->until && rc == JM_OK; i++)
        rc = check_owned(o->workspace, &stages[i], json_object_get(recs, stages[i].name));
    if (rc) plan_free(p);
    return rc;
}

int jm_runner_run(const jm_stage *stages, size_t n, const jm_runner_opts *o, void *user)
{
    plan p;
    int rc = prepare(stages, n, o, &p);
    /* the manifest first: a run killed right after config.ini's write still leaves a folder that
     * reads as a workspace */
    if (!rc && o->write_config && !(rc = jm_manifest_save(o->workspace, p.m))) rc = jm_config_write_ws(o->config, o->workspace);
    if (rc) {
        plan_free(&p);
        return rc;
    }
    json_t *recs = json_object_get(p.m, "stages");
    for (int i = 0; i <= p.until && rc == JM_OK; i++) {
        const jm_stage *s = &stages[i];
        if (i < p.first) {
            jm_info("%s: up to date", s->name);
            continue;
        }
        if ((rc = remove_owned(o->workspace, s, json_object_get(recs, s->name)))) break;
        char t0[32];
        iso_now(t0, sizeof t0);
        json_t *rec = json_object();
        json_object_set_new(rec, "status", json_string("running"));
        json_object_set_new(rec, "hash", json_string(p.keys[i]));
        json_object_set_new(rec, "started", json_string(t0));
        json_object_set(recs, s->name, rec);
        if (!(rc = jm_manifest_save(o->workspace, p.m))) rc = run_stage(o, s, p.m, rec, user);
        json_decref(rec);
    }
    plan_free(&p);
    return rc;
}

int jm_runner_run_last(const jm_stage *stages, size_t n, const jm_runner_opts *o, void *user)
{
    json_t *m = NULL;
    int rc = jm_manifest_load(o->workspace, &m);
    if (rc) return rc;
    json_t *recs = json_object_get(m, "stages");
    const jm_stage *s = &stages[n - 1];
    for (size_t i = 0; i + 1 < n && !rc; i++) {
        const json_t *r = json_object_get(recs, stages[i].name);
        const char *st = json_string_value(json_object_get(r, "status"));
        const char *why = !st ? "has not run" : strcmp(st, "done") ? st : !outputs_exist(o->workspace, &stages[i]) ? "has lost its outputs" : NULL;
        if (why) rc = jm_fail(JM_ERR_INPUT, "%s: stage %s %s%s: finish the workspace with jolimas run first", o->workspace, stages[i].name,
                              st && strcmp(st, "done") ? "is " : "", why);
    }
    char key[17];
    if (!rc) {
        /* chained on the key the previous stage was recorded with, as jm_runner_keys would */
        const char *prev = n > 1 ? json_string_value(json_object_get(json_object_get(recs, stages[n - 2].name), "hash")) : "";
        stage_key(s, o, prev ? prev : "", n == 1, key);
        rc = check_owned(o->workspace, s, json_object_get(recs, s->name));
    }
    if (!rc && o->write_config) rc = jm_config_write_ws(o->config, o->workspace);
    if (!rc) rc = remove_owned(o->workspace, s, json_object_get(recs, s->name));
    if (!rc) {
        char t0[32];
        iso_now(t0, sizeof t0);
        json_t *rec = json_object();
        json_object_set_new(rec, "status", json_string("running"));
        json_object_set_new(rec, "hash", json_string(key));
        json_object_set_new(rec, "started", json_string(t0));
        json_object_set(recs, s->name, rec);
        if (!(rc = jm_manifest_save(o->workspace, m))) rc = run_stage(o, s, m, rec, user);
        json_decref(rec);
    }
    json_decref(m);
    return rc;
}
