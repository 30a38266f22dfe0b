/* jolimas command-line interface. */
#include "../../io/cv.h"
#include "../../io/fs.h"
#include "../../io/json.h"
#include "../batch/batch.h"
#include "../batch/dataset.h"
#include "../run/context.h"
#include "../eval/eval.h"
#include "../report/info.h"
#include "../run/runner.h"
#include "../../core/log.h"
#include "cli.h"
#include "../stages/stages.h"
#include "../../core/status.h"
#include "../run/version.h"
#include "../workspace/frames_file.h"
#include "../workspace/guard.h"
#include "../workspace/lights_file.h"
#include "../workspace/plane_file.h"
#include "../../io/proc.h"

#include <getopt.h>
#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

static void usage_main(FILE *f)
{
    fprintf(f,
            "usage: jolimas <command> [options]\n\n"
            "commands:\n"
            "  run INPUT -o WS      the whole pipeline on a video, an image folder, or (--colmap) a model\n"
            "  detect IMAGE... -o D detect highlights in single images (for tuning)\n"
            "  predict --model WS IMAGES -o OUT  apply a fitted workspace to new images\n"
            "  eval WS GT           a finished workspace against ground truth (dev-data layout)\n"
            "  info WS [--json]     summary of a workspace\n"
            "  export WS            re-run the export stage of a workspace with new export.* settings\n"
            "  batch LIST -o ROOT   many captures, side by side (--jobs) or as a Slurm job array (--slurm)\n"
            "  dataset ROOT -o DS   one ML dataset (images, masks, COCO annotations, splits) from a batch\n"
            "  help [COMMAND]       this text, or a command's options\n"
            "  --version            jolimas's version\n\n"
            "Exit codes: 0 ok, 1 internal error, 2 usage, 3 bad input, 4 COLMAP failure,\n"
            "5 degenerate geometry, 6 I/O error, 8 a batch in which some capture failed.\n");
}

static void usage_run(FILE *f)
{
    fprintf(f,
            "usage: jolimas run INPUT -o WS [options]\n\n"
            "INPUT is a video file or a folder of images (png/jpg/tiff, taken in name order).\n\n"
            "  -o, --output WS        workspace folder (created)\n"
            "  -c, --config FILE      INI file applied over configs/default.ini's defaults\n"
            "      --set S.K=V        override one key (repeatable), e.g. --set detect.min_area=60\n"
            "      --colmap DIR       use this COLMAP model (cameras/images/points3D) instead of running COLMAP\n"
            "      --from STAGE       re-run from STAGE on\n"
            "      --until STAGE      stop after STAGE\n"
            "      --force            re-run every stage\n"
            "      --adopt            write into an existing folder that is not a workspace (jolimas never\n"
            "                         removes or replaces a file it did not write there)\n"
            "  -q, --quiet            warnings and errors only\n"
            "  -v, --verbose          debug messages\n\n"
            "stages: frames sfm plane detect tracks quadrics predict export\n");
}

static void usage_predict(FILE *f)
{
    fprintf(f,
            "usage: jolimas predict --model WS IMAGES -o OUT [options]\n\n"
            "Applies the lights fitted in workspace WS to new images of the same scene: IMAGES (a folder,\n"
            "or a video) are registered into WS's COLMAP model (colmap feature_extractor with WS's camera,\n"
            "matches_importer against every WS image, image_registrator), the plane and the lights are WS's,\n"
            "each light's on/off state is decided in the new images against WS's calibration of it, and OUT\n"
            "gets the same outputs as jolimas run. OUT starts from WS's effective configuration (WS/config.ini).\n\n"
            "  -m, --model WS         a finished workspace whose poses jolimas computed with COLMAP\n"
            "  -o, --output OUT       workspace for the new images (created; not WS)\n"
            "  -c, --config FILE      INI file applied over WS's configuration\n"
            "      --set S.K=V        override one key (repeatable)\n"
            "      --from, --until, --force, --adopt, -q, -v   as for jolimas run\n");
}

