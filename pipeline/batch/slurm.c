/* jolimas batch --slurm and --status: a Slurm job array of the unfinished captures, submitted
 * with sbatch; the scheduler's view of it from squeue (and sacct where accounting is on). */
#include "slurm.h"
#include "index.h"
#include "../workspace/guard.h"

#include "../../core/log.h"
#include "../../core/status.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../io/proc.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* ROOT/slurm.json: every submission's job id and its tasks' capture names. */
static json_t *load_submissions(const jm_batch *b)
{
    char p[4200];
    json_t *j = NULL;
    if (!jm_path_join(p, sizeof p, b->root, "slurm.json") && jm_is_file(p) && jm_json_load(p, &j)) jm_clear_error();
    if (!json_is_object(j)) json_decref(j), j = json_pack("{s:[]}", "jobs");
    return j;
}

static int index_of(const jm_batch *b, const char *name)
{
    for (int i = 0; name && i < b->n; i++)
        if (!strcmp(b->caps[i].name, name)) return i;
    return -1;
}

void jm_batch_slurm_active(const jm_batch *b, int *active)
{
    for (int i = 0; i < b->n; i++) active[i] = -1;
    json_t *subs = load_submissions(b), *jobs = json_object_get(subs, "jobs"), *job;
    size_t k;
    char ids[4096] = "";
    json_array_foreach(jobs, k, job) {
        size_t L = strlen(ids);
        snprintf(ids + L, sizeof ids - L, "%s%s", L ? "," : "", json_string_value(json_object_get(job, "job_id")));
    }
    char *text = NULL, *argv[] = {"squeue", "-h", "-r", "-o", "%i %T", "-j", ids, NULL};
    int code = 0;
    if (ids[0] && jm_proc_capture(argv, &code, &text) == JM_OK && code == 0) {
        for (char *save = NULL, *ln = strtok_r(text, "\n", &save); ln; ln = strtok_r(NULL, "\n", &save)) {
            char jid[64], st[64];
            int task;
            if (sscanf(ln, "%63[0-9]_%d %63s", jid, &task, st) != 3) continue;
            json_array_foreach(jobs, k, job) {
                if (strcmp(json_string_value(json_object_get(job, "job_id")), jid)) continue;
                char t[32];
                snprintf(t, sizeof t, "%d", task);
                int i = index_of(b, json_string_value(json_object_get(json_object_get(job, "tasks"), t)));
                if (i >= 0) active[i] = strcmp(st, "PENDING") ? JM_BATCH_RUNNING : JM_BATCH_PENDING;
            }
        }
    }
    jm_clear_error();
    free(text);
    json_decref(subs);
}

/* An option value that goes into an #SBATCH line as it is. */
static int plain(const char *what, const char *v)
{
    for (const char *p = v; p && *p; p++)
        if (*p <= ' ' || *p == '\'' || *p == '"' || *p == '\\') return jm_fail(JM_ERR_USAGE, "batch: --%s '%s': no spaces or quotes", what, v);
    return JM_OK;
}

/* s in single quotes for sh. */
static void sh_quote(FILE *f, const char *s)
{
    fputc('\'', f);
    for (; *s; s++) *s == '\'' ? fputs("'\\''", f) : fputc(*s, f);
    fputc('\'', f);
}

static int write_sbatch(const jm_batch *b, const jm_slurm_opts *o, const int *todo, int nt, const char *path)
{
    char self[4096] = "jolimas";
    ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
    if (n > 0) self[n] = '\0';
    char tmp[4300];
    jm_path_fmt(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f) return jm_fail(JM_ERR_IO, "%s: cannot write", path);
    fprintf(f, "#!/bin/sh\n# jolimas batch: one array task per unfinished capture (the task id is its index in batch.json)\n"
               "#SBATCH --job-name=jolimas-batch\n#SBATCH --array=");
    for (int k = 0; k < nt; k++) fprintf(f, "%s%d", k ? "," : "", todo[k]);
    if (o->max_parallel) fprintf(f, "%%%d", o->max_parallel);
    fprintf(f, "\n#SBATCH --output=logs/slurm-%%A_%%a.out\n#SBATCH --cpus-per-task=%d\n", o->cpus);
    if (o->partition) fprintf(f, "#SBATCH --partition=%s\n", o->partition);
    if (o->time) fprintf(f, "#SBATCH --time=%s\n", o->time);
    if (o->mem) fprintf(f, "#SBATCH --mem=%s\n", o->mem);
    fputs("exec ", f);
    sh_quote(f, self);
    fputs(" batch --task ", f);
    sh_quote(f, b->root);
    fputc('\n', f);
    if (fclose(f) || rename(tmp, path)) return jm_fail(JM_ERR_IO, "%s: cannot write", path);
    return JM_OK;
}

