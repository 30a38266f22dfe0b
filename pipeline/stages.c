#include "stages.h"

#include "context.h"
#include "report.h"

#define ADAPT(fn) static int run_##fn(void *u) { return jm_stage_##fn((jm_ctx *)u); }
ADAPT(frames)
ADAPT(sfm)
ADAPT(plane)
ADAPT(detect)
ADAPT(tracks)
ADAPT(quadrics)
ADAPT(predict)
ADAPT(export)

static const char *const out_frames[] = {"images", "frames.json", NULL};
static const char *const out_sfm[] = {"sparse", "sfm", NULL};
static const char *const out_plane[] = {"plane.json", NULL};
static const char *const out_detect[] = {"detections.json", "detect", "plane_diffuse.exr", "plane_diffuse.png", NULL};
static const char *const out_tracks[] = {"tracks.json", NULL};
static const char *const out_quadrics[] = {"lights.json", NULL};
static const char *const out_predict[] = {"predictions.json", "masks", NULL};
static const char *const out_export[] = {"report.json", "report.html", "exr", "colmap_masks", "nerfstudio",
                                         "cleaned", "overlays", "dense", "dense.tmp", NULL};

const jm_stage jm_pipeline_stages[] = {
    {"frames", "frames", out_frames, run_frames, NULL},
    {"sfm", "sfm,run.seed", out_sfm, run_sfm, NULL},
    {"plane", "plane,run.seed", out_plane, run_plane, NULL},
    {"detect", "detect", out_detect, run_detect, NULL},
    {"tracks", "tracks,quadrics,run.seed", out_tracks, run_tracks, NULL},
    {"quadrics", "quadrics", out_quadrics, run_quadrics, NULL},
    {"predict", "predict", out_predict, run_predict, NULL},
    {"export", "export", out_export, run_export, jm_report_finish},
};
const size_t jm_pipeline_stage_count = sizeof jm_pipeline_stages / sizeof jm_pipeline_stages[0];
