#include "stages.h"

#include "context.h"
#include "status.h"

/* Stages whose module has not landed yet say so instead of being skipped. */
#define NOT_YET(fn, name)                                                                    \
    int fn(jm_ctx *ctx)                                                                      \
    {                                                                                        \
        (void)ctx;                                                                           \
        return jm_fail(JM_ERR_NOT_IMPLEMENTED, "stage '%s' is not implemented yet", name);   \
    }
#ifndef JM_HAVE_FRAMES
NOT_YET(jm_stage_frames, "frames")
#endif
#ifndef JM_HAVE_SFM
NOT_YET(jm_stage_sfm, "sfm")
#endif
#ifndef JM_HAVE_PLANE
NOT_YET(jm_stage_plane, "plane")
#endif
#ifndef JM_HAVE_DETECT
NOT_YET(jm_stage_detect, "detect")
#endif
#ifndef JM_HAVE_TRACKS
NOT_YET(jm_stage_tracks, "tracks")
#endif
#ifndef JM_HAVE_QUADRICS
NOT_YET(jm_stage_quadrics, "quadrics")
#endif
#ifndef JM_HAVE_PREDICT
NOT_YET(jm_stage_predict, "predict")
#endif
#ifndef JM_HAVE_EXPORT
NOT_YET(jm_stage_export, "export")
#endif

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
static const char *const out_detect[] = {"detections.json", "detect", NULL};
static const char *const out_tracks[] = {"tracks.json", NULL};
static const char *const out_quadrics[] = {"lights.json", NULL};
static const char *const out_predict[] = {"predictions.json", "masks", NULL};
static const char *const out_export[] = {"report.json", "report.html", "exr", "colmap_masks", "nerfstudio",
                                         "cleaned", "overlays", "dense", "dense.tmp", NULL};

const jm_stage jm_pipeline_stages[] = {
    {"frames", "frames", out_frames, run_frames},
    {"sfm", "sfm", out_sfm, run_sfm},
    {"plane", "plane", out_plane, run_plane},
    {"detect", "detect", out_detect, run_detect},
    {"tracks", "tracks,quadrics", out_tracks, run_tracks},
    {"quadrics", "quadrics", out_quadrics, run_quadrics},
    {"predict", "predict", out_predict, run_predict},
    {"export", "export", out_export, run_export},
};
const size_t jm_pipeline_stage_count = sizeof jm_pipeline_stages / sizeof jm_pipeline_stages[0];
