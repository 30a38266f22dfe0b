/* Synthetic geometry shared by tests and benchmarks: cameras looking at the plane z = 0 from
 * above, on an arc like a handheld walk, and their mirrored versions. */
#ifndef JM_SYNTH_H
#define JM_SYNTH_H

#include "sfm/camera.h"
#include "specular/quadric.h"

#include <math.h>
#include <string.h>

/* Camera i of n on an arc of `arc_deg` degrees at radius r and height h around (0, 0, 0),
 * looking at `target`. K = [f 0 cx; 0 f cy; 0 0 1]. R, t world->camera (COLMAP convention). */
static inline void jm_synth_camera(int i, int n, double arc_deg, double r, double h, const double target[3], double R[9],
                                   double t[3])
{
    double ang = (-0.5 + (n > 1 ? (double)i / (n - 1) : 0.5)) * arc_deg * 3.14159265358979323846 / 180 - 1.5707963267948966;
    double C[3] = {r * cos(ang), r * sin(ang), h};
    double z[3] = {target[0] - C[0], target[1] - C[1], target[2] - C[2]};
    double zn = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
    for (int k = 0; k < 3; k++) z[k] /= zn;
    double up[3] = {0, 0, 1};
    /* x = z cross up (right), y = z cross x (down) */
    double x[3] = {z[1] * up[2] - z[2] * up[1], z[2] * up[0] - z[0] * up[2], z[0] * up[1] - z[1] * up[0]};
    double xn = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (int k = 0; k < 3; k++) x[k] /= xn;
    double y[3] = {z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]};
    for (int k = 0; k < 3; k++) R[k] = x[k], R[3 + k] = y[k], R[6 + k] = z[k];
    for (int k = 0; k < 3; k++) t[k] = -(R[3 * k] * C[0] + R[3 * k + 1] * C[1] + R[3 * k + 2] * C[2]);
}

/* S of the plane z = 0. */
static inline void jm_synth_S_z0(double S[16])
{
    memset(S, 0, 16 * sizeof(double));
    S[0] = S[5] = S[15] = 1;
    S[10] = -1;
}

#endif