static int parse_level(int quiet, int verbose)
{
    if (quiet) jm_log_set_level(JM_LOG_WARN);
    if (verbose) jm_log_set_level(JM_LOG_DEBUG);
    return 0;
}

/* Identity of the inputs for the manifest: path, size and mtime of the video or of each image. */
static int input_key(const jm_ctx *ctx, char **out)
{
    size_t cap = 4096, len = 0;
    char *k = malloc(cap);
    if (!k) return jm_nomem(NULL);
    k[0] = '\0';
#define ADD(...)                                                               \
    do {                                                                       \
        int w_ = snprintf(k + len, cap - len, __VA_ARGS__);                    \
        while (w_ >= 0 && (size_t)w_ >= cap - len) {                           \
            char *nk_ = realloc(k, cap *= 2);                                  \
            if (!nk_) { free(k); return jm_nomem(NULL); } \
            k = nk_;                                                           \
            w_ = snprintf(k + len, cap - len, __VA_ARGS__);                    \
        }                                                                      \
        len += (size_t)w_;                                                     \
    } while (0)
    struct stat st;
    ADD("input=%s\ncolmap=%s\n", ctx->input, ctx->colmap_dir);
    if (ctx->model_ws[0]) {
        /* jolimas predict: a changed model re-runs everything */
        char mf[4][4200];
        if (jm_lights_file_path(ctx->model_ws, mf[0], sizeof mf[0]) || jm_plane_file_path(ctx->model_ws, mf[1], sizeof mf[1]) ||
            jm_path_join(mf[2], sizeof mf[2], ctx->model_ws, "sparse/images.bin") || jm_path_join(mf[3], sizeof mf[3], ctx->model_ws, "sfm/database.db")) {
            free(k);
            return JM_ERR_INPUT;
        }
        for (int f = 0; f < 4; f++)
            if (stat(mf[f], &st) == 0)
                ADD("%s %lld %lld.%09ld\n", mf[f], (long long)st.st_size, (long long)st.st_mtim.tv_sec, (long)st.st_mtim.tv_nsec);
    }
    if (ctx->colmap_dir[0]) {
        /* an imported model (or its numbered sub-models) that changes must invalidate sfm on */
        static const char *const model_files[] = {"cameras.bin", "images.bin", "points3D.bin", "cameras.txt", "images.txt", "points3D.txt", NULL};
        for (int sub = -1; sub < 10; sub++)
            for (const char *const *mf = model_files; *mf; mf++) {
                char p[4200];
                if (sub < 0 ? jm_path_join(p, sizeof p, ctx->colmap_dir, *mf) : jm_path_fmt(p, sizeof p, "%s/%d/%s", ctx->colmap_dir, sub, *mf)) {
                    free(k);
                    return JM_ERR_INPUT;
                }
                if (stat(p, &st) == 0)
                    ADD("%s %lld %lld.%09ld\n", p, (long long)st.st_size, (long long)st.st_mtim.tv_sec, (long)st.st_mtim.tv_nsec);
            }
    }
    if (ctx->input_is_video) {
        stat(ctx->input, &st);
        ADD("%lld %lld.%09ld\n", (long long)st.st_size, (long long)st.st_mtim.tv_sec, (long)st.st_mtim.tv_nsec);
    } else {
        char **names;
        size_t n;
        int rc = jm_list_files(ctx->input, jm_image_exts, &names, &n);
        if (rc) { free(k); return rc; }
        for (size_t i = 0; i < n; i++) {
            char p[4096];
            if (jm_path_join(p, sizeof p, ctx->input, names[i]) == JM_OK && stat(p, &st) == 0)
                ADD("%s %lld %lld.%09ld\n", names[i], (long long)st.st_size, (long long)st.st_mtim.tv_sec, (long)st.st_mtim.tv_nsec);
        }
        jm_free_list(names, n);
    }
#undef ADD
    *out = k;
    return JM_OK;
}

/* Every workspace-relative path jolimas rewrites: each stage's outputs and the root files
 * (NULL-terminated; the caller frees the array, not the strings). */
