/*
 * gp_refit.h -- the sliding-window GP's hyper-parameter refit in plain C (no Python, no BLAS).
 *
 * The same model and the same optimizer as the reference core (lbsc_fmi/control/gp/kernel.py
 * and fit.py): the log marginal likelihood of the centred window targets under
 * theta = log([s2, l_1..l_d, noise]) (kernel s2 * exp(-1/2 sum_k (x_k - x'_k)^2 / l_k^2), values
 * below 1e-100 flushed to 0, plus noise on the diagonal) and its analytic gradient, maximized by
 * L-BFGS-B (lbfgsb.c: SciPy's own algorithm) in log-space within the bounds, warm-started at the
 * current values, at most max_iter iterations. Every reduction runs in a fixed order and the
 * elementary functions are detmath's, so the result is the same on every CPU.
 */
#ifndef LBSC_GP_REFIT_H
#define LBSC_GP_REFIT_H

#ifdef __cplusplus
extern "C" {
#endif

/* What a refit did. */
typedef struct {
    double lml_start;  /* log marginal likelihood at the (clipped) start */
    double lml_end;    /* at the returned theta (the start's when not improved) */
    int nit, nfev;     /* L-BFGS-B iterations and objective evaluations */
    int status;        /* lbfgsb.h's LBSC_LBFGSB_* status */
    int improved;      /* 1: theta was replaced */
} lbsc_refit_info;

/* fit.py RefitLimits: how far one refit may go (SciPy's maxiter, maxfun, maxls), and a
 * wall-clock limit in seconds (<= 0: none). */
typedef struct {
    int max_iter, max_evaluations, max_line_search;
    double time_limit;
} lbsc_refit_limits;

/*
 * The log marginal likelihood of the centred targets yc (n) at the inputs X (n x d, row
 * major) under theta (d + 2); with grad (d + 2 doubles, or NULL) its gradient in theta.
 * -INFINITY (grad zero) when the Gram matrix is not positive definite. work: NULL, or
 * lbsc_gp_work_size(n, d) doubles.
 */
double lbsc_gp_lml(int n, int d, const double *X, const double *yc, const double *theta,
                   double *grad, double *work);

/* The doubles lbsc_gp_lml's work area needs for a window of n points of d features. */
long lbsc_gp_work_size(int n, int d);

/*
 * One refit on the window (X: n x d row major, y: n raw targets, centred here by their
 * mean): theta (d + 2, in/out) is clipped into [lower, upper] and L-BFGS-B maximizes the log
 * marginal likelihood from there, within limits: max_iter iterations, max_evaluations
 * objective evaluations (checked when an iteration ends) and max_line_search steps per line
 * search (SciPy's maxiter, maxfun, maxls); time_limit > 0: stopped at its best iterate once
 * that many seconds have passed since the call began, as a deadline callback would. theta is replaced (clipped into the bounds) only when the optimizer's point
 * is finite and improves on the start, as the reference's maximize_lml decides. Returns 1 if
 * replaced, 0 if not, -1 on bad input or no memory. info may be NULL.
 */
int lbsc_gp_refit(int n, int d, const double *X, const double *y, double *theta,
                  const double *lower, const double *upper, const lbsc_refit_limits *limits,
                  lbsc_refit_info *info);

#ifdef __cplusplus
}
#endif

#endif /* LBSC_GP_REFIT_H */
