/* The detector's defaults, apart from the detector: the configuration links them without OpenCV. */
#include "detect.h"

#include "../io/srgb.h"

void jm_detect_opts_init(jm_detect_opts *o)
{
    o->specular_radiance = 0.5;
    o->diffuse_percentile = 75;
    o->value_floor = 150;
    o->value_margin = 5;
    o->saturation_max = 90;
    o->min_core_rise = 4;
    o->max_edge_drop = 24;
    o->min_area = 100;
    o->max_area_frac = 0.25;
    o->close_px = 3;
    o->min_fit_iou = 0.8;
    o->max_axis_ratio = 12;
    o->samples = 40;
    o->min_part_frac = 0.15;
    o->diffuse_map = 1;
    o->map_percentile = 50;
    o->map_min_views = 5;
    o->map_max_views = 60;
    o->map_max_spread = 0.25;
    o->map_exposure_spread = 0.04;
    o->keep_sharp = NULL;
    o->nkeep_sharp = 0;
    o->drop_regions = NULL;
    o->ndrop_regions = 0;
}

void jm_detect_opts_expose(jm_detect_opts *o, double exposure)
{
    if (exposure == 1) return; /* SDR: the options as given, to the bit */
    o->specular_radiance *= exposure;
    o->value_floor = jm_linear_to_srgb(exposure * jm_srgb_to_linear(o->value_floor));
}
