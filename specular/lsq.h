/* Non-linear least squares over one parameter block, solved by Ceres. The only C++ file that
 * includes Ceres is specular/lsq.cpp; cost functions stay in C. */
#ifndef JM_LSQ_H
#define JM_LSQ_H

#ifdef __cplusplus
extern "C" {
#endif

enum { JM_LOSS_NONE = 0, JM_LOSS_HUBER = 1, JM_LOSS_CAUCHY = 2 };

/* Residuals of one block at `params`; jacobian (NULL when not wanted) is row-major
 * nres x nparams. Returns 1 on success, 0 if the point cannot be evaluated. */
typedef int (*jm_lsq_cost)(void *user, const double *params, double *residuals, double *jacobian);

typedef struct {
    int max_iterations;       /* default 100 */
    double function_tolerance, gradient_tolerance, parameter_tolerance; /* 1e-10, 1e-12, 1e-10 */
    int threads;              /* default 1 (deterministic) */
    int dense_qr;             /* 1: DENSE_QR (default), 0: DENSE_NORMAL_CHOLESKY */
} jm_lsq_opts;

typedef struct {
    double initial_cost, final_cost, seconds;
    int iterations, usable;
    char termination[32];
    char brief[512];
} jm_lsq_summary;

void jm_lsq_opts_init(jm_lsq_opts *o);

typedef struct jm_lsq jm_lsq;

/* A problem over params[0..nparams) (the array stays owned by the caller and is updated in place). */
jm_lsq *jm_lsq_create(double *params, int nparams);
/* Adds a residual block; user stays owned by the caller and must outlive the solve. */
int jm_lsq_add(jm_lsq *p, jm_lsq_cost fn, void *user, int nres, int loss, double loss_scale);
/* Solves silently. 0 when Ceres reports a usable solution, else JM_ERR_GEOMETRY with the reason. */
int jm_lsq_solve(jm_lsq *p, const jm_lsq_opts *o, jm_lsq_summary *s);
void jm_lsq_destroy(jm_lsq *p);

#ifdef __cplusplus
}
#endif
#endif
