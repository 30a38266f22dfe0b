#include "config.h"

#include "../../io/fs.h"
#include "../workspace/workspace.h"
#include "../../core/log.h"
#include "../../core/status.h"

#include <ini.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

typedef enum { T_INT, T_DBL, T_BOOL, T_STR, T_ENUM } key_type;

typedef struct {
    const char *section, *key;
    key_type type;
    size_t offset;
    double min, max;
    const char *def;
    const char *choices; /* T_ENUM: "a|b|c" */
    int (*check)(const char *v); /* T_STR: JM_OK, or a status with the message set */
} key_def;

/* "" or comma-separated finite numbers (COLMAP's --ImageReader.camera_params). */
static int check_numbers(const char *v)
{
    for (const char *p = v; *p;) {
        char *end;
        double x = strtod(p, &end);
        if (end == p || !isfinite(x) || (*end && *end != ','))
            return jm_fail(JM_ERR_USAGE, "sfm.camera_params = '%s': expected comma-separated numbers such as 500,320,240", v);
        p = *end ? end + 1 : end;
    }
    return JM_OK;
}

/* "" or "nx,ny,nz,d" with a non-zero normal. */
static int check_plane(const char *v)
{
    double p[4];
    int used = 0;
    if (!*v) return JM_OK;
    if (sscanf(v, "%lf,%lf,%lf,%lf%n", &p[0], &p[1], &p[2], &p[3], &used) != 4 || v[used])
        return jm_fail(JM_ERR_USAGE, "plane.given = '%s': expected nx,ny,nz,d", v);
    if (!(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] > 0) || !isfinite(p[3]))
        return jm_fail(JM_ERR_USAGE, "plane.given = '%s': the normal is zero", v);
    return JM_OK;
}

