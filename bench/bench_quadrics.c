/* Reconstruct (linear), refine (Ceres) and predict (one conic per frame) 4 lights over 600 frames
 * of a synthetic walk, single-threaded; then predict a 1 m segment light (issue 17) in every
 * frame: its conics and their union's raster into a 640x480 mask. Usage: bench_quadrics [frames] [lights]. */
#include "core/log.h"
#include "core/rng.h"
#include "specular/conic.h"
#include "specular/predict.h"
#include "specular/quadric.h"
#include "specular/refine.h"
#include "specular/segment.h"
#include "tests/synth.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(int argc, char **argv)
{
    int F = argc > 1 ? atoi(argv[1]) : 600, NL = argc > 2 ? atoi(argv[2]) : 4, NS = 40;
    const double K[9] = {500, 0, 320, 0, 500, 240, 0, 0, 1}, target[3] = {0.2, -0.45, 0};
    double S[16];
    jm_synth_S_z0(S);
    double *Pm = malloc(sizeof(double) * 12 * (size_t)F), *Cs = malloc(sizeof(double) * 9 * (size_t)F),
           *pts = malloc(sizeof(double) * 2 * NS * (size_t)F);
    const double **Pv = malloc(sizeof *Pv * (size_t)F), **Sv = malloc(sizeof *Sv * (size_t)F);
    int *ns = malloc(sizeof *ns * (size_t)F);
    for (int i = 0; i < F; i++) {
        double R[9], t[3], P[12];
        jm_synth_camera(i, F, 120, 1.0, 1.0 + 0.2 * sin(0.05 * i), target, R, t);
        jm_camera_P(K, R, t, P);
        jm_mirror_camera(P, S, Pm + 12 * i);
    }
    jm_rng r;
    jm_rng_seed(&r, 1);
    double t_lin = 0, t_ref = 0, t_pred = 0, worst = 0;
    int iters = 0;
    for (int l = 0; l < NL; l++) {
        jm_ellipsoid e = {{0.3 - 0.2 * l, -0.2 + 0.1 * l, 1.4 + 0.05 * l}, {0.4, 0.25, 0.2}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
        double w[3] = {0.1 * l, -0.1, 0.2};
        jm_rodrigues(w, e.R);
        double Q[16], Ql[16], Qr[16];
        jm_ellipsoid_to_dual(&e, Q);
        int n = 0;
        for (int i = 0; i < F; i++) {
            jm_ellipse el;
            if (!jm_predict_has_conic(Pm + 12 * i, Q, &el, NULL)) continue;
            el.cx += 0.5 * jm_rng_normal(&r), el.cy += 0.5 * jm_rng_normal(&r);
            jm_ellipse_to_dual(&el, Cs + 9 * n);
            jm_ellipse_sample(&el, NS, pts + 2 * NS * n);
            for (int k = 0; k < 2 * NS; k++) pts[2 * NS * n + k] += 0.5 * jm_rng_normal(&r);
            Pv[n] = Pm + 12 * i, Sv[n] = pts + 2 * NS * n, ns[n] = NS;
            n++;
        }
        double *Pl = malloc(sizeof(double) * 12 * (size_t)n);
        for (int k = 0; k < n; k++) memcpy(Pl + 12 * k, Pv[k], 12 * sizeof(double));
        double t0 = jm_now();
        if (jm_quadric_linear(Pl, Cs, n, 1, Ql, NULL)) { fprintf(stderr, "linear failed\n"); return 1; }
        double t1 = jm_now();
        jm_refine_opts ro;
        jm_refine_opts_init(&ro);
        jm_lsq_summary sum;
        if (jm_refine_quadric(Pv, Sv, ns, n, Ql, &ro, Qr, &sum)) { fprintf(stderr, "refine failed\n"); return 1; }
        double t2 = jm_now();
        int valid = 0;
        for (int i = 0; i < F; i++) {
            jm_ellipse el;
            valid += jm_predict_has_conic(Pm + 12 * i, Qr, &el, NULL);
        }
        double t3 = jm_now();
        jm_ellipsoid f;
        jm_dual_to_ellipsoid(Qr, &f);
        double err = sqrt(pow(f.center[0] - e.center[0], 2) + pow(f.center[1] - e.center[1], 2) + pow(f.center[2] - e.center[2], 2));
        worst = fmax(worst, err);
        t_lin += t1 - t0, t_ref += t2 - t1, t_pred += t3 - t2, iters += sum.iterations;
        free(Pl);
        (void)valid;
    }
    printf("%d lights x %d frames (%d samples per view): linear %.3f s, refine %.3f s (%d iterations), predict %.4f s, total %.3f s; worst centre error %.2f mm\n",
           NL, F, NS, t_lin, t_ref, iters, t_pred, t_lin + t_ref + t_pred, 1000 * worst);
    /* a segment light: 1 m over the plane, its bead round in the plane (4 cm) and 1.5 cm thick */
    jm_segment sg;
    jm_ellipsoid bead = {{0.2, -0.3, 1.5}, {0.04, 0.04, 0.015}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    jm_ellipsoid_to_dual(&bead, sg.Q);
    sg.h[0] = 0.5 * cos(0.3), sg.h[1] = 0.5 * sin(0.3), sg.h[2] = 0, sg.bulge = 0, sg.g[0] = sg.g[1] = sg.g[2] = 0;
    unsigned char *mask = calloc(640 * 480, 1);
    jm_shape *sh = malloc(sizeof *sh);
    long conics = 0, px = 0;
    int shown = 0;
    double t4 = jm_now();
    for (int i = 0; i < F; i++) {
        if (!jm_segment_shape(Pm + 12 * i, &sg, 0, sh)) continue;
        conics += sh->n, shown++;
        px += (long)jm_predict_shape_raster(NULL, sh, mask, 640, 480, 255);
    }
    double t5 = jm_now();
    printf("segment light: %d frames, %.1f conics and %.0f pixels per frame: %.3f ms per frame (shape + raster)\n", shown,
           shown ? (double)conics / shown : 0, shown ? (double)px / shown : 0, shown ? 1000 * (t5 - t4) / shown : 0);
    free(mask), free(sh);
    return 0;
}
