#include "colmap_run.h"

#include "../io/fs.h"
#include "colmap_db.h"
#include "../io/proc.h"
#include "../core/log.h"
#include "../core/status.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int jm_colmap_version(int *version)
{
    *version = 0;
    char *argv[] = {"colmap", "help", NULL}, *text = NULL;
    int ec, rc = jm_proc_capture(argv, &ec, &text);
    if (rc) return rc;
    if (ec == 127) {
        free(text);
        return jm_fail(JM_ERR_COLMAP, "colmap: not found on PATH (install the Debian package 'colmap')");
    }
    const char *p = strstr(text, "COLMAP ");
    int maj = 0, min = 0;
    if (!p || sscanf(p, "COLMAP %d.%d", &maj, &min) != 2) {
        free(text);
        return jm_fail(JM_ERR_COLMAP, "colmap: cannot read the version from 'colmap help'");
    }
    free(text);
    *version = maj * 100 + min;
    return JM_OK;
}

/* Last non-empty line of the log, for error messages. */
static void last_line(const char *log, char *out, size_t n)
{
    char *text = NULL;
    out[0] = '\0';
    if (jm_read_file(log, &text, NULL)) return;
    char *end = text + strlen(text);
    while (end > text && (end[-1] == '\n' || end[-1] == '\r' || end[-1] == ' ')) *--end = '\0';
    char *s = strrchr(text, '\n');
    snprintf(out, n, "%s", s ? s + 1 : text);
    free(text);
}

typedef struct {
    char *v[64];
    int n;
    char buf[64][512];
} argv_t;

