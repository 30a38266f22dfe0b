#include "runner.h"

#include "../io/fs.h"
#include "../io/json.h"
#include "log.h"
#include "status.h"
#include "version.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <xxhash.h>

int jm_stage_index(const jm_stage *stages, size_t n, const char *name)
{
    for (size_t i = 0; i < n; i++)
        if (!strcmp(stages[i].name, name)) return (int)i;
    return -1;
}

void jm_runner_keys(const jm_stage *stages, size_t n, const jm_runner_opts *o, char (*keys)[17])
{
    char prev[17] = "";
    char *sect = malloc(65536);
    for (size_t i = 0; i < n; i++) {
        XXH3_state_t *st = XXH3_createState();
        XXH3_64bits_reset(st);
        XXH3_64bits_update(st, JM_VERSION, strlen(JM_VERSION) + 1);
        XXH3_64bits_update(st, prev, strlen(prev) + 1);
        XXH3_64bits_update(st, stages[i].name, strlen(stages[i].name) + 1);
        /* the stage's config sections, comma separated */
        for (const char *p = stages[i].section; p && *p && sect;) {
            const char *comma = strchr(p, ',');
            size_t len = comma ? (size_t)(comma - p) : strlen(p);
            char name[64];
            snprintf(name, sizeof name, "%.*s", (int)len, p);
            int tl = jm_config_format(o->config, name, sect, 65536);
            if (tl > 0) XXH3_64bits_update(st, sect, (size_t)tl);
            p = comma ? comma + 1 : p + len;
        }
        if (i == 0 && o->input_key) XXH3_64bits_update(st, o->input_key, strlen(o->input_key));
        snprintf(keys[i], 17, "%016llx", (unsigned long long)XXH3_64bits_digest(st));
        XXH3_freeState(st);
        memcpy(prev, keys[i], 17);
    }
    free(sect);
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

static int remove_outputs(const char *ws, const jm_stage *s)
{
    for (const char *const *p = s->outputs; p && *p; p++) {
        char path[4096];
        int rc = jm_path_join(path, sizeof path, ws, *p);
        if (!rc) rc = jm_remove_tree(path);
        if (rc) return rc;
    }
    return JM_OK;
}

static int save_manifest(const char *ws, json_t *m)
{
    char path[4096];
    int rc = jm_path_join(path, sizeof path, ws, "manifest.json");
    return rc ? rc : jm_json_save(m, path);
}

static json_t *load_manifest(const char *ws)
{
    char path[4096];
    json_t *m = NULL;
    if (jm_path_join(path, sizeof path, ws, "manifest.json") == JM_OK && jm_is_file(path)) {
        if (jm_json_load(path, &m) != JM_OK || !json_is_object(json_object_get(m, "stages"))) {
            jm_warn("%s: unreadable manifest, every stage will run again (%s)", path, jm_last_error());
            json_decref(m);
            m = NULL;
        }
    }
    if (!m) {
        m = json_object();
        json_object_set_new(m, "stages", json_object());
    }
    json_object_set_new(m, "version", json_integer(1));
    json_object_set_new(m, "jolimas", json_string(JM_VERSION));
    return m;
}

int jm_runner_run(const jm_stage *stages, size_t n, const jm_runner_opts *o, void *user)
{
    int from = o->from ? jm_stage_index(stages, n, o->from) : 0;
    int until = o->until ? jm_stage_index(stages, n, o->until) : (int)n - 1;
    if (from < 0) return jm_fail(JM_ERR_USAGE, "--from %s: unknown stage", o->from);
    if (until < 0) return jm_fail(JM_ERR_USAGE, "--until %s: unknown stage", o->until);
    if (until < from) return jm_fail(JM_ERR_USAGE, "--until %s comes before --from %s", o->until, o->from);
    int forced_from = (o->from || o->force) ? from : (int)n;

    char (*keys)[17] = malloc(n * sizeof *keys);
    if (!keys) return jm_fail(JM_ERR_NOMEM, "out of memory");
    jm_runner_keys(stages, n, o, keys);
    json_t *m = load_manifest(o->workspace);
    json_t *recs = json_object_get(m, "stages");
    int rc = JM_OK, rerun = 0;

    for (int i = 0; i <= until && rc == JM_OK; i++) {
        const jm_stage *s = &stages[i];
        json_t *rec = json_object_get(recs, s->name);
        const char *st = json_string_value(json_object_get(rec, "status"));
        const char *h = json_string_value(json_object_get(rec, "hash"));
        int fresh = st && !strcmp(st, "done") && h && !strcmp(h, keys[i]) && outputs_exist(o->workspace, s);
        if (!rerun && fresh && i < forced_from) {
            jm_info("%s: up to date", s->name);
            continue;
        }
        rerun = 1;
        char t0[32], t1[32];
        iso_now(t0, sizeof t0);
        rec = json_object();
        json_object_set_new(rec, "status", json_string("running"));
        json_object_set_new(rec, "hash", json_string(keys[i]));
        json_object_set_new(rec, "started", json_string(t0));
        json_t *outs = json_array();
        for (const char *const *p = s->outputs; p && *p; p++) json_array_append_new(outs, json_string(*p));
        json_object_set_new(rec, "outputs", outs);
        json_object_set(recs, s->name, rec);
        if ((rc = remove_outputs(o->workspace, s)) || (rc = save_manifest(o->workspace, m))) {
            json_decref(rec);
            break;
        }
        jm_info("%s: running", s->name);
        double c0 = jm_now();
        jm_clear_error();
        rc = s->run(user);
        double secs = jm_now() - c0;
        iso_now(t1, sizeof t1);
        json_object_set_new(rec, "finished", json_string(t1));
        json_object_set_new(rec, "seconds", json_real(secs));
        if (rc) {
            char msg[2048];
            snprintf(msg, sizeof msg, "%s", jm_last_error());
            remove_outputs(o->workspace, s);
            json_object_set_new(rec, "status", json_string("failed"));
            json_object_set_new(rec, "error", json_string(msg));
            save_manifest(o->workspace, m);
            jm_fail(rc, "%s", msg);
        } else {
            json_object_set_new(rec, "status", json_string("done"));
            rc = save_manifest(o->workspace, m);
            jm_info("%s: done in %.2f s", s->name, secs);
        }
        json_decref(rec);
    }
    json_decref(m);
    free(keys);
    return rc;
}
