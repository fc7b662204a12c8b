/*
 * gp_refit.c -- the sliding-window GP's log marginal likelihood, its gradient and the L-BFGS-B
 * refit (see gp_refit.h). Compile with -ffp-contract=off, like detmath.c and lbfgsb.c.
 *
 * The arithmetic follows kernel.py's lml() step by step (the same products, in the same
 * association), so the two agree to rounding: the reductions here run sequentially where
 * NumPy's sum and LAPACK's kernels pick their own order, and exp and log are detmath's.
 * The factorizations are written out (n is the window, 30 in the paper): an unblocked
 * Cholesky (dpotrf's result) and the inverse of the factor (dpotri's).
 */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 199309L /* clock_gettime in C99 */
#endif
#include "gp_refit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "clocks.h"
#include "detmath.h"
#include "lbfgsb.h"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunknown-pragmas"
#pragma STDC FP_CONTRACT OFF
#pragma GCC diagnostic pop

/* Kernel values below this are flushed to 0 (kernel.py's _TINY). */
#define TINY 1e-100
/* math.log(2.0 * math.pi), kernel.py's _LOG_2PI */
static const double LOG_2PI = 1.8378770664093453;

long lbsc_gp_work_size(int n, int d) {
    return (4L + d) * n * n + 2L * n + 2L * d;
}

/* Lower Cholesky factor L of the symmetric K (n x n, row major) into L (row major, the
 * strict upper triangle zeroed); 0, or the failing column (1-based) as dpotrf's info. */
static int cholesky(int n, const double *K, double *L) {
    memset(L, 0, sizeof(double) * (size_t)n * (size_t)n);
    for (int j = 0; j < n; j++) {
        const double *Lj = L + (size_t)j * n;
        double s = K[(size_t)j * n + j];
        for (int k = 0; k < j; k++) s -= Lj[k] * Lj[k];
        if (!(s > 0.0)) return j + 1;
        const double ljj = sqrt(s);
        L[(size_t)j * n + j] = ljj;
        int i = j + 1;
        /* four rows at a time: four independent sums, each in its own (the same) order, so
         * the same bits with four times the instruction-level parallelism */
        for (; i + 3 < n; i += 4) {
            const double *L0 = L + (size_t)i * n, *L1 = L0 + n, *L2 = L1 + n, *L3 = L2 + n;
            double t0 = K[(size_t)i * n + j], t1 = K[(size_t)(i + 1) * n + j];
            double t2 = K[(size_t)(i + 2) * n + j], t3 = K[(size_t)(i + 3) * n + j];
            for (int k = 0; k < j; k++) {
                const double l = Lj[k];
                t0 -= L0[k] * l;
                t1 -= L1[k] * l;
                t2 -= L2[k] * l;
                t3 -= L3[k] * l;
            }
            L[(size_t)i * n + j] = t0 / ljj;
            L[(size_t)(i + 1) * n + j] = t1 / ljj;
            L[(size_t)(i + 2) * n + j] = t2 / ljj;
            L[(size_t)(i + 3) * n + j] = t3 / ljj;
        }
        for (; i < n; i++) {
            const double *Li = L + (size_t)i * n;
            double t = K[(size_t)i * n + j];
            for (int k = 0; k < j; k++) t -= Li[k] * Lj[k];
            L[(size_t)i * n + j] = t / ljj;
        }
    }
    return 0;
}

/* v = L^-1 v (forward substitution). */
static void forward(int n, const double *L, double *v) {
    for (int i = 0; i < n; i++) {
        const double *Li = L + (size_t)i * n;
        double t = v[i];
        for (int k = 0; k < i; k++) t -= Li[k] * v[k];
        v[i] = t / Li[i];
    }
}

/* K^-1 = L^-T L^-1 from the factor (what dpotri gives), full symmetric, row major; M gets
 * L^-1 on the way (lower). */
