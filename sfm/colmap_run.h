/* Runs the colmap executable as a subprocess (CPU only) and maps option names by version. */
#ifndef JM_COLMAP_RUN_H
#define JM_COLMAP_RUN_H

#include "colmap_model.h"

typedef struct {
    const char *database;     /* path of the database (deleted first: a stale one ignores new options) */
    const char *image_path;   /* folder of images */
    const char *models_path;  /* folder for the mapper's sub-models (created) */
    const char *log_path;     /* COLMAP's stdout and stderr are appended here */
    const char *camera_model; /* e.g. "SIMPLE_RADIAL" */
    const char *camera_params;/* "" to estimate; else held fixed in bundle adjustment... */
    int refine_distortion;    /* ... except the distortion terms, if set */
    int exhaustive;           /* exhaustive matcher instead of sequential */
    int overlap;              /* sequential overlap */
    int max_features;
    int max_image_size;       /* SIFT runs on images downscaled to at most this many pixels a side */
    int threads;              /* extraction and matching threads (0 = all cores) */
    int single_thread;        /* mapper with one thread (reproducible models) */
    int seed;
    int min_model_size;
    /* non-NULL: instead of COLMAP's matcher, match(match_arg, database) writes raw matches to
     * import_matches after feature extraction, and matches_importer verifies them */
    int (*match)(void *match_arg, const char *database, const char *import_matches);
    void *match_arg;
    const char *import_matches;
    const char *image_list;   /* non-NULL: file of the image names (one per line) to use; else every image in image_path */
    int no_upsampling;        /* SIFT's first octave is the image itself (first_octave 0), not the image doubled */
} jm_colmap_job;

/* While a COLMAP step runs, its progress (from its log) is logged at info level every `seconds`
 * (default 10; <= 0 restores it). */
void jm_colmap_set_progress_every(double seconds);

/* Version of the colmap on PATH as major*100+minor (3.8 -> 308). JM_ERR_COLMAP if colmap is
 * missing or its version cannot be read. */
int jm_colmap_version(int *version);

/* feature_extractor -> matcher (or job->match and matches_importer) -> mapper; then reads the sub-model with the most registered
 * images into *model (caller frees). Errors name the failing command and the log. */
int jm_colmap_reconstruct(const jm_colmap_job *job, jm_colmap_model *model);

typedef struct {
    const char *database;    /* the fitted model's database, copied: new images are added to it */
    const char *image_path;  /* folder the names in image_list are relative to */
    const char *image_list;  /* file: one new image name per line */
    const char *pairs;       /* file: "a b" image-name pairs to match */
    const char *input_path;  /* the fitted model (ids as in the database) */
    const char *output_path; /* folder for the model with the new images registered (created) */
    const char *log_path;
    unsigned camera_id;      /* the new images share this existing camera */
    int max_features, max_image_size, threads;
    int no_upsampling;       /* as in jm_colmap_job */
} jm_colmap_reg_job;

/* feature_extractor (image_list, existing camera) -> matches_importer (pairs) ->
 * image_registrator; reads the resulting model into *model (caller frees). */
int jm_colmap_register(const jm_colmap_reg_job *job, jm_colmap_model *model);

#endif
