/* gp_window.c -- the sliding-window GP's per-step state and arithmetic in plain C99 (see
 * gp_window.h). Moved out of lbsc_fmi/control/gp/_cwindow.c unchanged (the same operations in
 * the same order), so the Python type and a native controller compute the same bits.
 *
 * The Cholesky factorization and the triangular solves are written out with fixed summation
 * orders (no BLAS or LAPACK, whose kernels OpenBLAS picks per CPU), exp and log are detmath's
 * (glibc picks FMA or non-FMA variants per CPU); compile with -ffp-contract=off.
 */
#include "gp_window.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "detmath.h"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunknown-pragmas"
#pragma STDC FP_CONTRACT OFF
#pragma GCC diagnostic pop

/* Kernel values below this are flushed to 0 (kernel._TINY: keeps products out of the slow
 * subnormal range). */
#define TINY 1e-100
static const double JITTERS[] = {1e-12, 1e-10, 1e-8, 1e-6, 1e-4};
#define N_JITTERS 5

typedef lbsc_window Window;

/* ------------------------------------------------------------------ arithmetic */

static inline double dot(const double *a, const double *b, int n) {
    double s0 = 0.0, s1 = 0.0;
    int i = 0;
    for (; i + 1 < n; i += 2) {
        s0 += a[i] * b[i];
        s1 += a[i + 1] * b[i + 1];
    }
    if (i < n) s0 += a[i] * b[i];
    return s0 + s1;
}

/* exp(-|z_i - zs|^2) for the first n slots, flushed below TINY (NaN stays NaN). */
static void kernel_row(const Window *s, const double *zs, int n, double *out) {
    const int d = s->d;
    for (int i = 0; i < n; i++) {
        const double *zi = s->Z + (size_t)i * d;
        double r = 0.0;
        for (int k = 0; k < d; k++) {
            double t = zi[k] - zs[k];
            r += t * t;
        }
        double e = lbsc_exp(-r);
        out[i] = e < TINY ? 0.0 : e;
    }
}

/* Cholesky factor of K[:n,:n] + add*I as U = L^T, row-major (U[j][i] = L[i][j], j <= i):
 * right-looking, each step a contiguous update of the rows below (a fixed order: the same bits
 * on every CPU). 0, or the failing pivot (1-based, as dpotrf's info). Measured at n = 30: about
 * 2 us, against 1.6 us for OpenBLAS's dpotrf (whose kernels, and so whose bits, vary by CPU). */
static int cholesky(Window *s, int n, double add) {
    const int w = s->w;
    double *U = s->U;
    for (int i = 0; i < n; i++) {
        memcpy(U + (size_t)i * w, s->K + (size_t)i * w, (size_t)n * sizeof(double));
        U[(size_t)i * w + i] += add;
    }
    for (int j = 0; j < n; j++) {
        double *Uj = U + (size_t)j * w;
        const double p = Uj[j];
        if (!(p > 0.0)) return j + 1;
        const double r = sqrt(p), inv = 1.0 / r;
        Uj[j] = r;
        for (int m = j + 1; m < n; m++) Uj[m] *= inv;
        for (int i = j + 1; i < n; i++) {
            double *Ui = U + (size_t)i * w;
            const double a = Uj[i];
            for (int m = i; m < n; m++) Ui[m] -= a * Uj[m];
        }
    }
    for (int i = 0; i < n; i++) s->inv_diag[i] = 1.0 / U[(size_t)i * w + i];
    return 0;
}

/* v = L^-1 v in place (forward substitution, column-oriented on U = L^T). */
static void lsolve(const Window *s, int n, double *restrict v) {
    const double *restrict U = s->U;
    for (int j = 0; j < n; j++) {
        const double *Uj = U + (size_t)j * s->w;
        const double vj = v[j] * s->inv_diag[j];
        v[j] = vj;
        for (int m = j + 1; m < n; m++) v[m] -= vj * Uj[m];
    }
}

/* ybar, the (jittered if need be) factor and beta; 0 or LBSC_WINDOW_ENOTPD. */
static int factorize(Window *s) {
    const int n = s->n_obs;
    double sum = 0.0;
    for (int i = 0; i < s->w; i++) sum += s->y[i]; /* empty slots hold 0 */
    s->ybar = sum / n;
    s->factored = 0;
    if (cholesky(s, n, 0.0)) {
        double scale = 0.0;
        for (int i = 0; i < n; i++) {
            double a = fabs(s->K[(size_t)i * s->w + i]);
            if (a > scale) scale = a;
        }
        if (scale < 1e-300) scale = 1e-300;
        int k = 0;
        for (; k < N_JITTERS; k++)
            if (!cholesky(s, n, JITTERS[k] * scale)) break;
        if (k == N_JITTERS) return LBSC_WINDOW_ENOTPD; /* its message names JITTERS[last] */
        s->jitter = JITTERS[k];
        s->n_jittered++;
    } else {
        s->jitter = 0.0;
    }
    for (int i = 0; i < n; i++) s->beta[i] = s->y[i] - s->ybar;
    lsolve(s, n, s->beta);
    s->factored = 1;
    return 0;
}

