/*
 * gp_window.h -- the sliding-window GP's per-step state and arithmetic in plain C99 (no Python).
 *
 * The state of lbsc_fmi.control.gp.SlidingWindowGP (circular buffer in slot order, the Gram
 * matrix K/s2 + (noise/s2) I kept one row and column per observation, its Cholesky factor
 * recomputed on every update, beta = L^-1 (y - ybar)) and the same operations in the same
 * order. lbsc_fmi/control/gp/_cwindow.c wraps it as the Python type Window; a native
 * controller links it directly (with gp_refit.c, lbfgsb.c and detmath.c).
 *
 * Reproducible on every CPU: no BLAS or LAPACK, fixed summation orders, exp and log from
 * detmath.c, compiled with -ffp-contract=off (and without -ffast-math). A failed
 * factorization is retried with the reference's jitter sequence (kernel.py: 1e-12 .. 1e-4 times
 * the largest diagonal entry). Not thread-safe per window (a window is one channel's state);
 * distinct windows are independent.
 *
 * Results: lbsc_window_update and lbsc_window_update_predict return window_codes.h's
 * LBSC_GP_UPDATES values (ACCEPTED, REJECTED, REFIT_DUE: LBSC_WINDOW_ACCEPTED ... below),
 * lbsc_window_observe its LBSC_GP_REFIT_FLAGS bits; every function returns a negative
 * LBSC_WINDOW_E* code on error (lbsc_window_strerror: the message, lbsc_window_error_kind:
 * which exception the Python wrapper raises). Every function returning an int returns
 * LBSC_WINDOW_EUNINIT for a window that lbsc_window_init never set up (mem NULL, as a zeroed
 * struct has).
 */
#ifndef LBSC_GP_WINDOW_H
#define LBSC_GP_WINDOW_H

#include "gp_refit.h"
#include "window_codes.h" /* lbsc_fmi/control/gp/: on the include path */