static const char **workspace_paths(void)
{
    size_t n = 0, k = 0;
    for (size_t i = 0; i < jm_pipeline_stage_count; i++)
        for (const char *const *p = jm_pipeline_stages[i].outputs; *p; p++) n++;
    for (const char *const *p = jm_guard_root_files; *p; p++) n++;
    const char **v = malloc((n + 1) * sizeof *v);
    if (!v) return NULL;
    for (size_t i = 0; i < jm_pipeline_stage_count; i++)
        for (const char *const *p = jm_pipeline_stages[i].outputs; *p; p++) v[k++] = *p;
    for (const char *const *p = jm_guard_root_files; *p; p++) v[k++] = *p;
    v[k] = NULL;
    return v;
}

/* The command line of jolimas run / predict. */
typedef struct {
    int predict, force, adopt, quiet, verbose, help;
    const char *ws, *from, *until, *model, *input, *colmap;
    const char *sets[256], *configs[64];
    int nsets, nconfigs;
} run_args;

static int parse_run_args(int argc, char **argv, int predict, run_args *a)
{
    static const struct option opts[] = {
        {"output", required_argument, 0, 'o'}, {"config", required_argument, 0, 'c'},
        {"set", required_argument, 0, 's'},    {"colmap", required_argument, 0, 'C'},
        {"from", required_argument, 0, 'f'},   {"until", required_argument, 0, 'u'},
        {"force", no_argument, 0, 'F'},        {"quiet", no_argument, 0, 'q'},
        {"verbose", no_argument, 0, 'v'},      {"help", no_argument, 0, 'h'},
        {"model", required_argument, 0, 'm'},  {"adopt", no_argument, 0, 'A'},
        {0, 0, 0, 0}};
    const char *cmd = predict ? "predict" : "run";
    memset(a, 0, sizeof *a);
    a->predict = predict;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, predict ? "o:c:m:qvh" : "o:c:qvh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': a->ws = optarg; break;
        case 'c':
            if (a->nconfigs == 64) return jm_fail(JM_ERR_USAGE, "too many -c options");
            a->configs[a->nconfigs++] = optarg;
            break;
        case 's':
            if (a->nsets == 256) return jm_fail(JM_ERR_USAGE, "too many --set options");
            a->sets[a->nsets++] = optarg;
            break;
        case 'C':
            if (predict) return jm_fail(JM_ERR_USAGE, "predict: --colmap is not an option (the model gives the poses)");
            a->colmap = optarg;
            break;
        case 'm':
            if (!predict) return jm_fail(JM_ERR_USAGE, "run: --model belongs to jolimas predict");
            a->model = optarg;
            break;
        case 'f': a->from = optarg; break;
        case 'u': a->until = optarg; break;
        case 'F': a->force = 1; break;
        case 'A': a->adopt = 1; break;
        case 'q': a->quiet = 1; break;
        case 'v': a->verbose = 1; break;
        case 'h': a->help = 1; return JM_OK;
        default: (predict ? usage_predict : usage_run)(stderr); return jm_fail(JM_ERR_USAGE, "%s: bad option (see jolimas help %s)", cmd, cmd);
        }
    }
    if (optind == argc - 1) a->input = argv[optind];
    return JM_OK;
}

/* The configuration: predict's model's, then each -c, then each --set. */
static int load_run_config(const run_args *a, jm_ctx *ctx)
{
    int rc;
    if (a->predict) {
        if (!a->model) return jm_fail(JM_ERR_USAGE, "predict: missing --model WS (see jolimas help predict)");
        if (!jm_lights_file_present(a->model)) return jm_fail(JM_ERR_INPUT, "%s: no lights.json: not a finished jolimas workspace", a->model);
        if (!realpath(a->model, ctx->model_ws)) return jm_fail(JM_ERR_INPUT, "%s: cannot resolve path", a->model);
        if ((rc = jm_config_load_ws(&ctx->cfg, ctx->model_ws))) return rc;
    }
    for (int i = 0; i < a->nconfigs; i++)
        if ((rc = jm_config_load(&ctx->cfg, a->configs[i]))) return rc;
    for (int i = 0; i < a->nsets; i++)
        if ((rc = jm_config_set(&ctx->cfg, a->sets[i]))) return rc;
    return JM_OK;
}