/* mean and latent std from the kernel vector kv (first n entries); overwrites kv. */
static void posterior(Window *s, double *mean, double *std) {
    const int n = s->n_obs;
    lsolve(s, n, s->kv);
    double var = 1.0 - dot(s->kv, s->kv, n);
    *mean = s->ybar + dot(s->kv, s->beta, n);
    *std = var > 0.0 ? s->prior_std * sqrt(var) : (var <= 0.0 ? 0.0 : NAN);
}

static void set_gram(Window *s) {
    const int n = s->n_obs, w = s->w, d = s->d;
    for (int i = 0; i < w; i++)
        for (int k = 0; k < d; k++) s->Z[(size_t)i * d + k] = s->X[(size_t)i * d + k] * s->inv_ls[k];
    for (int i = 0; i < n; i++) {
        double *Ki = s->K + (size_t)i * w;
        kernel_row(s, s->Z + (size_t)i * d, i, Ki);
        for (int j = 0; j < i; j++) s->K[(size_t)j * w + i] = Ki[j];
        Ki[i] = s->c;
    }
}

static int finite_sum(const double *x, int d) {
    double r = 0.0;
    for (int k = 0; k < d; k++) r += x[k];
    return isfinite(r);
}

/* ------------------------------------------------------------------ per-step operations */

/* The observation (x, y): write it into the window, then factorize unless the refit schedule
 * is due (the caller refits, which factorizes). */
static int update_core(Window *s, const double *x, double yv) {
    const int d = s->d, w = s->w, j = s->head;
    if (!(isfinite(yv) && finite_sum(x, d))) {
        s->n_rejected++;
        return LBSC_WINDOW_REJECTED;
    }
    double *xj = s->X + (size_t)j * d, *zj = s->Z + (size_t)j * d;
    for (int k = 0; k < d; k++) {
        xj[k] = x[k];
        zj[k] = x[k] * s->inv_ls[k];
    }
    int n = s->n_obs < w ? s->n_obs + 1 : w;
    double *Kj = s->K + (size_t)j * w;
    kernel_row(s, zj, n, Kj);
    for (int i = 0; i < n; i++) s->K[(size_t)i * w + j] = Kj[i];
    Kj[j] = s->c;
    s->y[j] = yv;
    s->n_obs = n;
    s->head = j + 1 < w ? j + 1 : 0;
    s->n_seen++;
    s->since_refit++;
    if (s->refit_every > 0 && s->since_refit >= s->refit_every && n >= s->refit_min_points)
        return LBSC_WINDOW_REFIT_DUE;
    int r = factorize(s);
    return r ? r : LBSC_WINDOW_ACCEPTED;
}

/* predict at x; LBSC_WINDOW_ENOFACTOR if there is no valid factor. */
static int predict_core(Window *s, const double *x, double *mean, double *std) {
    const int d = s->d, n = s->n_obs;
    if (n == 0) {
        double r = 0.0;
        for (int k = 0; k < d; k++) r += x[k] * x[k];
        if (isfinite(r)) {
            *mean = 0.0;
            *std = s->prior_std;
        } else {
            *mean = *std = NAN;
        }
        return 0;
    }
    if (!s->factored) return LBSC_WINDOW_ENOFACTOR;
    double zs[d];
    for (int k = 0; k < d; k++) zs[k] = x[k] * s->inv_ls[k];
    kernel_row(s, zs, n, s->kv);
    posterior(s, mean, std);
    return 0;
}

/* update then predict at the same x; the kernel row is the Gram row just written. */
static int update_predict_core(Window *s, const double *x, double yv, double *mean,
                               double *std) {
    int r = update_core(s, x, yv);
    if (r == LBSC_WINDOW_REJECTED) {
        int e = predict_core(s, x, mean, std);
        return e ? e : LBSC_WINDOW_REJECTED;
    }
    if (r != LBSC_WINDOW_ACCEPTED) return r;
    const int n = s->n_obs, j = s->head ? s->head - 1 : s->w - 1;
    memcpy(s->kv, s->K + (size_t)j * s->w, (size_t)n * sizeof(double));
    s->kv[j] = 1.0; /* the Gram diagonal holds 1 + noise/s2; the kernel itself is 1 at x */
    posterior(s, mean, std);
    return LBSC_WINDOW_ACCEPTED;
}

