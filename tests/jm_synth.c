/* jm_synth OUT [--frames N] [--size WxH] [--lights 1|2] [--switch A-B] [--switch2 A-B] [--tube LENGTH] [--panel LENGTHxWIDTH] [--ellipsoid A,B,C] [--blur PX:A-B] [--bricks 1] [--contrast C] [--boxes N] [--white-boxes 1] [--occluder FRAME[:SIDE]] [--white-sheet LIGHT[:HALF]] [--exposure-drift D] [--arc DEG] [--sway DX,DY,DZ] [--shininess N] [--ks K] [--intensity I] [--hdr pq|hlg] [--seed S]: writes a
 * synthetic capture with ground truth (see tests/synth_scene.h). */
#include "synth_scene.h"

#include "core/status.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(int argc, char **argv)
{
    if (argc < 2 || argv[1][0] == '-') { /* OUT first: "--help" is not a folder to render into */
        fprintf(stderr, "usage: jm_synth OUT [--frames N] [--size WxH] [--lights 1|2] [--switch A-B] [--switch2 A-B] [--tube LENGTH] [--panel LENGTHxWIDTH] [--ellipsoid A,B,C] [--blur PX:A-B] [--bricks 1] [--contrast C] [--boxes N] [--white-boxes 1] [--occluder FRAME[:SIDE]] [--white-sheet LIGHT[:HALF]] [--exposure-drift D] [--arc DEG] [--sway DX,DY,DZ] [--shininess N] [--ks K] [--intensity I] [--hdr pq|hlg] [--seed S]\n");
        return 2;
    }
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    for (int i = 2; i + 1 < argc; i += 2) {
        if (!strcmp(argv[i], "--frames")) o.frames = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--size")) sscanf(argv[i + 1], "%dx%d", &o.width, &o.height), o.focal = 500.0 * o.width / 640;
        else if (!strcmp(argv[i], "--shininess")) o.shininess = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--intensity")) o.intensity[0] = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--ks")) o.ks = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--seed")) o.seed = strtoull(argv[i + 1], NULL, 10);
        else if (!strcmp(argv[i], "--switch")) sscanf(argv[i + 1], "%d-%d", &o.off_from[0], &o.off_to[0]);
        else if (!strcmp(argv[i], "--tube")) o.length[0] = atof(argv[i + 1]), o.yaw[0] = 0.3;
        else if (!strcmp(argv[i], "--panel")) sscanf(argv[i + 1], "%lfx%lf", &o.length[0], &o.breadth[0]), o.yaw[0] = 0.3;
        else if (!strcmp(argv[i], "--ellipsoid"))
            sscanf(argv[i + 1], "%lf,%lf,%lf", &o.ellipsoid[0][0], &o.ellipsoid[0][1], &o.ellipsoid[0][2]), o.yaw[0] = 0.4;
        else if (!strcmp(argv[i], "--bricks")) o.bricks = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--contrast")) o.contrast = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--hdr")) o.hdr = !strcmp(argv[i + 1], "pq") ? 1 : !strcmp(argv[i + 1], "hlg") ? 2 : -1;
        else if (!strcmp(argv[i], "--boxes")) o.boxes = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--white-boxes")) o.white_boxes = atoi(argv[i + 1]);
        else if (!strcmp(argv[i], "--occluder")) sscanf(argv[i + 1], "%d:%lf", &o.occluder, &o.occluder_side);
        else if (!strcmp(argv[i], "--white-sheet")) o.white_sheet = atoi(argv[i + 1]) + 1, sscanf(argv[i + 1], "%*d:%lf", &o.white_sheet_half);
        else if (!strcmp(argv[i], "--exposure-drift")) o.exposure_drift = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--arc")) o.arc_deg = atof(argv[i + 1]);
        else if (!strcmp(argv[i], "--sway")) sscanf(argv[i + 1], "%lf,%lf,%lf", &o.sway[0][0], &o.sway[0][1], &o.sway[0][2]);
        else if (!strcmp(argv[i], "--blur")) sscanf(argv[i + 1], "%lf:%d-%d", &o.blur_px, &o.blur_from, &o.blur_to);
        else if (!strcmp(argv[i], "--lights") && atoi(argv[i + 1]) == 2) {
            o.nlights = 2;
            o.light[1][0] = 0.5, o.light[1][1] = 0.35, o.light[1][2] = 1.5, o.intensity[1] = 1.8;
        } else if (!strcmp(argv[i], "--switch2")) {
            sscanf(argv[i + 1], "%d-%d", &o.off_from[1], &o.off_to[1]);
        } else {
            fprintf(stderr, "jm_synth: unknown option %s\n", argv[i]);
            return 2;
        }
    }
    if (o.hdr < 0) {
        fprintf(stderr, "jm_synth: --hdr takes pq or hlg\n");
        return 2;
    }
    int rc = jm_synth_render(&o, argv[1]);
    if (rc) fprintf(stderr, "jm_synth: %s\n", jm_last_error());
    return rc ? 1 : 0;
}