/* INPUT (video or image folder) and --colmap, checked and resolved into ctx. */
static int resolve_inputs(const run_args *a, jm_ctx *ctx)
{
    const char *cmd = a->predict ? "predict" : "run", *input = a->input;
    if (!input) return jm_fail(JM_ERR_USAGE, "%s: expected one INPUT (see jolimas help %s)", cmd, cmd);
    if (!a->ws) return jm_fail(JM_ERR_USAGE, "%s: missing -o %s (see jolimas help %s)", cmd, a->predict ? "OUT" : "WS", cmd);
    if (jm_is_dir(input)) {
        ctx->input_is_video = 0;
    } else if (jm_is_file(input)) {
        if (!jm_has_ext(input, jm_video_exts))
            return jm_fail(JM_ERR_INPUT, "%s: not a video (.mp4 .mov .avi .mkv .m4v .webm) or an image folder", input);
        ctx->input_is_video = 1;
    } else {
        return jm_fail(JM_ERR_INPUT, "%s: no such file or folder", input);
    }
    if (a->colmap && !jm_is_dir(a->colmap)) return jm_fail(JM_ERR_INPUT, "%s: --colmap: no such folder", a->colmap);
    if (a->colmap && ctx->input_is_video) return jm_fail(JM_ERR_USAGE, "--colmap needs INPUT to be the model's image folder, not a video");
    if (!realpath(input, ctx->input)) return jm_fail(JM_ERR_INPUT, "%s: cannot resolve path", input);
    if (a->colmap && !realpath(a->colmap, ctx->colmap_dir)) return jm_fail(JM_ERR_INPUT, "%s: cannot resolve path", a->colmap);
    return JM_OK;
}

/* Nothing the workspace rewrites may hold an input: checked before anything is written. */
static int check_inputs_outside(const run_args *a, const jm_ctx *ctx, const char *const *owned)
{
    char wsr[4096], cfgr[4096];
    int rc = jm_path_resolve(a->ws, wsr, sizeof wsr);
    if (!rc) rc = jm_guard_check_input(wsr, owned, ctx->input, "INPUT");
    if (!rc && ctx->colmap_dir[0]) rc = jm_guard_check_input(wsr, owned, ctx->colmap_dir, "--colmap");
    if (!rc && ctx->model_ws[0]) rc = jm_guard_check_input(wsr, owned, ctx->model_ws, "--model");
    for (int i = 0; i < a->nconfigs && !rc; i++)
        if (!(rc = jm_path_resolve(a->configs[i], cfgr, sizeof cfgr))) rc = jm_guard_check_input(wsr, owned, cfgr, "-c");
    if (!rc && a->predict && !strcmp(wsr, ctx->model_ws)) rc = jm_fail(JM_ERR_USAGE, "predict: -o must not be the model's workspace");
    return rc;
}

/* The stages over an open workspace (refused up front if they would replace what they do not
 * own; config.ini is written after that check). */
static int run_stages(const run_args *a, jm_ctx *ctx)
{
    char *key = NULL;
    int rc = input_key(ctx, &key);
    jm_runner_opts ro = {ctx->ws, &ctx->cfg, key, a->from, a->until, a->force, 1};
    jm_cv_set_threads(ctx->cfg.run.threads);
    if (!rc) rc = jm_runner_run(jm_pipeline_stages, jm_pipeline_stage_count, &ro, ctx);
    free(key);
    return rc;
}

