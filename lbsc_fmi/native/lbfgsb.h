/*
 * lbfgsb.h -- L-BFGS-B (version 3.0) in plain C, without BLAS, LAPACK or Python.
 *
 * The optimizer in lbfgsb.c is SciPy's C translation of L-BFGS-B
 * (scipy/optimize/__lbfgsb.c, SciPy v1.17.1; BSD-3 licence, see lbfgsb.c),
 * with the BLAS/LAPACK calls replaced by plain loops in a fixed order so that
 * the results depend only on the source: the same bits on every CPU, provided
 * lbfgsb.c is compiled with -ffp-contract=off and without -ffast-math on a
 * target with IEEE binary64 arithmetic and FLT_EVAL_METHOD == 0 (x86-64 with
 * SSE2, AArch64).  It needs only <math.h> (sqrt, fabs, fmax, fmin), no global
 * state, and is re-entrant: any number of optimizations may run at once.
 *
 * lbsc_lbfgsb_minimize() is a C port of the driver loop of
 * scipy.optimize.minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=...,
 * options=..., callback=...) (scipy/optimize/_lbfgsb_py.py::_minimize_lbfgsb,
 * same tag), including the function-value cache of SciPy's ScalarFunction.
 */
#ifndef LBSC_LBFGSB_H
#define LBSC_LBFGSB_H

#ifdef __cplusplus
extern "C" {
#endif

/* Objective: returns f(x) and writes the gradient (n doubles) to g.  x must not be
 * modified (it is the optimizer's private copy of the point, like the np.copy(x)
 * SciPy passes to fun). */
typedef double (*lbsc_fg_fn)(const double *x, double *g, void *ctx);

/* Called once per iteration, when L-BFGS-B has accepted a new iterate (task NEW_X),
 * before the maxiter/maxfun checks -- where SciPy calls `callback`.  Returning nonzero
 * stops the run at this iterate, like a callback raising StopIteration.  The new
 * iterate is the point of the most recent fg call (the line search accepts its last
 * trial point), so a ctx that records what fg saw knows x, f and g here. */
typedef int (*lbsc_stop_fn)(void *ctx);

typedef struct {
    int maxcor;    /* m, number of stored corrections (SciPy's maxcor)     default 10 */
    double ftol;   /* factr = ftol / DBL_EPSILON                  default 2.2204460492503131e-09 */
    double gtol;   /* pgtol, projected-gradient tolerance                   default 1e-5 */
    int maxiter;   /* iterations (NEW_X events)                            default 15000 */
    int maxfun;    /* function evaluations, checked as in SciPy (nfev > maxfun at an
                      iteration's end, so it can be exceeded)               default 15000 */
    int maxls;     /* line-search steps per iteration                         default 20 */
} lbsc_lbfgsb_options;

/* SciPy's defaults (scipy.optimize._lbfgsb_py._minimize_lbfgsb). */
#define LBSC_LBFGSB_DEFAULT_OPTIONS { 10, 2.2204460492503131e-09, 1e-5, 15000, 15000, 20 }

/* status values: those of scipy.optimize.minimize(method="L-BFGS-B") */
#define LBSC_LBFGSB_CONVERGED    0   /* CONVERGENCE: projected gradient <= gtol, or relative
                                        reduction of f <= ftol                          */
#define LBSC_LBFGSB_LIMIT        1   /* not converged, and nit >= maxiter or nfev > maxfun */
#define LBSC_LBFGSB_ABNORMAL     2   /* ABNORMAL termination in the line search         */
#define LBSC_LBFGSB_STOPPED     99   /* stop() returned nonzero.  minimize() reports 99
                                        whenever the callback raised StopIteration, even
                                        if maxiter was reached at the same iteration
                                        (_minimize_lbfgsb alone would say 1, else 2)    */
#define LBSC_LBFGSB_BAD_INPUT   -1   /* invalid arguments or out of memory; nothing ran */

typedef struct {
    double f;      /* SciPy's res.fun (see below)                                   */
    int nit;       /* SciPy's res.nit: number of NEW_X iterations                   */
    int nfev;      /* SciPy's res.nfev: fg calls, including the one at x0           */
    int status;    /* as returned                                                    */
} lbsc_lbfgsb_result;

/*
 * Minimize f over the box lower <= x <= upper, exactly as SciPy's L-BFGS-B driver does:
 *
 *   x       in: x0 (n doubles); out: SciPy's res.x.
 *   lower, upper: n doubles each or NULL (= all unbounded); -INFINITY / +INFINITY and
 *           NaN entries are "no bound" (as minimize() maps them; then SciPy's nbd
 *           mapping).  x0 is first clipped into the box (np.clip semantics).
 *   fg      objective, required.  stop: optional (NULL: never stop).  ctx: passed to both.
 *   opt     NULL for LBSC_LBFGSB_DEFAULT_OPTIONS.
 *   res     optional (NULL: only the return value).
 *
 * Returns the status (also res->status).  Work memory ((2m + 10)n + 11m^2 + 8m + 29
 * doubles and 4n + 52 ints, m = maxcor) is calloc'ed and freed inside the call.
 *
 * What is returned in x / res->f, as SciPy's res.x / res.fun:
 *   - converged (0): the final iterate and f there;
 *   - stopped by maxiter, maxfun (1) or stop() (99): the iterate just accepted (the
 *     NEW_X point at which the check fired; the stop() call sees the same point) and f
 *     there -- no further evaluation is made;
 *   - abnormal line-search end (2, or 1 if a limit was exceeded by then): L-BFGS-B
 *     restores x to the last accepted iterate, but f is the value at the LAST TRIAL
 *     POINT evaluated (SciPy's wrapper passes f to setulb by value, so setulb's
 *     "f = fold" is lost), so in general res->f != f(x) here.
 * nfev counts real fg calls: as in SciPy's ScalarFunction, a request for f and g at a
 * point equal (==, element-wise) to the previous one reuses the previous values.
 *
 * Bad input (returns -1, x untouched, fg never called): n <= 0, x or fg NULL,
 * maxcor <= 0, maxls <= 0, ftol < 0, lower > upper, lower = +inf or upper = -inf, work
 * arrays too large, or out of memory.  (SciPy raises for maxls <= 0 and for the bound
 * errors; for maxcor <= 0 or ftol < 0 it evaluates f(x0) once and returns status 2 with
 * fun = 0.0 -- not replicated.)
 */
int lbsc_lbfgsb_minimize(int n, double *x, const double *lower, const double *upper,
                         lbsc_fg_fn fg, lbsc_stop_fn stop, void *ctx,
                         const lbsc_lbfgsb_options *opt, lbsc_lbfgsb_result *res);

#ifdef __cplusplus
}
#endif

#endif /* LBSC_LBFGSB_H */
