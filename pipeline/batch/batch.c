/* jolimas batch: each capture's run and record, side-by-side runs, and the command. */
#include "batch.h"

#include "../../core/log.h"
#include "../../core/status.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../../io/proc.h"
#include "index.h"
#include "slurm.h"

#include <ctype.h>
#include <fcntl.h>
#include <sys/file.h>
#include <getopt.h>
#include <libgen.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>
#include <unistd.h>
#include <xxhash.h>

/* The last "jolimas: error: " line the capture's last run logged (after its "$ " line). */
static void last_error(const char *log, char *out, size_t n)
{
    char *text = NULL;
    out[0] = '\0';
    if (jm_read_file(log, &text, NULL)) {
        jm_clear_error();
        return;
    }
    const char *from = text, *q;
    for (q = strstr(text, "\n$ "); q; q = strstr(q + 1, "\n$ ")) from = q;
    for (q = strstr(from, "jolimas: error: "); q; q = strstr(q + 1, "jolimas: error: ")) snprintf(out, n, "%.*s", (int)strcspn(q + 16, "\n"), q + 16);
    free(text);
}

/* ROOT/logs/<name>.json of a finished run; err (2048 bytes) gets its one-line error ("" on success). */
static int record_result(const jm_batch *b, int i, int code, double secs, char err[2048])
{
    char log[4400], p[4400], when[32];
    const jm_bcap *c = &b->caps[i];
    jm_path_fmt(log, sizeof log, "%s/logs/%s.log", b->root, c->name);
    last_error(log, err, 2048);
    if (code && !err[0]) snprintf(err, 2048, code >= 128 ? "stopped by signal %d" : "exit code %d", code >= 128 ? code - 128 : code);
    time_t t = time(NULL);
    strftime(when, sizeof when, "%Y-%m-%dT%H:%M:%SZ", gmtime(&t));
    json_t *r = json_pack("{s:s, s:i, s:s, s:f, s:s}", "name", c->name, "exit_code", code, "signature", c->sig, "seconds", secs, "finished", when);
    if (code) json_object_set_new(r, "error", json_string(err));
    int rc = jm_path_fmt(p, sizeof p, "%s/logs/%s.json", b->root, c->name);
    if (!rc) rc = jm_json_save(r, p);
    json_decref(r);
    return rc;
}

/* jolimas run's arguments for capture i, with `threads` threads, into argv (strings in buf). */
static void capture_argv(const jm_batch *b, int i, int threads, char *argv[], char buf[][4400])
{
    const jm_bcap *c = &b->caps[i];
    int n = 0;
#define ADD(...) (snprintf(buf[n], sizeof buf[n], __VA_ARGS__), argv[n] = buf[n], n++)
    if (readlink("/proc/self/exe", buf[n], sizeof buf[n] - 1) > 0) argv[n] = buf[n], n++;
    else ADD("jolimas");
    ADD("run");
    ADD("%s", c->input);
    ADD("-o");
    ADD("%s/%s", b->root, c->name);
    if (c->colmap[0]) ADD("--colmap"), ADD("%s", c->colmap);
    if (b->config[0]) ADD("-c"), ADD("%s", b->config);
    for (int k = 0; k < c->nsets; k++) ADD("--set"), ADD("%s", c->sets[k]);
    ADD("--set");
    ADD("run.threads=%d", threads);
#undef ADD
    argv[n] = NULL;
}

static int spawn_capture(const jm_batch *b, int i, int threads, long *pid)
{
    static char buf[2 * JM_BATCH_MAX_SETS + 16][4400];
    char *argv[2 * JM_BATCH_MAX_SETS + 16], log[4400];
    capture_argv(b, i, threads, argv, buf);
    int rc = jm_path_fmt(log, sizeof log, "%s/logs/%s.log", b->root, b->caps[i].name);
    return rc ? rc : jm_proc_spawn(argv, log, NULL, pid);
}

