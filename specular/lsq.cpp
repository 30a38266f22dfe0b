// The Ceres wrapper: the only file that includes Ceres.
#include "lsq.h"

extern "C" {
#include "../core/status.h"
}

#include <ceres/ceres.h>

#include <cstdio>
#include <cstring>
#include <vector>

namespace {
class CCost : public ceres::CostFunction {
  public:
    CCost(jm_lsq_cost fn, void *user, int nres, int np) : fn_(fn), user_(user)
    {
        set_num_residuals(nres);
        mutable_parameter_block_sizes()->push_back(np);
    }
    bool Evaluate(double const *const *params, double *res, double **jac) const override
    {
        return fn_(user_, params[0], res, jac ? jac[0] : nullptr) != 0;
    }

  private:
    jm_lsq_cost fn_;
    void *user_;
};
} // namespace

struct jm_lsq {
    ceres::Problem problem;
    double *params;
    int np;
};

extern "C" {

void jm_lsq_opts_init(jm_lsq_opts *o)
{
    o->max_iterations = 100;
    o->function_tolerance = 1e-10;
    o->gradient_tolerance = 1e-12;
    o->parameter_tolerance = 1e-10;
    o->threads = 1;
    o->dense_qr = 1;
}

jm_lsq *jm_lsq_create(double *params, int nparams)
{
    try {
        jm_lsq *p = new jm_lsq();
        p->params = params;
        p->np = nparams;
        return p;
    } catch (...) {
        jm_nomem("lsq");
        return nullptr;
    }
}

int jm_lsq_add(jm_lsq *p, jm_lsq_cost fn, void *user, int nres, int loss, double loss_scale)
{
    try {
        ceres::LossFunction *lf = nullptr;
        if (loss == JM_LOSS_HUBER) lf = new ceres::HuberLoss(loss_scale);
        else if (loss == JM_LOSS_CAUCHY) lf = new ceres::CauchyLoss(loss_scale);
        p->problem.AddResidualBlock(new CCost(fn, user, nres, p->np), lf, p->params);
        return JM_OK;
    } catch (...) {
        return jm_fail(JM_ERR_INTERNAL, "lsq: cannot add a residual block");
    }
}

int jm_lsq_solve(jm_lsq *p, const jm_lsq_opts *o, jm_lsq_summary *s)
{
    std::memset(s, 0, sizeof *s);
    try {
        ceres::Solver::Options opt;
        opt.max_num_iterations = o->max_iterations;
        opt.function_tolerance = o->function_tolerance;
        opt.gradient_tolerance = o->gradient_tolerance;
        opt.parameter_tolerance = o->parameter_tolerance;
        opt.num_threads = o->threads;
        opt.linear_solver_type = o->dense_qr ? ceres::DENSE_QR : ceres::DENSE_NORMAL_CHOLESKY;
        opt.logging_type = ceres::SILENT;
        opt.minimizer_progress_to_stdout = false;
        /* Ceres logs some terminations through glog whatever logging_type says ("Terminating:
         * Residual and Jacobian evaluation failed", after "Logging before InitGoogleLogging()"):
         * the caller reports the outcome from the summary instead */
        FLAGS_minloglevel = google::GLOG_FATAL;
        ceres::Solver::Summary sum;
        ceres::Solve(opt, &p->problem, &sum);
        s->initial_cost = sum.initial_cost;
        s->final_cost = sum.final_cost;
        s->iterations = (int)sum.iterations.size();
        s->seconds = sum.total_time_in_seconds;
        s->usable = sum.IsSolutionUsable();
        std::snprintf(s->termination, sizeof s->termination, "%s", ceres::TerminationTypeToString(sum.termination_type));
        std::snprintf(s->brief, sizeof s->brief, "%s", sum.BriefReport().c_str());
        if (!s->usable) return jm_fail(JM_ERR_GEOMETRY, "lsq: %s", s->brief);
        return JM_OK;
    } catch (...) {
        return jm_fail(JM_ERR_INTERNAL, "lsq: Ceres threw an exception");
    }
}

void jm_lsq_destroy(jm_lsq *p) { delete p; }

} // extern "C"