static void inverse(int n, const double *L, double *M, double *Kinv) {
    memset(M, 0, sizeof(double) * (size_t)n * (size_t)n);
    int c = 0;
    for (; c + 3 < n; c += 4) { /* four columns of L^-1 at once (L x = e_c), same bits */
        for (int q = 0; q < 3; q++) { /* rows c .. c+2: the columns that start there */
            for (int cc = c; cc <= c + q; cc++) {
                const int i = c + q;
                const double *Li = L + (size_t)i * n;
                double t = i == cc ? 1.0 : 0.0;
                for (int k = cc; k < i; k++) t -= Li[k] * M[(size_t)k * n + cc];
                M[(size_t)i * n + cc] = t / Li[i];
            }
        }
        for (int i = c + 3; i < n; i++) {
            const double *Li = L + (size_t)i * n;
            /* each column's sum runs k = its c .. i-1 in order: the first terms apart */
            double t0 = 0.0, t1 = 0.0, t2 = 0.0, t3 = i == c + 3 ? 1.0 : 0.0;
            t0 -= Li[c] * M[(size_t)c * n + c];
            t0 -= Li[c + 1] * M[(size_t)(c + 1) * n + c];
            t1 -= Li[c + 1] * M[(size_t)(c + 1) * n + c + 1];
            t0 -= Li[c + 2] * M[(size_t)(c + 2) * n + c];
            t1 -= Li[c + 2] * M[(size_t)(c + 2) * n + c + 1];
            t2 -= Li[c + 2] * M[(size_t)(c + 2) * n + c + 2];
            for (int k = c + 3; k < i; k++) {
                const double l = Li[k], *Mk = M + (size_t)k * n + c;
                t0 -= l * Mk[0];
                t1 -= l * Mk[1];
                t2 -= l * Mk[2];
                t3 -= l * Mk[3];
            }
            const double d = Li[i];
            M[(size_t)i * n + c] = t0 / d;
            M[(size_t)i * n + c + 1] = t1 / d;
            M[(size_t)i * n + c + 2] = t2 / d;
            M[(size_t)i * n + c + 3] = t3 / d;
        }
    }
    for (; c < n; c++) { /* column c of L^-1: L x = e_c */
        for (int i = c; i < n; i++) {
            const double *Li = L + (size_t)i * n;
            double t = i == c ? 1.0 : 0.0;
            for (int k = c; k < i; k++) t -= Li[k] * M[(size_t)k * n + c];
            M[(size_t)i * n + c] = t / Li[i];
        }
    }
    for (int i = 0; i < n; i++) {
        int j = 0;
        for (; j + 3 <= i; j += 4) { /* four sums at once, each in its order (same bits) */
            double t0 = 0.0, t1 = 0.0, t2 = 0.0, t3 = 0.0;
            for (int k = i; k < n; k++) {
                const double *Mk = M + (size_t)k * n;
                const double m = Mk[i];
                t0 += m * Mk[j];
                t1 += m * Mk[j + 1];
                t2 += m * Mk[j + 2];
                t3 += m * Mk[j + 3];
            }
            const double t[4] = {t0, t1, t2, t3};
            for (int q = 0; q < 4; q++) {
                Kinv[(size_t)i * n + j + q] = t[q];
                Kinv[(size_t)(j + q) * n + i] = t[q];
            }
        }
        for (; j <= i; j++) { /* sum over k >= i of M[k][i] M[k][j] */
            double t = 0.0;
            for (int k = i; k < n; k++) t += M[(size_t)k * n + i] * M[(size_t)k * n + j];
            Kinv[(size_t)i * n + j] = t;
            Kinv[(size_t)j * n + i] = t;
        }
    }
}

/* The squared differences (x_ik - x_jk)^2 of every pair j < i, per feature: sq[k n n + i n + j].
 * They do not change within a refit (only theta does), so a refit computes them once. */
static void squared_differences(int n, int d, const double *X, double *sq) {
    const size_t nn = (size_t)n * (size_t)n;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < i; j++)
            for (int k = 0; k < d; k++) {
                const double t = X[(size_t)i * d + k] - X[(size_t)j * d + k];
                sq[(size_t)k * nn + (size_t)i * n + j] = t * t;
            }
}

static double lml(int n, int d, const double *X, const double *sq, const double *yc,
                  const double *theta, double *grad, double *work);

double lbsc_gp_lml(int n, int d, const double *X, const double *yc, const double *theta,
                   double *grad, double *work) {
    return lml(n, d, X, NULL, yc, theta, grad, work);
}