int jm_batch_run_capture(const jm_batch *b, int i, int threads, int *code)
{
    long pid;
    double t0 = jm_now();
    *code = 1;
    int rc = spawn_capture(b, i, threads, &pid);
    if (!rc) rc = jm_proc_wait(pid, NULL, code, 0, NULL, NULL);
    char err[2048];
    return rc ? rc : record_result(b, i, *code, jm_now() - t0, err);
}

/* The captures not done yet, side by side, at most `jobs` at a time, the cores split between
 * them; *failed gets how many failed. */
static int run_local(const jm_batch *b, int jobs, int *failed)
{
    int *todo = malloc((size_t)b->n * sizeof *todo), *active = malloc((size_t)b->n * sizeof *active), nt = 0, rc = JM_OK;
    if (!todo || !active) {
        free(todo), free(active);
        return jm_nomem(NULL);
    }
    *failed = 0;
    for (int i = 0; i < b->n; i++) {
        json_t *rec;
        active[i] = -1;
        if (jm_batch_capture_state(b, i, &rec) == JM_BATCH_DONE) jm_info("batch: %s: done (up to date)", b->caps[i].name);
        else todo[nt++] = i, active[i] = JM_BATCH_PENDING;
        json_decref(rec);
    }
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    int par = jobs < nt ? jobs : nt, threads = par > 0 && cores / par > 1 ? (int)(cores / par) : 1, running = 0, next = 0, finished = 0;
    long pid[64];
    int slot_cap[64];
    double t0[64];
    jm_batch_write_index(b, active);
    while (!rc && (next < nt || running)) {
        while (!rc && running < par && next < nt) {
            int i = todo[next++];
            if (!(rc = spawn_capture(b, i, threads, &pid[running]))) {
                slot_cap[running] = i, t0[running++] = jm_now(), active[i] = JM_BATCH_RUNNING;
                jm_info("batch: %s: running (%d thread%s)", b->caps[i].name, threads, threads > 1 ? "s" : "");
            }
        }
        jm_batch_write_index(b, active);
        long w;
        int code, s = 0;
        if (rc || (rc = jm_proc_wait(-1, &w, &code, 0, NULL, NULL))) break;
        while (s < running && pid[s] != w) s++;
        if (s == running) continue; /* not one of ours */
        int i = slot_cap[s];
        char err[2048];
        rc = record_result(b, i, code, jm_now() - t0[s], err);
        finished++;
        if (code) {
            jm_warn("batch: %s: failed (exit %d): %s", b->caps[i].name, code, err);
            ++*failed;
        } else {
            jm_info("batch: [%d/%d] %s: done in %.1f s", finished, nt, b->caps[i].name, jm_now() - t0[s]);
        }
        active[i] = -1;
        pid[s] = pid[running - 1], slot_cap[s] = slot_cap[running - 1], t0[s] = t0[running - 1], running--;
    }
    if (!rc) rc = jm_batch_write_index(b, NULL);
    free(todo), free(active);
    return rc;
}

/* ROOT: new, empty, or an earlier batch's; never anything else. */
static int open_root(const char *root, char *abs, size_t n)
{
    char p[4200];
    if (!jm_is_dir(root) && jm_mkdir_p(root)) return jm_fail(JM_ERR_IO, "%s: cannot create the batch folder", root);
    if (!realpath(root, p)) return jm_fail(JM_ERR_IO, "%s: cannot resolve path", root);
    snprintf(abs, n, "%s", p);
    char bj[4300];
    jm_path_join(bj, sizeof bj, abs, "batch.json");
    if (jm_is_file(bj)) return JM_OK;
    char first[256];
    if (jm_dir_first_entry(abs, NULL, first, sizeof first)) return jm_fail(JM_ERR_USAGE, "%s: not empty and not a jolimas batch (no batch.json): give a new or empty folder", root);
    return JM_OK;
}