/* jolimas run, and (predict != 0) jolimas predict, which adds --model and drops --colmap. */
static int cmd_run(int argc, char **argv, int predict)
{
    static jm_ctx ctx;
    static run_args a;
    memset(&ctx, 0, sizeof ctx);
    jm_config_init(&ctx.cfg);
    int rc = parse_run_args(argc, argv, predict, &a);
    if (rc) return rc;
    if (a.help) {
        (predict ? usage_predict : usage_run)(stdout);
        return JM_OK;
    }
    parse_level(a.quiet, a.verbose);
    if ((rc = load_run_config(&a, &ctx)) || (rc = resolve_inputs(&a, &ctx))) return rc;
    const char **owned = workspace_paths();
    if (!owned) return jm_nomem(NULL);
    jm_guard g = {.lock_fd = -1};
    if (!(rc = check_inputs_outside(&a, &ctx, owned)) && !(rc = jm_guard_open(&g, a.ws, "run", a.adopt))) {
        snprintf(ctx.ws, sizeof ctx.ws, "%s", g.root);
        jm_guard_remove_root_temps(ctx.ws, owned);
        rc = run_stages(&a, &ctx);
    }
    free(owned);
    jm_guard_close(&g);
    if (rc == JM_OK) jm_info("workspace ready: %s", ctx.ws);
    return rc;
}

static void usage_detect(FILE *f)
{
    fprintf(f, "usage: jolimas detect IMAGE... -o DIR [options]\n\n"
               "Runs the highlight detector alone (no poses: no undistortion) and writes DIR/<stem>.png\n"
               "(255 = highlight), DIR/<stem>_overlay.jpg and DIR/detections.json, for tuning [detect].\n\n"
               "  -o, --output DIR       output folder (created, or one jolimas detect made)\n"
               "  -c, --config FILE      INI file: its [detect] keys (and frames.max_dim) apply\n"
               "      --set detect.K=V   override one detector key (repeatable); other sections are refused\n"
               "  -q, --quiet            warnings and errors only\n"
               "  -v, --verbose          debug messages (why each blob was rejected)\n");
}

/* jolimas detect uses only the [detect] keys and frames.max_dim: any other --set is a mistake. */
static int detect_set(jm_config *cfg, const char *assignment)
{
    if (strncmp(assignment, "detect.", 7) && strncmp(assignment, "frames.max_dim=", 15))
        return jm_fail(JM_ERR_USAGE, "detect: --set %s: jolimas detect uses only detect.* keys (and frames.max_dim)", assignment);
    return jm_config_set(cfg, assignment);
}

static int cmd_detect(int argc, char **argv)
{
    static const struct option opts[] = {{"output", required_argument, 0, 'o'}, {"config", required_argument, 0, 'c'},
                                         {"set", required_argument, 0, 's'},    {"quiet", no_argument, 0, 'q'},
                                         {"verbose", no_argument, 0, 'v'},      {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    jm_config cfg;
    jm_config_init(&cfg);
    const char *out = NULL;
    int c, rc;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:c:qvh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'c': if ((rc = jm_config_load(&cfg, optarg))) return rc; break;
        case 's': if ((rc = detect_set(&cfg, optarg))) return rc; break;
        case 'q': jm_log_set_level(JM_LOG_WARN); break;
        case 'v': jm_log_set_level(JM_LOG_DEBUG); break;
        case 'h': usage_detect(stdout); return JM_OK;
        default: usage_detect(stderr); return jm_fail(JM_ERR_USAGE, "detect: bad option (see jolimas help detect)");
        }
    }
    if (!out) return jm_fail(JM_ERR_USAGE, "detect: missing -o DIR (see jolimas help detect)");
    if (optind >= argc) return jm_fail(JM_ERR_USAGE, "detect: no images given");
    for (int i = optind; i < argc; i++)
        if (!jm_is_file(argv[i])) return jm_fail(JM_ERR_INPUT, "%s: no such image", argv[i]);
    return jm_cmd_detect(argc - optind, argv + optind, out, &cfg);
}

static void usage_eval(FILE *f)
{
    fprintf(f, "usage: jolimas eval WS GT [-o FILE] [-q|-v]\n\n"
               "Compares a finished workspace with ground truth in the layout of the development captures\n"
               "(GT/gt/scene.json, GT/gt/mask_L<i>_<NNNN>.png, optional spec_L and diffuse_ files):\n"
               "camera poses after a similarity alignment of the camera centres, the plane normal, light\n"
               "count and centres, per-light predicted masks on fit and held-out frames, on/off states,\n"
               "detected and predicted union masks against a single-image threshold baseline, and cleaned\n"
               "images (PSNR inside the true highlight). Prints a table; writes JSON to FILE\n"
               "(default WS/eval.json).\n");
}