static void arg(argv_t *a, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void arg(argv_t *a, const char *fmt, ...)
{
    if (a->n >= 63) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(a->buf[a->n], sizeof a->buf[a->n], fmt, ap);
    va_end(ap);
    a->v[a->n] = a->buf[a->n];
    a->v[++a->n] = NULL;
}

/* A running COLMAP step: its log and where its own output starts there. */
typedef struct {
    const char *log, *step;
    long from;
} watch;

static double progress_every = 10;
void jm_colmap_set_progress_every(double seconds) { progress_every = seconds > 0 ? seconds : 10; }

/* Every progress_every seconds of a COLMAP step: its progress as its log last told it (images whose features are
 * extracted, images or blocks matched, registrations so far). */
static void tick(void *user, double elapsed)
{
    const watch *w = user;
    FILE *f = fopen(w->log, "r");
    char line[512], last[64] = "";
    long reg = 0;
    if (f && fseek(f, w->from, SEEK_SET) == 0)
        while (fgets(line, sizeof line, f)) {
            if (!strncmp(line, "Registering image #", 19)) reg++;
            else if (!strncmp(line, "Processed file [", 16) || !strncmp(line, "Matching image [", 16) || !strncmp(line, "Matching block [", 16))
                snprintf(last, sizeof last, "%.*s", (int)strcspn(line, "]\n") + 1, line);
        }
    if (f) fclose(f);
    if (reg) jm_info("sfm: colmap %s: %ld registered so far, %.0f s", w->step, reg, elapsed);
    else if (*last) jm_info("sfm: colmap %s: %s, %.0f s", w->step, last, elapsed);
    else jm_info("sfm: colmap %s: running, %.0f s", w->step, elapsed);
}

static int run(argv_t *a, const char *log)
{
    jm_info("sfm: colmap %s", a->v[1]);
    struct stat st;
    watch w = {log, a->v[1], stat(log, &st) == 0 ? (long)st.st_size : 0};
    int ec, rc = jm_proc_run_ticking(a->v, log, &ec, progress_every, tick, &w);
    if (!rc && ec != 0) {
        char line[512];
        last_line(log, line, sizeof line);
        rc = jm_fail(JM_ERR_COLMAP, "colmap %s failed (exit %d); see %s: %s", a->v[1], ec, log, line);
    }
    return rc;
}

/* A fresh "colmap CMD --database_path DB". */
static void start(argv_t *a, const char *cmd, const char *db)
{
    memset(a, 0, sizeof *a);
    arg(a, "colmap");
    arg(a, "%s", cmd);
    arg(a, "--database_path");
    arg(a, "%s", db);
}

/* "--SEC.use_gpu 0 --SEC.num_threads N" (N = -1: all cores). */
static void cpu_only(argv_t *a, const char *sec, int threads)
{
    arg(a, "--%s.use_gpu", sec);
    arg(a, "0");
    arg(a, "--%s.num_threads", sec);
    arg(a, "%d", threads > 0 ? threads : -1);
}

/* feature_extractor's options shared by reconstruction and registration. */
static void extractor(argv_t *a, const char *db, const char *image_path, const char *fx, int max_features, int max_image_size, int threads,
                      int no_upsampling)
{
    start(a, "feature_extractor", db);
    arg(a, "--image_path");
    arg(a, "%s", image_path);
    cpu_only(a, fx, threads);
    arg(a, "--SiftExtraction.max_num_features");
    arg(a, "%d", max_features);
    arg(a, "--%s.max_image_size", fx); /* FeatureExtraction's in 3.13 (colmap PR 3600), SiftExtraction's before */
    arg(a, "%d", max_image_size);
    /* one descriptor per keypoint: a second orientation doubled the features of the plane's
     * texture and the matching time, and did not make the dev captures' poses better */
    arg(a, "--SiftExtraction.max_num_orientations");
    arg(a, "1");
    if (no_upsampling) { /* SiftExtraction's in every version */
        arg(a, "--SiftExtraction.first_octave");
        arg(a, "0");
    }
}

int jm_colmap_reconstruct(const jm_colmap_job *job, jm_colmap_model *model)
{
    memset(model, 0, sizeof *model);
    int version, rc;
    if ((rc = jm_colmap_version(&version))) return rc;
    if (version < 306)
        return jm_fail(JM_ERR_COLMAP, "colmap %d.%d is too old (jolimas needs 3.6 or newer)", version / 100, version % 100);
    /* option names moved in 3.13 */
    const char *fx = version >= 313 ? "FeatureExtraction" : "SiftExtraction";
    const char *fm = version >= 313 ? "FeatureMatching" : "SiftMatching";
    unlink(job->database);
    if ((rc = jm_mkdir_p(job->models_path))) return rc;

    argv_t a;
    extractor(&a, job->database, job->image_path, fx, job->max_features, job->max_image_size, job->threads, job->no_upsampling);
    arg(&a, "--ImageReader.single_camera");
    arg(&a, "1");
    arg(&a, "--ImageReader.camera_model");
    arg(&a, "%s", job->camera_model);
    if (job->camera_params && job->camera_params[0]) {
        arg(&a, "--ImageReader.camera_params");
        arg(&a, "%s", job->camera_params);
    }
    if (job->image_list) {
        arg(&a, "--image_list_path");
        arg(&a, "%s", job->image_list);
    }
    if ((rc = run(&a, job->log_path)) || (rc = jm_colmap_db_renumber(job->database))) return rc; /* the same model every run */

    if (job->match) {
        if ((rc = job->match(job->match_arg, job->database, job->import_matches))) return rc;
        start(&a, "matches_importer", job->database);
        cpu_only(&a, fm, job->threads);
        arg(&a, "--match_list_path");
        arg(&a, "%s", job->import_matches);
        arg(&a, "--match_type");
        arg(&a, "raw");
    } else {
        start(&a, job->exhaustive ? "exhaustive_matcher" : "sequential_matcher", job->database);
        cpu_only(&a, fm, job->threads);
        if (!job->exhaustive) {
            arg(&a, "--SequentialMatching.overlap");
            arg(&a, "%d", job->overlap);
        }
    }
    if ((rc = run(&a, job->log_path))) return rc;

    start(&a, "mapper", job->database);
    arg(&a, "--image_path");
    arg(&a, "%s", job->image_path);
    arg(&a, "--output_path");
    arg(&a, "%s", job->models_path);
    arg(&a, "--random_seed");
    arg(&a, "%d", job->seed);
    arg(&a, "--Mapper.min_model_size");
    arg(&a, "%d", job->min_model_size);
    if (job->camera_params && job->camera_params[0]) {
        arg(&a, "--Mapper.ba_refine_focal_length");
        arg(&a, "0");
        arg(&a, "--Mapper.ba_refine_extra_params");
        arg(&a, "%d", job->refine_distortion ? 1 : 0);
    }
    arg(&a, "--Mapper.num_threads");
    arg(&a, "%d", job->single_thread ? 1 : (job->threads > 0 ? job->threads : -1));
    if ((rc = run(&a, job->log_path))) return rc;

    /* sub-models 0, 1, ... in no size order: take the one with the most registered images */
    size_t best = 0;
    for (int i = 0; i < 100; i++) {
        char dir[4200];
        if ((rc = jm_path_fmt(dir, sizeof dir, "%s/%d", job->models_path, i))) {
            jm_colmap_free(model);
            return rc;
        }
        if (!jm_is_dir(dir)) continue;
        jm_colmap_model m;
        if ((rc = jm_colmap_read(dir, &m))) {
            jm_colmap_free(model);
            return jm_fail(JM_ERR_COLMAP, "colmap mapper wrote an unreadable model: %s", jm_last_error());
        }
        jm_debug("sfm: model %d has %zu images, %zu points", i, m.nimages, m.npoints);
        if (m.nimages > best) {
            jm_colmap_free(model);
            *model = m;
            best = m.nimages;
        } else {
            jm_colmap_free(&m);
        }
    }
    if (!best) return jm_fail(JM_ERR_COLMAP, "colmap mapper reconstructed no model (too little texture or overlap?); see %s", job->log_path);
    return JM_OK;
}

int jm_colmap_register(const jm_colmap_reg_job *job, jm_colmap_model *model)
{
    memset(model, 0, sizeof *model);
    int version, rc;
    if ((rc = jm_colmap_version(&version))) return rc;
    const char *fx = version >= 313 ? "FeatureExtraction" : "SiftExtraction";
    const char *fm = version >= 313 ? "FeatureMatching" : "SiftMatching";
    if ((rc = jm_mkdir_p(job->output_path))) return rc;
    argv_t a;
    extractor(&a, job->database, job->image_path, fx, job->max_features, job->max_image_size, job->threads, job->no_upsampling);
    arg(&a, "--image_list_path");
    arg(&a, "%s", job->image_list);
    arg(&a, "--ImageReader.existing_camera_id");
    arg(&a, "%u", job->camera_id);
    if ((rc = run(&a, job->log_path))) return rc;

    start(&a, "matches_importer", job->database);
    cpu_only(&a, fm, job->threads);
    arg(&a, "--match_list_path");
    arg(&a, "%s", job->pairs);
    arg(&a, "--match_type");
    arg(&a, "pairs");
    if ((rc = run(&a, job->log_path))) return rc;

    start(&a, "image_registrator", job->database);
    arg(&a, "--input_path");
    arg(&a, "%s", job->input_path);
    arg(&a, "--output_path");
    arg(&a, "%s", job->output_path);
    arg(&a, "--Mapper.num_threads");
    arg(&a, "%d", job->threads > 0 ? job->threads : -1);
    if ((rc = run(&a, job->log_path))) return rc;
    if ((rc = jm_colmap_read(job->output_path, model)))
        return jm_fail(JM_ERR_COLMAP, "colmap image_registrator wrote an unreadable model: %s", jm_last_error());
    return JM_OK;
}