static void clear_state(Window *s) {
    const size_t w = (size_t)s->w, d = (size_t)s->d;
    memset(s->X, 0, w * d * sizeof(double));
    memset(s->Z, 0, w * d * sizeof(double));
    memset(s->y, 0, w * sizeof(double));
    memset(s->beta, 0, w * sizeof(double));
    memset(s->K, 0, w * w * sizeof(double));
    memset(s->U, 0, w * w * sizeof(double));
    s->n_obs = s->head = s->factored = 0;
    s->n_seen = s->n_rejected = s->n_jittered = s->since_refit = 0;
    s->ybar = s->jitter = 0.0;
}

/* ------------------------------------------------------------------ the API */

int lbsc_window_init(lbsc_window *s, int d, int w, long long refit_every,
                     long long refit_min_points) {
    if (d < 1 || w < 1 || refit_every < 0) return LBSC_WINDOW_EBADARG;
    size_t need = 3 * (size_t)d + 2 * (size_t)w * d + 4 * (size_t)w + 2 * (size_t)w * w;
    double *mem = calloc(need, sizeof(double));
    if (!mem) return LBSC_WINDOW_ENOMEM;
    s->mem = mem;
    s->d = d;
    s->w = w;
    s->refit_every = refit_every;
    s->refit_min_points = refit_min_points;
    double **parts[] = {&s->ls, &s->inv_ls, &s->xs, &s->X, &s->Z, &s->y,
                        &s->beta, &s->kv, &s->inv_diag, &s->K, &s->U};
    size_t sizes[] = {d, d, d, (size_t)w * d, (size_t)w * d, w, w, w, w,
                      (size_t)w * w, (size_t)w * w};
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        *parts[k] = mem;
        mem += sizes[k];
    }
    s->s2 = s->prior_std = s->c = 1.0;
    s->noise = 0.0;
    for (int k = 0; k < d; k++) s->ls[k] = s->inv_ls[k] = 1.0;
    clear_state(s);
    return 0;
}

void lbsc_window_free(lbsc_window *s) {
    if (!s) return;
    free(s->mem);
    s->mem = NULL;
    s->ls = s->inv_ls = s->xs = s->X = s->Z = NULL;
    s->y = s->beta = s->kv = s->inv_diag = s->K = s->U = NULL;
}

void lbsc_window_reset(lbsc_window *s) {
    if (s && s->mem) clear_state(s);
}

int lbsc_window_set_hyperparameters(lbsc_window *s, double s2, const double *ls, double noise) {
    if (!s->mem) return LBSC_WINDOW_EUNINIT;
    if (!(s2 > 0.0 && noise > 0.0 && isfinite(s2) && isfinite(noise))) return LBSC_WINDOW_EHYPER;
    for (int k = 0; k < s->d; k++) {
        if (!(ls[k] > 0.0 && isfinite(ls[k]))) return LBSC_WINDOW_ELENGTH;
        s->ls[k] = ls[k];
        s->inv_ls[k] = 1.0 / (sqrt(2.0) * ls[k]);
    }
    s->s2 = s2;
    s->noise = noise;
    s->c = 1.0 + noise / s2;
    s->prior_std = sqrt(s2);
    set_gram(s);
    return s->n_obs ? factorize(s) : 0;
}

int lbsc_window_factorize(lbsc_window *s) {
    if (!s->mem) return LBSC_WINDOW_EUNINIT;
    return s->n_obs ? factorize(s) : 0;
}

int lbsc_window_update(lbsc_window *s, const double *x, double y) {
    if (!s->mem) return LBSC_WINDOW_EUNINIT;
    return update_core(s, x, y);
}

int lbsc_window_predict(lbsc_window *s, const double *x, double *mean, double *std) {
    if (!s->mem) return LBSC_WINDOW_EUNINIT;
    return predict_core(s, x, mean, std);
}

int lbsc_window_update_predict(lbsc_window *s, const double *x, double y, double *mean,
                               double *std) {
    if (!s->mem) return LBSC_WINDOW_EUNINIT;
    return update_predict_core(s, x, y, mean, std);
}

int lbsc_window_observe(lbsc_window *s, const double *x, double y, double band, int surprise,
                        double *mu, double *sigma) {
    if (!s->mem) return LBSC_WINDOW_EUNINIT;
    double latent;
    int r = update_predict_core(s, x, y, mu, &latent);
    if (r < 0) return r;
    if (r == LBSC_WINDOW_REFIT_DUE) return LBSC_WINDOW_REFIT_SCHEDULE_DUE;
    *sigma = sqrt(latent * latent + s->noise);
    int flags = s->n_seen == s->w ? LBSC_WINDOW_REFIT_FIRST_FULL : 0;
    if (surprise && fabs(y - *mu) > band * *sigma && s->n_obs >= 3)
        flags |= LBSC_WINDOW_REFIT_SURPRISE;
    return flags;
}

