#include "stages.h"

#include "../report/report.h"
#include "../workspace/workspace.h"

#define ADAPT(fn) static int run_##fn(void *u) { return jm_stage_##fn((jm_ctx *)u); }
JM_STAGES(ADAPT)

/* Per stage: the config sections (or keys) its key hashes, what it writes, and what runs once its
 * record is saved. */
static const char *const sect_frames = "frames", *const sect_sfm = "sfm,run.seed", *const sect_plane = "plane,run.seed",
                         *const sect_detect = "detect", *const sect_tracks = "tracks,quadrics,run.seed", *const sect_quadrics = "quadrics",
                         *const sect_predict = "predict", *const sect_export = "export";
static const char *const out_frames[] = {"images", "images_linear", "frames.json", NULL};
static const char *const out_sfm[] = {"sparse", "sfm", NULL};
static const char *const out_plane[] = {"plane.json", NULL};
static const char *const out_detect[] = {"detections.json", "detect", "plane_diffuse.exr", "plane_diffuse.png", NULL};
static const char *const out_tracks[] = {"tracks.json", NULL};
static const char *const out_quadrics[] = {"lights.json", NULL};
static const char *const out_predict[] = {"predictions.json", "masks", NULL};
static const char *const out_export[] = {"report.json", "report.html", "exr", "colmap_masks", "nerfstudio",
                                         "cleaned", "overlays", "dense", "dense.tmp", NULL};
#define recorded_frames NULL
#define recorded_sfm NULL
#define recorded_plane NULL
#define recorded_detect NULL
#define recorded_tracks NULL
#define recorded_quadrics NULL
#define recorded_predict NULL
#define recorded_export jm_report_finish

#define ROW(fn) {#fn, sect_##fn, out_##fn, run_##fn, recorded_##fn},
const jm_stage jm_pipeline_stages[] = {JM_STAGES(ROW)};
const size_t jm_pipeline_stage_count = sizeof jm_pipeline_stages / sizeof jm_pipeline_stages[0];