/* lbsc_gp_lml; sq: the squared differences of X (squared_differences), or NULL. */
static double lml(int n, int d, const double *X, const double *sq, const double *yc,
                  const double *theta, double *grad, double *work) {
    const int np = d + 2;
    if (grad)
        for (int k = 0; k < np; k++) grad[k] = 0.0;
    if (n <= 0) return 0.0;
    double *own = NULL;
    if (!work) {
        own = malloc(sizeof(double) * (size_t)lbsc_gp_work_size(n, d));
        if (!own) return NAN;
        work = own;
    }
    const size_t nn = (size_t)n * (size_t)n;
    double *Kf = work, *L = Kf + nn, *M = L + nn, *Kinv = M + nn;
    double *beta = Kinv + nn, *alpha = beta + n, *inv_ls2 = alpha + n;
    double *scaled = inv_ls2 + d; /* d x n x n: (x_ik - x_jk)^2 / l_k^2, for the gradient */
    const double s2 = lbsc_exp(theta[0]), noise = lbsc_exp(theta[np - 1]);
    for (int k = 0; k < d; k++) {
        const double l = lbsc_exp(theta[1 + k]);
        inv_ls2[k] = 1.0 / (l * l);
    }
    /* The Gram matrix is symmetric to the bit ((a - b)^2 == (b - a)^2 in IEEE arithmetic):
     * each pair once, half the exponentials; the scaled squared differences kept for the
     * gradient, which sums the same products in the same order as before. */
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < d; k++) scaled[(size_t)k * nn + (size_t)i * n + i] = 0.0;
        Kf[(size_t)i * n + i] = s2 * 1.0; /* r = 0 on the diagonal: exp(-0.0) is exactly 1 */
        for (int j = 0; j < i; j++) {
            double r = 0.0;
            for (int k = 0; k < d; k++) {
                const double t = X[(size_t)i * d + k] - X[(size_t)j * d + k];
                const double tt = sq ? sq[(size_t)k * nn + (size_t)i * n + j] : t * t;
                const double q = tt * inv_ls2[k];
                scaled[(size_t)k * nn + (size_t)i * n + j] = q;
                scaled[(size_t)k * nn + (size_t)j * n + i] = q;
                r += q;
            }
            const double e = lbsc_exp(-0.5 * r);
            const double v = s2 * (e < TINY ? 0.0 : e);
            Kf[(size_t)i * n + j] = v;
            Kf[(size_t)j * n + i] = v;
        }
    }
    /* K = Kf + noise I, in Kinv's space until the factor is made */
    memcpy(Kinv, Kf, sizeof(double) * nn);
    for (int i = 0; i < n; i++) Kinv[(size_t)i * n + i] += noise;
    double value = -INFINITY;
    if (cholesky(n, Kinv, L)) goto done;
    memcpy(beta, yc, sizeof(double) * (size_t)n);
    forward(n, L, beta);
    double bb = 0.0, logdet = 0.0;
    for (int i = 0; i < n; i++) bb += beta[i] * beta[i];
    for (int i = 0; i < n; i++) logdet += lbsc_log(L[(size_t)i * n + i]);
    value = -0.5 * bb - logdet - 0.5 * n * LOG_2PI;
    if (!grad) goto done;
    inverse(n, L, M, Kinv);
    int i = 0;
    for (; i + 3 < n; i += 4) { /* four rows at once, each sum in its order (same bits) */
        const double *K0 = Kinv + (size_t)i * n, *K1 = K0 + n, *K2 = K1 + n, *K3 = K2 + n;
        double t0 = 0.0, t1 = 0.0, t2 = 0.0, t3 = 0.0;
        for (int j = 0; j < n; j++) {
            const double c = yc[j];
            t0 += K0[j] * c;
            t1 += K1[j] * c;
            t2 += K2[j] * c;
            t3 += K3[j] * c;
        }
        alpha[i] = t0, alpha[i + 1] = t1, alpha[i + 2] = t2, alpha[i + 3] = t3;
    }
    for (; i < n; i++) {
        double t = 0.0;
        for (int j = 0; j < n; j++) t += Kinv[(size_t)i * n + j] * yc[j];
        alpha[i] = t;
    }
    double g0 = 0.0, gn = 0.0;
    /* the length-scale sums in locals (grad may alias nothing, but the compiler cannot know):
     * the same sums in the same order */
    double *sums = scaled + (size_t)d * nn;
    for (int k = 0; k < d; k++) sums[k] = 0.0;
    if (d <= 4) { /* up to four length scales in registers (sums aliases scaled for the
                   * compiler): the same sums in the same order */
        double a0 = 0.0, a1 = 0.0, a2 = 0.0, a3 = 0.0;
        const double *S0 = scaled, *S1 = S0 + (d > 1 ? nn : 0), *S2 = S0 + (d > 2 ? 2 * nn : 0);
        const double *S3 = S0 + (d > 3 ? 3 * nn : 0);
        for (int i = 0; i < n; i++) {
            const double *Ki = Kinv + (size_t)i * n, *Fi = Kf + (size_t)i * n;
            const size_t row = (size_t)i * n;
            for (int j = 0; j < n; j++) {
                const double w = alpha[i] * alpha[j] - Ki[j];
                const double wk = w * Fi[j];
                g0 += wk;
                a0 += wk * S0[row + j];
                a1 += wk * S1[row + j];
                a2 += wk * S2[row + j];
                a3 += wk * S3[row + j];
            }
            gn += alpha[i] * alpha[i] - Kinv[(size_t)i * n + i];
        }
        const double a[4] = {a0, a1, a2, a3};
        for (int k = 0; k < d; k++) sums[k] = a[k];
    } else {
        for (int i = 0; i < n; i++) {
            const double *Ki = Kinv + (size_t)i * n, *Fi = Kf + (size_t)i * n;
            for (int j = 0; j < n; j++) {
                const double w = alpha[i] * alpha[j] - Ki[j];
                const double wk = w * Fi[j];
                g0 += wk;
                for (int k = 0; k < d; k++)
                    sums[k] += wk * scaled[(size_t)k * nn + (size_t)i * n + j];
            }
            gn += alpha[i] * alpha[i] - Kinv[(size_t)i * n + i];
        }
    }
    grad[0] = 0.5 * g0;
    for (int k = 0; k < d; k++) grad[1 + k] = 0.5 * sums[k];
    grad[np - 1] = 0.5 * noise * gn;