int lbsc_window_predict_batch(lbsc_window *s, const double *Q, long q, double *means,
                              double *stds) {
    if (!s->mem) return LBSC_WINDOW_EUNINIT;
    const int d = s->d, n = s->n_obs;
    if (n && !s->factored) return LBSC_WINDOW_ENOFACTOR;
    double zs[d];
    for (long r = 0; r < q; r++) {
        const double *x = Q + r * d;
        if (n == 0) {
            int ok = 1;
            for (int k = 0; k < d; k++) ok &= isfinite(x[k]) != 0;
            means[r] = ok ? 0.0 : NAN;
            stds[r] = ok ? s->prior_std : NAN;
            continue;
        }
        for (int k = 0; k < d; k++) zs[k] = x[k] * s->inv_ls[k];
        kernel_row(s, zs, n, s->kv);
        posterior(s, means + r, stds + r);
    }
    return 0;
}

int lbsc_window_load(lbsc_window *s, const double *X, const double *y, int n,
                     long long n_rejected) {
    if (!s->mem) return LBSC_WINDOW_EUNINIT;
    if (n < 0 || n > s->w) return LBSC_WINDOW_ELOAD;
    clear_state(s);
    if (n) {
        memcpy(s->X, X, (size_t)n * (size_t)s->d * sizeof(double));
        memcpy(s->y, y, (size_t)n * sizeof(double));
    }
    s->n_obs = n;
    s->n_seen = s->since_refit = n;
    s->head = n % s->w;
    s->n_rejected = n_rejected;
    set_gram(s);
    return 0;
}

int lbsc_window_refit(lbsc_window *s, const double bounds[6], const lbsc_refit_limits *limits,
                      lbsc_refit_info *info_out) {
    if (!s->mem) return LBSC_WINDOW_EUNINIT;
    const double *b = bounds;
    for (int k = 0; k < 6; k += 2) {
        if (!(b[k] > 0.0 && b[k] <= b[k + 1] && isfinite(b[k + 1])) || limits->max_iter < 1 ||
            limits->max_evaluations < 1 || limits->max_line_search < 1)
            return LBSC_WINDOW_EBOUNDS;
    }
    const int d = s->d, n = s->n_obs, np = d + 2;
    lbsc_refit_info info = {0.0, 0.0, 0, 0, 0, 0};
    if (n >= 2) {
        double theta[np], lo[np], hi[np];
        theta[0] = lbsc_log(s->s2);
        theta[np - 1] = lbsc_log(s->noise);
        lo[0] = lbsc_log(b[0]);
        hi[0] = lbsc_log(b[1]);
        lo[np - 1] = lbsc_log(b[4]);
        hi[np - 1] = lbsc_log(b[5]);
        for (int k = 0; k < d; k++) {
            theta[1 + k] = lbsc_log(s->ls[k]);
            lo[1 + k] = lbsc_log(b[2]);
            hi[1 + k] = lbsc_log(b[3]);
        }
        int r = lbsc_gp_refit(n, d, s->X, s->y, theta, lo, hi, limits, &info);
        if (r < 0) return LBSC_WINDOW_ENOMEM;
        if (r == 1) {
            s->s2 = lbsc_exp(theta[0]);
            s->noise = lbsc_exp(theta[np - 1]);
            for (int k = 0; k < d; k++) {
                s->ls[k] = lbsc_exp(theta[1 + k]);
                s->inv_ls[k] = 1.0 / (sqrt(2.0) * s->ls[k]);
            }
            s->c = 1.0 + s->noise / s->s2;
            s->prior_std = sqrt(s->s2);
            set_gram(s);
        }
    }
    if (info_out) *info_out = info;
    s->since_refit = 0;
    if (n) {
        int e = factorize(s);
        if (e) return e;
    }
    return info.improved;
}

const char *lbsc_window_strerror(int code) {
    if (code >= 0) return "";
    switch (code) {
#define X(name, value, kind, message) \
    case value:                       \
        return message;
        LBSC_WINDOW_ERRORS(X)
#undef X
    default:
        return "unknown error";
    }
}

int lbsc_window_error_kind(int code) {
    if (code >= 0) return LBSC_WINDOW_KIND_NONE;
    switch (code) {
#define X(name, value, kind, message) \
    case value:                       \
        return LBSC_WINDOW_KIND_##kind;
        LBSC_WINDOW_ERRORS(X)
#undef X
    default:
        return LBSC_WINDOW_KIND_CONFIG;
    }
}