/* eval -o FILE: replaces only an earlier jolimas eval file, and writes nothing else into the
 * workspace; path gets the canonical FILE. */
static int eval_output_ok(const char *ws, const char *file, char *path, size_t n)
{
    char own[4200];
    int rc = jm_path_resolve(file, path, n);
    if (rc || (rc = jm_path_join(own, sizeof own, ws, jm_guard_eval_file))) return rc;
    if (!strcmp(path, own)) return JM_OK;
    if (jm_path_is_within(path, ws))
        return jm_fail(JM_ERR_USAGE, "%s: -o lies in the workspace %s, where jolimas eval writes only eval.json", file, ws);
    struct stat st;
    if (lstat(path, &st) != 0) return JM_OK;
    json_t *j = NULL;
    int ours = S_ISREG(st.st_mode) && jm_json_load(path, &j) == JM_OK &&
               !strcmp(json_string_value(json_object_get(j, "kind")) ? json_string_value(json_object_get(j, "kind")) : "", "jolimas eval");
    json_decref(j);
    jm_clear_error();
    return ours ? JM_OK : jm_fail(JM_ERR_USAGE, "%s: exists and is not a jolimas eval file; give -o another file", file);
}

static int cmd_eval(int argc, char **argv)
{
    static const struct option opts[] = {{"output", required_argument, 0, 'o'}, {"quiet", no_argument, 0, 'q'},
                                         {"verbose", no_argument, 0, 'v'},      {"help", no_argument, 0, 'h'},
                                         {0, 0, 0, 0}};
    const char *out = NULL;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:qvh", opts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'q': jm_log_set_level(JM_LOG_WARN); break;
        case 'v': jm_log_set_level(JM_LOG_DEBUG); break;
        case 'h': usage_eval(stdout); return JM_OK;
        default: usage_eval(stderr); return jm_fail(JM_ERR_USAGE, "eval: bad option (see jolimas help eval)");
        }
    }
    if (argc - optind != 2) return jm_fail(JM_ERR_USAGE, "eval: expected a workspace and a ground-truth folder");
    const char *ws = argv[optind], *gt = argv[optind + 1];
    char path[4200];
    if (!jm_is_dir(ws)) return jm_fail(JM_ERR_INPUT, "%s: no such workspace", ws);
    if (!jm_is_dir(gt)) return jm_fail(JM_ERR_INPUT, "%s: no such ground-truth folder", gt);
    if (!jm_guard_is_workspace(ws)) return jm_fail(JM_ERR_INPUT, "%s: not a jolimas workspace (no manifest.json)", ws);
    jm_guard g;
    int rc = jm_guard_open(&g, ws, "run", 0);
    if (!rc) rc = jm_path_join(path, sizeof path, g.root, jm_guard_eval_file);
    if (!rc && out) rc = eval_output_ok(g.root, out, path, sizeof path);
    json_t *r = NULL;
    if (!rc) rc = jm_eval(g.root, gt, &r);
    if (!rc) {
        json_object_set_new(r, "kind", json_string("jolimas eval"));
        rc = jm_json_save(r, path);
    }
    if (!rc) jm_eval_print(stdout, r);
    json_decref(r);
    jm_guard_close(&g);
    return rc;
}

static void usage_info(FILE *f)
{
    fprintf(f, "usage: jolimas info WS [--json]\n\n"
               "A workspace in a few lines: its input, frames and registered frames, the plane and its\n"
               "reconstruction check, each light (kind, centre, frames on / off / out of view, frames fitted),\n"
               "the output layouts present (with their file counts), and every stage's status and time from\n"
               "the manifest (with the count of warnings each logged). --json prints the same as JSON.\n");
}