static void usage_batch(FILE *f)
{
    fprintf(f, "usage: jolimas batch LIST -o ROOT [-c CONFIG] [--jobs N] [-q|-v]\n"
               "       jolimas batch LIST -o ROOT [-c CONFIG] --slurm [--partition P] [--time T] [--mem M] [--cpus C] [--max-parallel K]\n"
               "       jolimas batch --status ROOT\n\n"
               "LIST holds one capture per line: INPUT [--name NAME] [--colmap DIR] [--set S.K=V]... (a video, an\n"
               "image folder, or a COLMAP project folder with images/ and sparse/0; quotes as in a shell, # starts\n"
               "a comment, relative paths are relative to LIST's folder). Each capture runs as jolimas run into\n"
               "ROOT/<name>/ (name: the video's stem or the folder's name), its log in ROOT/logs/<name>.log and\n"
               "its result in ROOT/logs/<name>.json; a capture whose last run succeeded with the same arguments is\n"
               "skipped, an unfinished one resumes. A failing capture is recorded with its error and exit code and\n"
               "the others go on. ROOT/index.json and ROOT/index.html list them all.\n\n"
               "  -o, --output ROOT      the batch's folder (created, or one jolimas batch made)\n"
               "  -c, --config FILE      INI file given to every capture's jolimas run\n"
               "  -j, --jobs N           captures side by side (default 1), the cores split between them\n"
               "      --slurm            write ROOT/batch.sbatch, a job array of the unfinished captures (those\n"
               "                         still queued or running in Slurm left out), submit it with sbatch, return\n"
               "      --partition, --time, --mem, --cpus (per task, default 2), --max-parallel: sbatch's options\n"
               "      --status           each capture: done, running, failed (with its error) or pending, from its\n"
               "                         record and Slurm's squeue (and sacct where accounting is on)\n"
               "  -q, --quiet, -v, --verbose   as for jolimas run\n\n"
               "Before the first capture runs, every capture's input, --colmap folder and --set keys, the -c file\n"
               "and ROOT are checked, and every problem found is listed at once (exit 2, nothing started).\n"
               "Exit codes as for jolimas run; 8 when any capture failed (with --status too).\n");
}

typedef struct {
    const char *list, *root, *config;
    int jobs, slurm, status, task, quiet, verbose;
    jm_slurm_opts so;
} batch_args;

static int parse_batch_args(int argc, char **argv, batch_args *a)
{
    enum { O_SLURM = 256, O_PART, O_TIME, O_MEM, O_CPUS, O_MAXP, O_STATUS, O_TASK };
    static const struct option opts[] = {{"output", required_argument, 0, 'o'}, {"config", required_argument, 0, 'c'},
                                         {"jobs", required_argument, 0, 'j'},   {"slurm", no_argument, 0, O_SLURM},
                                         {"partition", required_argument, 0, O_PART}, {"time", required_argument, 0, O_TIME},
                                         {"mem", required_argument, 0, O_MEM},  {"cpus", required_argument, 0, O_CPUS},
                                         {"max-parallel", required_argument, 0, O_MAXP}, {"status", no_argument, 0, O_STATUS},
                                         {"task", no_argument, 0, O_TASK},      {"quiet", no_argument, 0, 'q'},
                                         {"verbose", no_argument, 0, 'v'},      {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    memset(a, 0, sizeof *a);
    a->jobs = 1, a->so.cpus = 2;
    int c;
    char *end;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:c:j:qvh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': a->root = optarg; break;
        case 'c': a->config = optarg; break;
        case 'j':
            a->jobs = (int)strtol(optarg, &end, 10);
            if (*end || a->jobs < 1 || a->jobs > 64) return jm_fail(JM_ERR_USAGE, "batch: --jobs %s: expected 1 to 64", optarg);
            break;
        case O_SLURM: a->slurm = 1; break;
        case O_PART: a->so.partition = optarg; break;
        case O_TIME: a->so.time = optarg; break;
        case O_MEM: a->so.mem = optarg; break;
        case O_CPUS:
        case O_MAXP: {
            long v = strtol(optarg, &end, 10);
            if (*end || v < 1 || v > 4096) return jm_fail(JM_ERR_USAGE, "batch: --%s %s: expected a positive number", c == O_CPUS ? "cpus" : "max-parallel", optarg);
            *(c == O_CPUS ? &a->so.cpus : &a->so.max_parallel) = (int)v;
            break;
        }
        case O_STATUS: a->status = 1; break;
        case O_TASK: a->task = 1; break;
        case 'q': a->quiet = 1; break;
        case 'v': a->verbose = 1; break;
        case 'h': usage_batch(stdout); return 1;
        default: usage_batch(stderr); return jm_fail(JM_ERR_USAGE, "batch: bad option (see jolimas help batch)");
        }
    }
    if (a->status || a->task) {
        if (argc - optind != 1) return jm_fail(JM_ERR_USAGE, "batch: --%s takes one batch folder", a->status ? "status" : "task");
        a->root = argv[optind];
        return JM_OK;
    }
    if (argc - optind != 1) return jm_fail(JM_ERR_USAGE, "batch: expected one capture list (see jolimas help batch)");
    if (!a->root) return jm_fail(JM_ERR_USAGE, "batch: missing -o ROOT");
    if (a->slurm && a->jobs > 1) return jm_fail(JM_ERR_USAGE, "batch: --jobs is for one machine; with --slurm, --max-parallel");
    a->list = argv[optind];
    return JM_OK;
}