int jm_export_formats_parse(const char *spec, jm_export_formats *f)
{
    memset(f, 0, sizeof *f);
    char buf[JM_CFG_STR];
    snprintf(buf, sizeof buf, "%s", spec);
    for (char *save = NULL, *t = strtok_r(buf, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
        while (*t == ' ') t++;
        if (!strcmp(t, "colmap")) f->colmap = 1;
        else if (!strcmp(t, "nerfstudio")) f->nerfstudio = 1;
        else if (!strcmp(t, "undistorted")) f->undistorted = 1;
        else if (*t) return jm_fail(JM_ERR_USAGE, "export.formats: unknown format '%s' (colmap, nerfstudio, undistorted)", t);
    }
    return JM_OK;
}

static int check_formats(const char *v)
{
    jm_export_formats f;
    return jm_export_formats_parse(v, &f);
}

static int check_ranges(const char *v)
{
    unsigned char none[1];
    return jm_parse_frame_ranges(v, 0, none);
}

#define O(f) offsetof(jm_config, f)
static const key_def KEYS[] = {
    {"run", "threads", T_INT, O(run.threads), 0, 256, "0", NULL, NULL},
    {"run", "seed", T_INT, O(run.seed), 0, 2147483647, "1", NULL, NULL},

    {"frames", "stride", T_INT, O(frames.stride), 0, 100000, "0", NULL, NULL},
    {"frames", "target_count", T_INT, O(frames.target_count), 3, 100000, "60", NULL, NULL},
    {"frames", "sharpness_window", T_INT, O(frames.sharpness_window), 0, 100, "5", NULL, NULL},
    {"frames", "min_sharpness", T_DBL, O(frames.min_sharpness), 0, 1, "0.5", NULL, NULL},
    {"frames", "duplicate_diff", T_DBL, O(frames.duplicate_diff), 0, 255, "0.5", NULL, NULL},
    {"frames", "max_frames", T_INT, O(frames.max_frames), 3, 10000000, "100000", NULL, NULL},
    {"frames", "max_dim", T_INT, O(frames.max_dim), 16, 65536, "8192", NULL, NULL},
    {"frames", "video_images", T_ENUM, O(frames.video_images), 0, 0, "png", "png|jpg", NULL},

    {"sfm", "camera_model", T_ENUM, O(sfm.camera_model), 0, 0, "SIMPLE_RADIAL",
     "SIMPLE_PINHOLE|PINHOLE|SIMPLE_RADIAL|RADIAL|OPENCV", NULL},
    {"sfm", "camera_params", T_STR, O(sfm.camera_params), 0, 0, "", NULL, check_numbers},
    {"sfm", "features", T_ENUM, O(sfm.features), 0, 0, "auto", "auto|klt|sift", NULL},
    {"sfm", "matcher", T_ENUM, O(sfm.matcher), 0, 0, "auto", "auto|sequential|exhaustive", NULL},
    {"sfm", "overlap", T_INT, O(sfm.overlap), 1, 1000, "5", NULL, NULL},
    {"sfm", "exhaustive_max", T_INT, O(sfm.exhaustive_max), 0, 100000, "20", NULL, NULL},
    {"sfm", "min_registered", T_INT, O(sfm.min_registered), 3, 1000000, "3", NULL, NULL},
    {"sfm", "min_registered_share", T_DBL, O(sfm.min_registered_share), 0, 1, "0.5", NULL, NULL},
    {"sfm", "max_features", T_INT, O(sfm.max_features), 100, 100000, "4096", NULL, NULL},
    {"sfm", "max_image_size", T_INT, O(sfm.max_image_size), 100, 100000, "2048", NULL, NULL},
    {"sfm", "focal_recheck", T_DBL, O(sfm.focal_recheck), 0, 100, "0.05", NULL, NULL},
    {"sfm", "single_thread", T_BOOL, O(sfm.single_thread), 0, 1, "true", NULL, NULL},

    {"plane", "ransac_iterations", T_INT, O(plane.ransac_iterations), 10, 1000000, "2000", NULL, NULL},
    {"plane", "inlier_threshold", T_DBL, O(plane.inlier_threshold), 1e-6, 1, "0.01", NULL, NULL},
    {"plane", "min_inliers", T_INT, O(plane.min_inliers), 3, 100000000, "30", NULL, NULL},
    {"plane", "min_agreement", T_DBL, O(plane.min_agreement), 0, 1, "0.7", NULL, NULL},
    {"plane", "max_focal_disagreement", T_DBL, O(plane.max_focal_disagreement), 0, 100, "0.1", NULL, NULL},
    {"plane", "given", T_STR, O(plane.given), 0, 0, "", NULL, check_plane},

    {"detect", "specular_radiance", T_DBL, O(detect.specular_radiance), 0.001, 1, "0.5", NULL, NULL},
    {"detect", "diffuse_percentile", T_DBL, O(detect.diffuse_percentile), 1, 99, "75", NULL, NULL},
    {"detect", "diffuse_map", T_BOOL, O(detect.diffuse_map), 0, 1, "true", NULL, NULL},
    {"detect", "map_percentile", T_DBL, O(detect.map_percentile), 1, 99, "50", NULL, NULL},
    {"detect", "map_min_views", T_INT, O(detect.map_min_views), 1, 10000, "5", NULL, NULL},
    {"detect", "map_max_views", T_INT, O(detect.map_max_views), 1, 10000, "60", NULL, NULL},
    {"detect", "map_max_spread", T_DBL, O(detect.map_max_spread), 0, 100, "0.25", NULL, NULL},
    {"detect", "map_exposure_spread", T_DBL, O(detect.map_exposure_spread), 0, 1e9, "0.04", NULL, NULL},
    {"detect", "value_floor", T_DBL, O(detect.value_floor), 0, 255, "150", NULL, NULL},
    {"detect", "value_margin", T_DBL, O(detect.value_margin), 0, 255, "5", NULL, NULL},
    {"detect", "saturation_max", T_DBL, O(detect.saturation_max), 0, 255, "90", NULL, NULL},
    {"detect", "min_core_rise", T_DBL, O(detect.min_core_rise), 0, 255, "4", NULL, NULL},
    {"detect", "max_edge_drop", T_DBL, O(detect.max_edge_drop), 0, 255, "24", NULL, NULL},
    {"detect", "min_area", T_INT, O(detect.min_area), 1, 100000000, "100", NULL, NULL},
    {"detect", "max_area_frac", T_DBL, O(detect.max_area_frac), 0, 1, "0.25", NULL, NULL},
    {"detect", "close_px", T_INT, O(detect.close_px), 0, 50, "3", NULL, NULL},
    {"detect", "min_fit_iou", T_DBL, O(detect.min_fit_iou), 0, 1, "0.8", NULL, NULL},
    {"detect", "max_axis_ratio", T_DBL, O(detect.max_axis_ratio), 1, 1000, "12", NULL, NULL},
    {"detect", "samples", T_INT, O(detect.samples), 8, 1000, "40", NULL, NULL},

    {"tracks", "ray_tolerance", T_DBL, O(tracks.ray_tolerance), 1e-6, 10, "0.05", NULL, NULL},
    {"tracks", "min_views", T_INT, O(tracks.min_views), 3, 1000000, "3", NULL, NULL},
    {"tracks", "min_height", T_DBL, O(tracks.min_height), 0, 10, "0.1", NULL, NULL},
    {"tracks", "min_spread_deg", T_DBL, O(tracks.min_spread_deg), 0, 180, "10", NULL, NULL},
    {"tracks", "ransac_iterations", T_INT, O(tracks.ransac_iterations), 10, 10000000, "2000", NULL, NULL},
    {"tracks", "match_coverage", T_DBL, O(tracks.match_coverage), 0, 1, "0.3", NULL, NULL},
    {"tracks", "switch_cost", T_DBL, O(tracks.switch_cost), 0, 1000, "1", NULL, NULL},
    {"tracks", "absent_weight", T_DBL, O(tracks.absent_weight), 0, 1, "0.6", NULL, NULL},
    {"tracks", "evidence_scale", T_DBL, O(tracks.evidence_scale), 1e-6, 10, "0.2", NULL, NULL},

    {"quadrics", "fit_frames", T_STR, O(quadrics.fit_frames), 0, 0, "all", NULL, check_ranges},
    {"quadrics", "refine", T_BOOL, O(quadrics.refine), 0, 1, "true", NULL, NULL},
    {"quadrics", "loss", T_ENUM, O(quadrics.loss), 0, 0, "cauchy", "none|huber|cauchy", NULL},
    {"quadrics", "loss_scale", T_DBL, O(quadrics.loss_scale), 1e-6, 1000, "2.0", NULL, NULL},
    {"quadrics", "max_iterations", T_INT, O(quadrics.max_iterations), 1, 10000, "100", NULL, NULL},

    {"predict", "dilate_px", T_INT, O(predict.dilate_px), 0, 200, "0", NULL, NULL},
    {"predict", "soft_falloff", T_DBL, O(predict.soft_falloff), 0.01, 10, "0.5", NULL, NULL},
    {"predict", "masks", T_ENUM, O(predict.masks), 0, 0, "binary", "binary|soft", NULL},

    {"export", "formats", T_STR, O(export_.formats), 0, 0, "colmap,nerfstudio", NULL, check_formats},
    {"export", "exr", T_BOOL, O(export_.exr), 0, 1, "true", NULL, NULL},
    {"export", "exr_plate", T_BOOL, O(export_.exr_plate), 0, 1, "false", NULL, NULL},
    {"export", "overlays", T_BOOL, O(export_.overlays), 0, 1, "true", NULL, NULL},
    {"export", "cleaned", T_BOOL, O(export_.cleaned), 0, 1, "true", NULL, NULL},
    {"export", "every_frame", T_BOOL, O(export_.every_frame), 0, 1, "false", NULL, NULL},
};
#undef O
#define NKEYS (sizeof KEYS / sizeof KEYS[0])

size_t jm_config_key_count(void) { return NKEYS; }

void jm_config_key_name(size_t i, const char **section, const char **key)
{
    *section = KEYS[i].section;
    *key = KEYS[i].key;
}

static const key_def *find_key(const char *section, const char *key, int *section_known)
{
    *section_known = 0;
    for (size_t i = 0; i < NKEYS; i++) {
        if (strcmp(KEYS[i].section, section)) continue;
        *section_known = 1;
        if (!strcmp(KEYS[i].key, key)) return &KEYS[i];
    }
    return NULL;
}

static int choice_ok(const char *choices, const char *v)
{
    size_t n = strlen(v);
    for (const char *p = choices; *p;) {
        const char *bar = strchr(p, '|');
        size_t len = bar ? (size_t)(bar - p) : strlen(p);
        if (len == n && !strncmp(p, v, n)) return 1;
        if (!bar) break;
        p = bar + 1;
    }
    return 0;
}

/* Parses and stores one value; on error writes the reason into err and returns -1. */
static int set_value(jm_config *c, const key_def *k, const char *v, char *err, size_t errn)
{
    char *end;
    void *dst = (char *)c + k->offset;
    switch (k->type) {
    case T_INT: {
        long x = strtol(v, &end, 10);
        if (!*v || *end) return snprintf(err, errn, "%s.%s = '%s' is not an integer", k->section, k->key, v), -1;
        if (x < k->min || x > k->max)
            return snprintf(err, errn, "%s.%s = %ld is out of range [%.0f, %.0f]", k->section, k->key, x, k->min, k->max), -1;
        *(int *)dst = (int)x;
        return 0;
    }
    case T_DBL: {
        double x = strtod(v, &end);
        if (!*v || *end || !isfinite(x))
            return snprintf(err, errn, "%s.%s = '%s' is not a number", k->section, k->key, v), -1;
        if (x < k->min || x > k->max)
            return snprintf(err, errn, "%s.%s = %g is out of range [%g, %g]", k->section, k->key, x, k->min, k->max), -1;
        *(double *)dst = x;
        return 0;
    }
    case T_BOOL: {
        static const char *yes[] = {"true", "yes", "on", "1"}, *no[] = {"false", "no", "off", "0"};
        for (int i = 0; i < 4; i++) {
            if (!strcasecmp(v, yes[i])) return *(int *)dst = 1, 0;
            if (!strcasecmp(v, no[i])) return *(int *)dst = 0, 0;
        }
        return snprintf(err, errn, "%s.%s = '%s' is not a boolean (true/false)", k->section, k->key, v), -1;
    }
    case T_ENUM:
        if (!choice_ok(k->choices, v))
            return snprintf(err, errn, "%s.%s = '%s' is not one of %s", k->section, k->key, v, k->choices), -1;
        /* fall through */
    case T_STR:
        if (strlen(v) >= JM_CFG_STR)
            return snprintf(err, errn, "%s.%s: value longer than %d bytes", k->section, k->key, JM_CFG_STR - 1), -1;
        if (k->check && k->check(v)) return snprintf(err, errn, "%s", jm_last_error()), -1;
        snprintf((char *)dst, JM_CFG_STR, "%s", v);
        return 0;
    }
    return -1;
}

void jm_config_init(jm_config *c)
{
    char err[256];
    memset(c, 0, sizeof *c);
    jm_detect_opts_init(&c->detect);
    for (size_t i = 0; i < NKEYS; i++) set_value(c, &KEYS[i], KEYS[i].def, err, sizeof err);
}

/* Keys of earlier versions that no longer exist: a config file (a workspace's config.ini among
 * them) that sets one still loads, with a warning saying what replaced it. */
static const char *const RETIRED[][3] = {
    {"tracks", "off_frames", "each light's state now weighs every frame's evidence over the sequence (tracks.switch_cost, tracks.absent_weight)"},
    {"detect", "map_exposure", "a frame's gain is now read as exposure when it is uniform over the plane (detect.map_exposure_spread)"},
};

static const char *retired_key(const char *section, const char *name)
{
    for (size_t i = 0; i < sizeof RETIRED / sizeof RETIRED[0]; i++)
        if (!strcmp(section, RETIRED[i][0]) && !strcmp(name, RETIRED[i][1])) return RETIRED[i][2];
    return NULL;
}

typedef struct {
    jm_config *c;
    unsigned char seen[NKEYS];
    char err[512];
} parse_state;

static int on_ini(void *user, const char *section, const char *name, const char *value)
{
    parse_state *ps = user;
    if (ps->err[0]) return 1; /* keep only the first error */
    if (!section[0]) return snprintf(ps->err, sizeof ps->err, "key '%s' outside a [section]", name), 0;
    int known;
    const key_def *k = find_key(section, name, &known);
    if (!known) return snprintf(ps->err, sizeof ps->err, "unknown section [%s]", section), 0;
    const char *why = k ? NULL : retired_key(section, name);
    if (why) return jm_warn("config: key '%s.%s' is retired and ignored: %s", section, name, why), 1;
    if (!k) return snprintf(ps->err, sizeof ps->err, "unknown key '%s.%s'", section, name), 0;
    size_t idx = (size_t)(k - KEYS);
    if (ps->seen[idx])
        return snprintf(ps->err, sizeof ps->err,
                        "key '%s.%s' given twice (an indented line continues the previous value)",
                        section, name), 0;
    ps->seen[idx] = 1;
    return set_value(ps->c, k, value, ps->err, sizeof ps->err) == 0;
}

int jm_config_load(jm_config *c, const char *path)
{
    parse_state ps;
    memset(&ps, 0, sizeof ps);
    ps.c = c;
    int line = ini_parse(path, on_ini, &ps);
    if (line < 0) return jm_fail(JM_ERR_USAGE, "%s: cannot open config file", path);
    if (line > 0) {
        if (!ps.err[0]) snprintf(ps.err, sizeof ps.err, "syntax error (expected 'key = value' or '[section]')");
        return jm_fail(JM_ERR_USAGE, "%s:%d: %s", path, line, ps.err);
    }
    return JM_OK;
}

int jm_config_set(jm_config *c, const char *assignment)
{
    const char *dot = strchr(assignment, '.'), *eq = strchr(assignment, '=');
    if (!dot || !eq || dot > eq)
        return jm_fail(JM_ERR_USAGE, "--set %s: expected section.key=value", assignment);
    char section[64], key[64];
    size_t ls = (size_t)(dot - assignment), lk = (size_t)(eq - dot - 1);
    if (ls >= sizeof section || lk >= sizeof key)
        return jm_fail(JM_ERR_USAGE, "--set %s: unknown key", assignment);
    memcpy(section, assignment, ls);
    section[ls] = '\0';
    memcpy(key, dot + 1, lk);
    key[lk] = '\0';
    int known;
    const key_def *k = find_key(section, key, &known);
    const char *why = k ? NULL : retired_key(section, key);
    if (why) return jm_fail(JM_ERR_USAGE, "--set %s: retired key: %s", assignment, why);
    if (!k) return jm_fail(JM_ERR_USAGE, "--set %s: unknown key '%s.%s'", assignment, section, key);
    char err[512];
    if (set_value(c, k, eq + 1, err, sizeof err)) return jm_fail(JM_ERR_USAGE, "--set %s: %s", assignment, err);
    return JM_OK;
}

static int format_value(const jm_config *c, const key_def *k, char *buf, size_t n)
{
    const void *src = (const char *)c + k->offset;
    switch (k->type) {
    case T_INT: return snprintf(buf, n, "%d", *(const int *)src);
    case T_DBL: return snprintf(buf, n, "%.17g", *(const double *)src);
    case T_BOOL: return snprintf(buf, n, "%s", *(const int *)src ? "true" : "false");
    default: return snprintf(buf, n, "%s", (const char *)src);
    }
}

int jm_config_format(const jm_config *c, const char *section, char *buf, size_t n)
{
    size_t len = 0;
    const char *cur = "", *dot = section ? strchr(section, '.') : NULL;
    size_t slen = section ? (dot ? (size_t)(dot - section) : strlen(section)) : 0;
    buf[0] = '\0';
    for (size_t i = 0; i < NKEYS; i++) {
        const key_def *k = &KEYS[i];
        if (section && (strlen(k->section) != slen || strncmp(k->section, section, slen) || (dot && strcmp(k->key, dot + 1)))) continue;
        char val[JM_CFG_STR + 32];
        format_value(c, k, val, sizeof val);
        int w;
        if (!section && strcmp(cur, k->section)) {
            w = snprintf(buf + len, n - len, "%s[%s]\n", len ? "\n" : "", k->section);
            if (w < 0 || (size_t)w >= n - len) return -1;
            len += (size_t)w;
            cur = k->section;
        }
        w = snprintf(buf + len, n - len, "%s = %s\n", k->key, val);
        if (w < 0 || (size_t)w >= n - len) return -1;
        len += (size_t)w;
    }
    return (int)len;
}

int jm_config_write(const jm_config *c, const char *path)
{
    static const char head[] = "; effective jolimas configuration of this workspace (written by jolimas run)\n";
    size_t cap = 65536;
    char *buf = malloc(cap);
    if (!buf) return jm_nomem(path);
    memcpy(buf, head, sizeof head - 1);
    int n = jm_config_format(c, NULL, buf + sizeof head - 1, cap - sizeof head);
    int rc = n < 0 ? jm_fail(JM_ERR_INTERNAL, "%s: configuration too large", path)
                   : jm_write_file_atomic(path, buf, (size_t)n + sizeof head - 1);
    free(buf);
    return rc;
}

#define CONFIG_FILE "config.ini"

int jm_config_load_ws(jm_config *c, const char *ws)
{
    char path[4096];
    int rc = jm_ws_path(path, sizeof path, ws, CONFIG_FILE);
    return rc ? rc : jm_config_load(c, path);
}

int jm_config_write_ws(const jm_config *c, const char *ws)
{
    char path[4096];
    int rc = jm_ws_path(path, sizeof path, ws, CONFIG_FILE);
    return rc ? rc : jm_config_write(c, path);
}