int jm_batch_submit(const jm_batch *b, const jm_slurm_opts *o)
{
    int rc = plain("partition", o->partition);
    if (!rc) rc = plain("time", o->time);
    if (!rc) rc = plain("mem", o->mem);
    int *active = malloc((size_t)b->n * sizeof *active), *todo = malloc((size_t)b->n * sizeof *todo), nt = 0;
    if (!rc && (!active || !todo)) rc = jm_nomem(NULL);
    if (!rc) jm_batch_slurm_active(b, active);
    for (int i = 0; i < b->n && !rc; i++) {
        json_t *rec;
        jm_batch_state st = jm_batch_capture_state(b, i, &rec);
        json_decref(rec);
        if (st == JM_BATCH_DONE) jm_info("batch: %s: done (up to date)", b->caps[i].name);
        else if (active[i] >= 0) jm_info("batch: %s: still %s in Slurm", b->caps[i].name, jm_batch_state_names[active[i]]);
        else todo[nt++] = i;
    }
    char script[4200], *out = NULL, chdir_opt[4200];
    int code = 0;
    if (!rc && nt && !(rc = jm_path_join(script, sizeof script, b->root, "batch.sbatch"))) rc = write_sbatch(b, o, todo, nt, script);
    if (!rc && nt) {
        snprintf(chdir_opt, sizeof chdir_opt, "--chdir=%s", b->root);
        char *argv[] = {"sbatch", "--parsable", chdir_opt, script, NULL};
        rc = jm_proc_capture(argv, &code, &out);
        if (!rc && code == 127) rc = jm_fail(JM_ERR_USAGE, "batch: sbatch not found on PATH (is Slurm's client installed here?)");
        else if (!rc && code) rc = jm_fail(JM_ERR_IO, "batch: sbatch failed (exit %d): %.*s", code, (int)strcspn(out, "\n"), out);
    }
    if (!rc && nt) {
        char jid[64] = "";
        sscanf(out, "%63[0-9]", jid);
        json_t *subs = load_submissions(b), *tasks = json_object();
        for (int k = 0; k < nt; k++) {
            char t[32];
            snprintf(t, sizeof t, "%d", todo[k]);
            json_object_set_new(tasks, t, json_string(b->caps[todo[k]].name));
        }
        json_array_append_new(json_object_get(subs, "jobs"), json_pack("{s:s, s:o, s:I}", "job_id", jid, "tasks", tasks, "submitted", (json_int_t)time(NULL)));
        char p[4200];
        if (!(rc = jm_path_join(p, sizeof p, b->root, "slurm.json"))) rc = jm_json_save(subs, p);
        json_decref(subs);
        if (!rc) jm_info("batch: submitted job array %s: %d capture%s (%s)", jid, nt, nt > 1 ? "s" : "", script);
        for (int k = 0; k < nt; k++) active[todo[k]] = JM_BATCH_PENDING;
    } else if (!rc) {
        jm_info("batch: nothing to submit");
    }
    if (!rc) rc = jm_batch_write_index(b, active);
    free(out), free(active), free(todo);
    return rc;
}

/* sacct's state of the task that last ran capture i ("" when accounting is off or it knows none). */
static void sacct_state(const jm_batch *b, int i, char *out, size_t n)
{
    out[0] = '\0';
    json_t *subs = load_submissions(b), *jobs = json_object_get(subs, "jobs");
    for (size_t k = json_array_size(jobs); k-- > 0 && !out[0];) {
        const json_t *job = json_array_get(jobs, k), *v;
        const char *t;
        json_object_foreach((json_t *)json_object_get(job, "tasks"), t, v) {
            if (strcmp(json_string_value(v), b->caps[i].name)) continue;
            char id[128], *text = NULL;
            snprintf(id, sizeof id, "%s_%s", json_string_value(json_object_get(job, "job_id")), t);
            char *argv[] = {"sacct", "-n", "-P", "-X", "-o", "State", "-j", id, NULL};
            int code = 0;
            if (jm_proc_capture(argv, &code, &text) == JM_OK && code == 0) snprintf(out, n, "%.*s", (int)strcspn(text, "\n"), text);
            free(text);
            break;
        }
    }
    jm_clear_error();
    json_decref(subs);
}

int jm_batch_status(const char *root)
{
    jm_batch b;
    int rc = jm_batch_load(root, &b);
    if (rc) return rc;
    int *active = malloc((size_t)b.n * sizeof *active), count[4] = {0};
    if (!active) {
        jm_batch_free(&b);
        return jm_nomem(NULL);
    }
    jm_batch_slurm_active(&b, active);
    for (int i = 0; i < b.n; i++) {
        json_t *rec;
        char ws[4400], detail[2100] = "";
        jm_batch_state st = jm_batch_capture_state(&b, i, &rec);
        if (st != JM_BATCH_DONE && active[i] >= 0) st = (jm_batch_state)active[i];
        else if (st == JM_BATCH_FAILED) snprintf(detail, sizeof detail, "exit %lld: %s", (long long)json_integer_value(json_object_get(rec, "exit_code")),
                                                 json_string_value(json_object_get(rec, "error")));
        else if (st == JM_BATCH_PENDING && !jm_path_fmt(ws, sizeof ws, "%s/%s", b.root, b.caps[i].name) && jm_guard_is_workspace(ws)) {
            char sa[256];
            sacct_state(&b, i, sa, sizeof sa);
            st = JM_BATCH_FAILED; /* started, not finished, not queued: stopped */
            snprintf(detail, sizeof detail, "stopped before it finished (%s); run the batch again to resume it", sa[0] ? sa : "cancelled, timed out or killed");
        }
        count[st]++;
        if (detail[0]) printf("%-24s %-7s %s\n", b.caps[i].name, jm_batch_state_names[st], detail);
        else printf("%-24s %s\n", b.caps[i].name, jm_batch_state_names[st]);
        json_decref(rec);
    }
    printf("%d captures: %d done, %d failed, %d running, %d pending\n", b.n, count[JM_BATCH_DONE], count[JM_BATCH_FAILED], count[JM_BATCH_RUNNING],
           count[JM_BATCH_PENDING]);
    fflush(stdout); /* before the error line, which goes to stderr */
    rc = jm_batch_write_index(&b, active);
    /* a script can tell: exit 8 while a capture has failed, as for the run itself */
    if (!rc && count[JM_BATCH_FAILED])
        rc = jm_fail(JM_ERR_BATCH, "batch: %d of %d captures failed (their errors above)", count[JM_BATCH_FAILED], b.n);
    free(active);
    jm_batch_free(&b);
    return rc;
}