done:
    if (!(value > -INFINITY) && grad)
        for (int k = 0; k < np; k++) grad[k] = 0.0;
    free(own);
    return value;
}

/* ------------------------------------------------------------------ the refit */

typedef struct {
    int n, d;
    const double *X, *yc;
    double *work;
    double t0, limit;
    const double *sq; /* the window's squared differences, computed once per refit */
} refit_ctx;


/* fit.py's objective: the negative log marginal likelihood and gradient; 1e300 and a zero
 * gradient where it is not finite. */
static double objective(const double *theta, double *g, void *p) {
    const refit_ctx *c = p;
    const int np = c->d + 2;
    double value = lml(c->n, c->d, c->X, c->sq, c->yc, theta, g, c->work);
    if (!isfinite(value)) {
        for (int k = 0; k < np; k++) g[k] = 0.0;
        return 1e300;
    }
    for (int k = 0; k < np; k++) g[k] = -g[k];
    return -value;
}

/* fit.py's deadline callback: stop once the time limit has passed since the refit began. */
static int deadline(void *p) {
    const refit_ctx *c = p;
    return c->limit > 0.0 && lbsc_wall_seconds() - c->t0 > c->limit;
}

static double clip(double v, double lo, double hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

int lbsc_gp_refit(int n, int d, const double *X, const double *y, double *theta,
                  const double *lower, const double *upper, const lbsc_refit_limits *limits,
                  lbsc_refit_info *info) {
    const int np = d + 2;
    if (n < 1 || d < 1 || !X || !y || !theta || !lower || !upper || !limits ||
        limits->max_iter < 1 || limits->max_evaluations < 1 || limits->max_line_search < 1)
        return -1;
    refit_ctx c = {n, d, X, NULL, NULL, lbsc_wall_seconds(), limits->time_limit, NULL};
    const size_t nn = (size_t)n * (size_t)n;
    double *mem = malloc(sizeof(double) * ((size_t)lbsc_gp_work_size(n, d) + (size_t)n +
                                           3 * (size_t)np + (size_t)d * nn));
    if (!mem) return -1;
    double *yc = mem + lbsc_gp_work_size(n, d), *x = yc + n, *g = x + np, *start = g + np;
    double *sq = start + np;
    squared_differences(n, d, X, sq);
    c.sq = sq;
    double sum = 0.0;
    for (int i = 0; i < n; i++) sum += y[i];
    const double mean = sum / n;
    for (int i = 0; i < n; i++) yc[i] = y[i] - mean;
    c.yc = yc;
    c.work = mem;
    for (int k = 0; k < np; k++) start[k] = x[k] = clip(theta[k], lower[k], upper[k]);
    const double f_start = objective(start, g, &c);
    lbsc_lbfgsb_options opt = LBSC_LBFGSB_DEFAULT_OPTIONS;
    opt.maxiter = limits->max_iter;
    opt.maxfun = limits->max_evaluations;
    opt.maxls = limits->max_line_search;
    lbsc_lbfgsb_result res = {0.0, 0, 0, 0};
    int status = lbsc_lbfgsb_minimize(np, x, lower, upper, objective, deadline, &c, &opt, &res);
    int improved = 0;
    if (status != LBSC_LBFGSB_BAD_INPUT) {
        int finite = 1;
        for (int k = 0; k < np; k++) finite &= isfinite(x[k]) != 0;
        improved = finite && res.f < f_start;
    }
    if (improved)
        for (int k = 0; k < np; k++) theta[k] = clip(x[k], lower[k], upper[k]);
    if (info) {
        info->lml_start = -f_start;
        info->lml_end = improved ? -res.f : -f_start;
        info->nit = res.nit;
        info->nfev = res.nfev;
        info->status = status;
        info->improved = improved;
    }
    free(mem);
    return status == LBSC_LBFGSB_BAD_INPUT ? -1 : improved;
}
