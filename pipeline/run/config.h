/* Configuration: every key of every stage, read from INI files (inih) and --set overrides. */
#ifndef JM_CONFIG_H
#define JM_CONFIG_H

#include "../../specular/detect.h"

#include <stddef.h>

#define JM_CFG_STR 256

typedef struct {
    struct { int threads, seed; } run;
    struct {
        int stride, target_count, sharpness_window, max_frames, max_dim;
        double min_sharpness, duplicate_diff;
        char video_images[JM_CFG_STR];
    } frames;
    struct {
        char camera_model[JM_CFG_STR], camera_params[JM_CFG_STR], features[JM_CFG_STR], matcher[JM_CFG_STR];
        int overlap, exhaustive_max, min_registered, max_features, max_image_size, single_thread;
        double focal_recheck, min_registered_share;
    } sfm;
    struct {
        int ransac_iterations, min_inliers;
        double inlier_threshold, min_agreement, max_focal_disagreement;
        char given[JM_CFG_STR];
    } plane;
    jm_detect_opts detect; /* the [detect] keys, and the detector's other defaults */
    struct {
        double ray_tolerance, min_spread_deg, min_height, match_coverage;
        double switch_cost, absent_weight, evidence_scale;
        int min_views, ransac_iterations;
    } tracks;
    struct {
        char fit_frames[JM_CFG_STR], loss[JM_CFG_STR];
        int refine, max_iterations;
        double loss_scale;
    } quadrics;
    struct {
        int dilate_px;
        double soft_falloff;
        char masks[JM_CFG_STR];
    } predict;
    struct {
        char formats[JM_CFG_STR];
        int exr, exr_plate, overlays, cleaned, every_frame;
    } export_;
} jm_config;

/* Sets every key to its documented default (the values in configs/default.ini). */
void jm_config_init(jm_config *c);

/* Applies an INI file on top of `c`. Unknown sections/keys, bad or out-of-range values and
 * repeated keys fail with JM_ERR_USAGE and "FILE:LINE: reason"; `c` may then be partly updated. */
int jm_config_load(jm_config *c, const char *path);

/* Applies one "section.key=value" override (from --set). */
int jm_config_set(jm_config *c, const char *assignment);

/* export.formats, parsed: JM_ERR_USAGE naming an unknown format. */
typedef struct {
    int colmap, nerfstudio, undistorted;
} jm_export_formats;
int jm_export_formats_parse(const char *spec, jm_export_formats *f);

/* Writes the canonical "key = value" lines of one section, or of the one key "section.key" (or
 * of all, section NULL, with [section] headers) into buf. Returns the length, or -1 if it does not fit. */
int jm_config_format(const jm_config *c, const char *section, char *buf, size_t n);

/* Writes the whole effective configuration to `path` atomically. */
int jm_config_write(const jm_config *c, const char *path);

/* A workspace's effective configuration, ws/config.ini: applied on top of c, and written. */
int jm_config_load_ws(jm_config *c, const char *ws);
int jm_config_write_ws(const jm_config *c, const char *ws);

/* Number of keys, and the section and key name of key i (for tests and docs). */
size_t jm_config_key_count(void);
void jm_config_key_name(size_t i, const char **section, const char **key);

#endif