#ifdef __cplusplus
extern "C" {
#endif

/* window_codes.h's lists as constants: LBSC_WINDOW_ACCEPTED ..., LBSC_WINDOW_REFIT_FIRST_FULL ...
 */
enum {
#define X(name, value, description) LBSC_WINDOW_##name = value,
    LBSC_GP_UPDATES(X)
#undef X
};
enum {
#define X(name, value, description) LBSC_WINDOW_REFIT_##name = value,
    LBSC_GP_REFIT_FLAGS(X)
#undef X
};

/* What kind of error a code is (the Python wrapper's exception type). */
enum {
    LBSC_WINDOW_KIND_NONE = 0,    /* not an error (>= 0) */
    LBSC_WINDOW_KIND_CONFIG = 1,  /* bad arguments: lbsc_fmi.errors.ConfigError */
    LBSC_WINDOW_KIND_SOLVER = 2,  /* numerical failure: lbsc_fmi.errors.SolverError */
    LBSC_WINDOW_KIND_MEMORY = 3,  /* out of memory: MemoryError */
    LBSC_WINDOW_KIND_RUNTIME = 4, /* never initialized: RuntimeError */
};

/* The error codes: X(NAME, value, KIND, "message"); the messages are the Python exceptions'. */
#define LBSC_WINDOW_ERRORS(X)                                                                   \
    X(EBADARG, -1, CONFIG, "n_features and window must be >= 1, refit_every >= 0")              \
    X(ENOMEM, -2, MEMORY, "out of memory")                                                      \
    X(EUNINIT, -3, RUNTIME, "Window.__init__ was not called")                                   \
    X(EHYPER, -4, CONFIG, "signal_variance and noise_variance must be > 0 and finite")          \
    X(ELENGTH, -5, CONFIG, "length_scales must be > 0 and finite")                              \
    X(EBOUNDS, -6, CONFIG, "refit: bounds must satisfy 0 < low <= high < inf, max_iter >= 1")   \
    X(ELOAD, -7, CONFIG, "load: more rows than the window holds")                               \
    X(ENOTPD, -8, SOLVER,                                                                       \
      "Gram matrix is not positive definite even with diagonal jitter 0.0001 x its largest "    \
      "diagonal entry")                                                                         \
    X(ENOFACTOR, -9, SOLVER, "the window has no valid Cholesky factor")

enum {
#define X(name, value, kind, message) LBSC_WINDOW_##name = value,
    LBSC_WINDOW_ERRORS(X)
#undef X
};

/* One channel's window. Read the fields freely; change them only through the functions
 * (since_refit excepted: the Python API lets it be set). */
typedef struct lbsc_window {
    int d, w;                          /* features, window size */
    int n_obs, head, factored;         /* observations held, next slot, 1: U and beta current */
    long long n_seen, n_rejected, n_jittered, since_refit;
    long long refit_every, refit_min_points; /* the schedule (0: never) */
    double s2, noise, c, prior_std, ybar, jitter; /* c = 1 + noise/s2, prior_std = sqrt(s2) */
    double *ls, *inv_ls, *xs;          /* d each (xs: the caller's scratch for one input) */
    double *X, *Z;                     /* w x d: inputs, inputs * inv_ls */
    double *y, *beta, *kv, *inv_diag;  /* w each */
    double *K, *U;                     /* w x w, row-major; U = L^T upper (slot order, stride w) */
    double *mem;                       /* the one allocation (NULL: not initialized) */
} lbsc_window;

/* An empty window of d features and w slots, s2 = 1, length scales 1, noise 0 (set the
 * hyper-parameters before use). s's previous contents are ignored (not freed: free them
 * first). 0, LBSC_WINDOW_EBADARG (d < 1, w < 1 or refit_every < 0) or LBSC_WINDOW_ENOMEM;
 * on an error s is untouched. */
int lbsc_window_init(lbsc_window *s, int d, int w, long long refit_every,
                     long long refit_min_points);

/* Frees the buffers; s is then uninitialized (mem NULL). NULL or uninitialized: nothing. */
void lbsc_window_free(lbsc_window *s);

/* Empties the window and zeroes the counters; the hyper-parameters stay. */
void lbsc_window_reset(lbsc_window *s);

/* New hyper-parameters (ls: d length scales): the Gram matrix recomputed and, if the window
 * holds observations, refactorized. LBSC_WINDOW_EHYPER (s2 or noise not > 0 and finite;
 * nothing changed), LBSC_WINDOW_ELENGTH (a length scale not > 0 and finite; the ones before
 * it are already stored, as in the Python API), LBSC_WINDOW_ENOTPD. */
int lbsc_window_set_hyperparameters(lbsc_window *s, double s2, const double *ls, double noise);

/* Refactorizes the window (nothing when empty): 0 or LBSC_WINDOW_ENOTPD. */
int lbsc_window_factorize(lbsc_window *s);

/* Adds (x, y) (x: d values), dropping the oldest when full: LBSC_WINDOW_ACCEPTED
 * (factorized), LBSC_WINDOW_REJECTED (x or y not finite: skipped and counted),
 * LBSC_WINDOW_REFIT_DUE (added, the refit schedule is due: not factorized; refit next), or
 * LBSC_WINDOW_ENOTPD. */
int lbsc_window_update(lbsc_window *s, const double *x, double y);

/* Posterior mean and latent standard deviation at x (the prior when empty; NaN for a
 * non-finite x on an empty window). 0 or LBSC_WINDOW_ENOFACTOR. */
int lbsc_window_predict(lbsc_window *s, const double *x, double *mean, double *std);

/* lbsc_window_update then lbsc_window_predict at x (the kernel row is the Gram row just
 * written): the update's result (mean and std not written on LBSC_WINDOW_REFIT_DUE) or a
 * negative code. */
int lbsc_window_update_predict(lbsc_window *s, const double *x, double y, double *mean,
                               double *std);

/* ChannelLearners' per-channel step: update_predict, *sigma = sqrt(latent^2 + noise), and the
 * LBSC_WINDOW_REFIT_* bits of why a refit is wanted (0: none): FIRST_FULL (n_seen == w),
 * SURPRISE (surprise nonzero, |y - mu| > band sigma and n_obs >= 3), SCHEDULE_DUE (alone;
 * mu and sigma not written). Negative: an error code. */
int lbsc_window_observe(lbsc_window *s, const double *x, double y, double band, int surprise,
                        double *mu, double *sigma);

/* Posterior means and latent standard deviations at the q rows of Q (q x d, row major), as
 * SlidingWindowGP.predict_batch (std = sqrt(max(var, 0)); empty window: the prior, NaN for a
 * row with a non-finite entry). 0 or LBSC_WINDOW_ENOFACTOR. */
int lbsc_window_predict_batch(lbsc_window *s, const double *Q, long q, double *means,
                              double *stds);

/* An empty window filled with the n rows of X (n x d) and y, as SlidingWindowGP.fit does
 * after filtering; n_seen = since_refit = n. Not factorized (set the hyper-parameters or
 * refit next). 0 or LBSC_WINDOW_ELOAD (n < 0 or n > w). */
int lbsc_window_load(lbsc_window *s, const double *X, const double *y, int n,
                     long long n_rejected);

/* The reference's refit (WindowParams._optimized_theta, then set_hyperparameters): bounds =
 * (s2 low, s2 high, length-scale low, high, noise low, high), each 0 < low <= high < inf, and
 * limits' counts >= 1 (else LBSC_WINDOW_EBOUNDS); limits->time_limit <= 0: none. With n_obs >= 2,
 * lbsc_gp_refit from the log of the current values; when it improves, the new values are set
 * and the Gram matrix recomputed. Then since_refit = 0 and the window is factorized. A window
 * of fewer than 2 points is only factorized (info all zero). Returns info->improved (1 or 0),
 * or LBSC_WINDOW_ENOMEM (nothing changed), LBSC_WINDOW_ENOTPD. info may be NULL. */
int lbsc_window_refit(lbsc_window *s, const double bounds[6], const lbsc_refit_limits *limits,
                      lbsc_refit_info *info);

/* The message of an error code (the Python exception's); "" for a code >= 0, "unknown error"
 * for another. */
const char *lbsc_window_strerror(int code);

/* LBSC_WINDOW_KIND_* of a code (NONE for >= 0, CONFIG for an unknown negative one). */
int lbsc_window_error_kind(int code);

#ifdef __cplusplus
}
#endif

#endif /* LBSC_GP_WINDOW_H */