static int cmd_info(int argc, char **argv)
{
    static const struct option opts[] = {{"json", no_argument, 0, 'j'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    int c, as_json = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case 'j': as_json = 1; break;
        case 'h': usage_info(stdout); return JM_OK;
        default: usage_info(stderr); return jm_fail(JM_ERR_USAGE, "info: bad option (see jolimas help info)");
        }
    }
    if (argc - optind != 1) return jm_fail(JM_ERR_USAGE, "info: expected one workspace");
    const char *ws = argv[optind];
    if (!jm_is_dir(ws)) return jm_fail(JM_ERR_INPUT, "%s: no such workspace", ws);
    json_t *o;
    int rc = jm_wsinfo_build(ws, &o);
    if (rc) return rc;
    if (as_json) {
        char *s = json_dumps(o, JSON_INDENT(2) | JSON_SORT_KEYS);
        if (s) printf("%s\n", s);
        free(s);
    } else {
        jm_wsinfo_print(stdout, o);
    }
    json_decref(o);
    return JM_OK;
}

static void usage_export(FILE *f)
{
    fprintf(f, "usage: jolimas export WS [-c FILE] [--set export.K=V]... [-q|-v]\n\n"
               "Re-runs only the export stage of a finished workspace, with its effective configuration\n"
               "(WS/config.ini) changed by -c and --set in the [export] section only (e.g. --set\n"
               "export.formats=colmap,nerfstudio,undistorted); every earlier stage must be done. The new\n"
               "settings are written to WS/config.ini, so a later jolimas run finds the export up to date.\n");
}

/* The configuration as INI text without its [export] section. */
static int without_export(const jm_config *c, char *buf, size_t n)
{
    int len = jm_config_format(c, NULL, buf, n);
    if (len < 0 || (size_t)len >= n) return jm_fail(JM_ERR_INTERNAL, "config: too long");
    char *a = strstr(buf, "[export]");
    if (a) {
        char *b = strstr(a + 1, "\n[");
        if (b) memmove(a, b + 1, strlen(b + 1) + 1);
        else *a = '\0';
    }
    return JM_OK;
}

static int cmd_export(int argc, char **argv)
{
    static const struct option opts[] = {{"config", required_argument, 0, 'c'}, {"set", required_argument, 0, 's'},
                                         {"quiet", no_argument, 0, 'q'},        {"verbose", no_argument, 0, 'v'},
                                         {"help", no_argument, 0, 'h'},         {0, 0, 0, 0}};
    static jm_ctx ctx;
    static jm_config base;
    static char b0[1 << 16], b1[1 << 16];
    const char *configs[16], *sets[64];
    int nc = 0, ns = 0, c, quiet = 0, verbose = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, "c:qvh", opts, NULL)) != -1) {
        switch (c) {
        case 'c':
            if (nc == 16) return jm_fail(JM_ERR_USAGE, "export: at most 16 -c files");
            configs[nc++] = optarg;
            break;
        case 's':
            if (ns == 64) return jm_fail(JM_ERR_USAGE, "export: at most 64 --set");
            sets[ns++] = optarg;
            break;
        case 'q': quiet = 1; break;
        case 'v': verbose = 1; break;
        case 'h': usage_export(stdout); return JM_OK;
        default: usage_export(stderr); return jm_fail(JM_ERR_USAGE, "export: bad option (see jolimas help export)");
        }
    }
    if (argc - optind != 1) return jm_fail(JM_ERR_USAGE, "export: expected one workspace");
    parse_level(quiet, verbose);
    const char *ws = argv[optind];
    if (!jm_is_dir(ws)) return jm_fail(JM_ERR_INPUT, "%s: no such workspace", ws);
    if (!jm_guard_is_workspace(ws)) return jm_fail(JM_ERR_INPUT, "%s: not a jolimas workspace (no manifest.json)", ws);
    memset(&ctx, 0, sizeof ctx);
    jm_config_init(&ctx.cfg);
    int rc = jm_config_load_ws(&ctx.cfg, ws);
    base = ctx.cfg;
    for (int i = 0; i < nc && !rc; i++) rc = jm_config_load(&ctx.cfg, configs[i]);
    for (int i = 0; i < ns && !rc; i++) rc = jm_config_set(&ctx.cfg, sets[i]);
    if (!rc && !(rc = without_export(&base, b0, sizeof b0)) && !(rc = without_export(&ctx.cfg, b1, sizeof b1)) && strcmp(b0, b1))
        rc = jm_fail(JM_ERR_USAGE, "export: -c and --set may change only [export] keys here (use jolimas run --from STAGE for the others)");
    /* the input, for the report: as the frames stage recorded it (the runner refuses a workspace whose frames stage did not run) */
    if (!rc && jm_frames_file_source(ws, ctx.input, sizeof ctx.input, &ctx.input_is_video)) jm_clear_error();
    jm_guard g = {.lock_fd = -1};
    if (!rc && !(rc = jm_guard_open(&g, ws, "run", 0))) {
        snprintf(ctx.ws, sizeof ctx.ws, "%s", g.root);
        jm_runner_opts ro = {ctx.ws, &ctx.cfg, NULL, NULL, NULL, 0, 1};
        rc = jm_runner_run_last(jm_pipeline_stages, jm_pipeline_stage_count, &ro, &ctx);
    }
    jm_guard_close(&g);
    if (rc == JM_OK) jm_info("exported: %s", ctx.ws);
    return rc;
}