/* Inside a Slurm array task: the capture SLURM_ARRAY_TASK_ID, with the task's CPUs. */
static int run_task(const char *root)
{
    jm_batch b;
    const char *id = getenv("SLURM_ARRAY_TASK_ID"), *cpus = getenv("SLURM_CPUS_PER_TASK");
    int rc = jm_batch_load(root, &b), code = 0, i = id ? atoi(id) : -1;
    if (!rc && (i < 0 || i >= b.n)) rc = jm_fail(JM_ERR_USAGE, "batch --task: SLURM_ARRAY_TASK_ID %s is no capture of %s", id ? id : "(unset)", root);
    if (!rc) rc = jm_batch_run_capture(&b, i, cpus && atoi(cpus) > 0 ? atoi(cpus) : 1, &code);
    if (!rc) jm_batch_write_index(&b, NULL);
    if (!rc && code) rc = jm_fail(JM_ERR_BATCH, "%s: failed (exit %d); see %s/logs/%s.log", b.caps[i].name, code, b.root, b.caps[i].name);
    jm_batch_free(&b);
    return rc;
}

int jm_cmd_batch(int argc, char **argv)
{
    batch_args a;
    int rc = parse_batch_args(argc, argv, &a);
    if (rc) return rc > 0 ? JM_OK : rc;
    jm_log_set_level(a.quiet ? JM_LOG_WARN : a.verbose ? JM_LOG_DEBUG : JM_LOG_INFO);
    if (a.status) return jm_batch_status(a.root);
    if (a.task) return run_task(a.root);
    char root[4096], lock[4200];
    jm_batch b;
    if ((rc = jm_batch_parse(a.list, a.root, a.config, &b))) return rc; /* before anything is made */
    if ((rc = jm_batch_validate(&b))) { /* every capture's inputs and settings, before the first runs */
        jm_batch_free(&b);
        return rc;
    }
    if ((rc = open_root(a.root, root, sizeof root))) {
        jm_batch_free(&b);
        return rc;
    }
    snprintf(b.root, sizeof b.root, "%s", root);
    int fd = jm_path_join(lock, sizeof lock, root, "batch.lock") ? -1 : open(lock, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0 || flock(fd, LOCK_EX | LOCK_NB)) rc = jm_fail(JM_ERR_IO, "%s: another jolimas batch is using this folder", a.root);
    char logs[4200];
    if (!rc && !(rc = jm_path_join(logs, sizeof logs, root, "logs"))) rc = jm_mkdir_p(logs);
    if (!rc) rc = jm_batch_save(&b);
    int failed = 0;
    if (!rc && a.slurm) rc = jm_batch_submit(&b, &a.so);
    else if (!rc) rc = run_local(&b, a.jobs, &failed);
    if (!rc && failed) rc = jm_fail(JM_ERR_BATCH, "batch: %d of %d captures failed (see %s/index.html)", failed, b.n, a.root);
    else if (!rc && !a.slurm) jm_info("batch: all %d captures done: %s/index.html", b.n, a.root);
    if (fd >= 0) close(fd);
    jm_batch_free(&b);
    return rc;
}
