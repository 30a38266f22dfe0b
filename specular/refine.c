#include "refine.h"

#include "../core/numeric.h"
#include "../core/status.h"
#include "conic.h"
#include "quadric.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void jm_refine_opts_init(jm_refine_opts *o)
{
    o->max_iterations = 100;
    o->loss = JM_LOSS_CAUCHY;
    o->loss_scale = 2.0;
}

void jm_refine_params_to_dual(const double th[9], double Q[16])
{
    jm_ellipsoid e;
    memcpy(e.center, th, 3 * sizeof(double));
    jm_rodrigues(th + 3, e.R);
    for (int i = 0; i < 3; i++) e.axes[i] = exp(th[6 + i]);
    jm_ellipsoid_to_dual(&e, Q);
}

int jm_refine_dual_to_params(const double Q[16], double th[9])
{
    jm_ellipsoid e;
    int rc = jm_dual_to_ellipsoid(Q, &e);
    if (rc) return rc;
    memcpy(th, e.center, 3 * sizeof(double));
    jm_rotation_log(e.R, th + 3);
    for (int i = 0; i < 3; i++) th[6 + i] = log(e.axes[i]);
    return JM_OK;
}

typedef struct {
    const double *P, *pts;
    int n;
} view_t;

/* Sampson distances of a view's samples to the conic predicted by th. */
static int residuals(const view_t *v, const double th[9], double *r)
{
    double Q[16], Cs[9], C[9];
    jm_refine_params_to_dual(th, Q);
    jm_quadric_project(v->P, Q, Cs);
    if (!(Cs[8] < 0) || jm_dual_normalize(Cs) || jm_mat3_inverse(Cs, C)) return 0;
    double f = 0;
    for (int i = 0; i < 9; i++) f += C[i] * C[i];
    f = sqrt(f);
    for (int i = 0; i < 9; i++) C[i] /= f;
    for (int k = 0; k < v->n; k++) {
        r[k] = jm_conic_sampson(C, v->pts[2 * k], v->pts[2 * k + 1]);
        if (!isfinite(r[k])) return 0;
    }
    return 1;
}

static int cost(void *user, const double *th, double *res, double *jac)
{
    const view_t *v = user;
    if (!residuals(v, th, res)) return 0;
    if (!jac) return 1;
    double tp[9], *rp = malloc(sizeof(double) * 2 * (size_t)v->n), *rm;
    if (!rp) return 0;
    rm = rp + v->n;
    for (int j = 0; j < 9; j++) {
        double h = 1e-6 * fmax(1, fabs(th[j]));
        memcpy(tp, th, sizeof tp);
        tp[j] = th[j] + h;
        int ok = residuals(v, tp, rp);
        tp[j] = th[j] - h;
        ok = ok && residuals(v, tp, rm);
        if (!ok) { free(rp); return 0; }
        for (int k = 0; k < v->n; k++) jac[9 * k + j] = (rp[k] - rm[k]) / (2 * h);
    }
    free(rp);
    return 1;
}

int jm_refine_quadric(const double *const *Pm, const double *const *samples, const int *ns, int n, const double Q0[16],
                      const jm_refine_opts *o, double Q[16], jm_lsq_summary *s)
{
    double th[9];
    jm_lsq_summary tmp;
    if (!s) s = &tmp;
    memset(s, 0, sizeof *s);
    int rc = jm_refine_dual_to_params(Q0, th);
    if (rc) return rc;
    view_t *v = calloc((size_t)(n ? n : 1), sizeof *v);
    jm_lsq *p = jm_lsq_create(th, 9);
    if (!v || !p) {
        free(v);
        jm_lsq_destroy(p);
        return jm_nomem("refine");
    }
    int blocks = 0;
    for (int i = 0; i < n && !rc; i++) {
        if (ns[i] < 1) continue;
        v[i] = (view_t){Pm[i], samples[i], ns[i]};
        rc = jm_lsq_add(p, cost, &v[i], ns[i], o->loss, o->loss_scale);
        blocks++;
    }
    if (!rc && blocks < 3) rc = jm_fail(JM_ERR_GEOMETRY, "refine: %d views with samples, need 3", blocks);
    if (!rc) {
        jm_lsq_opts lo;
        jm_lsq_opts_init(&lo);
        lo.max_iterations = o->max_iterations;
        rc = jm_lsq_solve(p, &lo, s);
    }
    if (!rc) {
        /* a light seen edge-on (a tube) drives one semi-axis towards 0: keep it at 1/1000 of the
         * largest, so Q* stays a (thin) ellipsoid in double precision instead of a degenerate disc */
        double top = fmax(th[6], fmax(th[7], th[8]));
        for (int i = 6; i < 9; i++) th[i] = fmax(th[i], top - log(1000.0));
        jm_refine_params_to_dual(th, Q);
    }
    jm_lsq_destroy(p);
    free(v);
    return rc;
}