static int cmd_help(int argc, char **argv)
{
    if (argc > 2) return jm_fail(JM_ERR_USAGE, "help: one command at most (see jolimas help)");
    if (argc < 2) usage_main(stdout);
    else if (!strcmp(argv[1], "run")) usage_run(stdout);
    else if (!strcmp(argv[1], "detect")) usage_detect(stdout);
    else if (!strcmp(argv[1], "eval")) usage_eval(stdout);
    else if (!strcmp(argv[1], "predict")) usage_predict(stdout);
    else if (!strcmp(argv[1], "info")) usage_info(stdout);
    else if (!strcmp(argv[1], "export")) usage_export(stdout);
    else if (!strcmp(argv[1], "batch") || !strcmp(argv[1], "dataset")) {
        char *h[] = {argv[1], "--help", NULL};
        (!strcmp(argv[1], "batch") ? jm_cmd_batch : jm_cmd_dataset)(2, h);
    } else if (!strcmp(argv[1], "help")) usage_main(stdout);
    else {
        usage_main(stderr);
        return jm_fail(JM_ERR_USAGE, "help: unknown command '%s'", argv[1]);
    }
    return JM_OK;
}

int main(int argc, char **argv)
{
    /* Per-frame buffers are megabytes: keep them in the heap rather than mmap'ing and unmapping
     * them for every frame (page faults made detection 4x slower). */
    mallopt(M_MMAP_THRESHOLD, 256 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
    jm_cv_quiet();
    jm_proc_stop_on_signals();
    if (argc < 2) {
        usage_main(stderr);
        return jm_exit_code(JM_ERR_USAGE);
    }
    const char *cmd = argv[1];
    int rc;
    if (!strcmp(cmd, "run")) rc = cmd_run(argc - 1, argv + 1, 0);
    else if (!strcmp(cmd, "predict")) rc = cmd_run(argc - 1, argv + 1, 1);
    else if (!strcmp(cmd, "detect")) rc = cmd_detect(argc - 1, argv + 1);
    else if (!strcmp(cmd, "eval")) rc = cmd_eval(argc - 1, argv + 1);
    else if (!strcmp(cmd, "help") || !strcmp(cmd, "--help") || !strcmp(cmd, "-h")) rc = cmd_help(argc - 1, argv + 1);
    else if (!strcmp(cmd, "--version")) {
        printf("jolimas %s\n", JM_VERSION);
        rc = JM_OK;
    } else if (!strcmp(cmd, "info")) rc = cmd_info(argc - 1, argv + 1);
    else if (!strcmp(cmd, "export")) rc = cmd_export(argc - 1, argv + 1);
    else if (!strcmp(cmd, "batch")) rc = jm_cmd_batch(argc - 1, argv + 1);
    else if (!strcmp(cmd, "dataset")) rc = jm_cmd_dataset(argc - 1, argv + 1);
    else {
        usage_main(stderr);
        rc = jm_fail(JM_ERR_USAGE, "unknown command '%s'", cmd);
    }
    if (rc) jm_error("%s", jm_last_error());
    return jm_exit_code(rc);
}
