/* The ACC problem's per-step constraint assembly in plain C99 (no Python): lbsc_acc_ops
 * (kernel.h; the contract: ../problem_kernel.h).
 *
 * The kernel holds what AccProblem holds (nominal mass and resistance, time headway, braking
 * deceleration, v_d, the CBF gain, the CLF rate, the bound on the lead car's acceleration,
 * the error map B^+) plus c_delta, the barrier margin and the CLF smoothing. Per step:
 *   at(y)                  the nominal model f, g, B, J_f at the outputs y
 *                          (ControlAffineProblem.model with AccProblem's f, g, f_jacobian)
 *   learning_data(t, u)    the model error (model_error) and GP features (features)
 *   rows(mu, sigma)        Barrier.row for h (relative degree 1, robust to the bounded lead
 *                          acceleration D w, |w| <= w_max), then the CLF row
 * The arithmetic follows lbsc_fmi/problems/acc/problem.py, lbsc_fmi/control/affine.py and
 * lbsc_fmi/control/constraints.py operation by operation; dot products are summed in index
 * order, as the reference's (lbsc_fmi.numerics: no BLAS) are, and V is d * d on both sides
 * (no libm). Compiled with -ffp-contract=off (setup.py): the same bits on every CPU.
 */
#include "kernel.h"
#include "kernel_checks.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define N LBSC_ACC_N
#define Q LBSC_ACC_Q
#define NB LBSC_ACC_NB
#define NIDX LBSC_ACC_NIDX
enum { P, V, Z, V0 };
enum { I_P, I_V, I_Z, I_A, I_ZDOT };
static const char *const INDEX_NAMES[NIDX] = {"p", "v", "z", "a", "z_dot"};

static const char *const CONSTANT_NAMES[LBSC_ACC_N_CONSTANTS] = {
    "c_delta", "smoothing", "margin:h",
    "mass", "drag[0]", "drag[1]", "drag[2]", "time_headway", "brake", "desired_speed",
    "alpha1", "clf_rate", "lead_accel_max",
    "error_map[0]", "error_map[1]", "error_map[2]", "error_map[3]",
    "indices[p]", "indices[v]", "indices[z]", "indices[a]", "indices[z_dot]",
    "n_outputs",
};

static const int FEATURE_DIMS[Q] = {2}; /* ego: (t, v) */

static const double D[N] = {0.0, 0.0, 0.0, 1.0}; /* the lead's acceleration enters v0' */

/* the constants' checks: kernel_checks.h, their messages as AccKernel's were */

/* ---- the reference's arithmetic ------------------------------------------------------ */

/* ErrorBound.worst: coef . mu + sign * c_delta * sum_j size(coef_j) sigma_j */
static double worst(const double *coef, const double *mu, const double *sigma, double c_delta,
                    double sign, double smoothing) {
    double total = 0.0, spread = 0.0;
    for (int j = 0; j < Q; j++) {
        double c = coef[j];
        total += c * mu[j];
        double size = fabs(c) >= smoothing ? fabs(c) : c * c / smoothing;
        spread += size * sigma[j];
    }
    return total + sign * c_delta * spread;
}

/* vec . column j of [f | g | B], summed in index order */
static double lie(const lbsc_acc_kernel *k, const double *vec, int j) {
    double s = vec[0] * k->fgB[0][j];
    for (int i = 1; i < N; i++) s += vec[i] * k->fgB[i][j];
    return s;
}

/* AffineModel.disturbance_spread: |vec . D| w_max */
static double disturbance_spread(const lbsc_acc_kernel *k, const double *vec) {
    double s = vec[0] * D[0];
    for (int i = 1; i < N; i++) s += vec[i] * D[i];
    return fabs(s) * k->w_max;
}

/* ---- the contract -------------------------------------------------------------------- */

/* AccKernel's checks, in its order. */
static int acc_init(void *kernel, const double *c, char *err, size_t err_len) {
    static const struct { int at, positive; } checks[] = {
        {LBSC_ACC_MASS, 1}, {LBSC_ACC_DRAG, 0}, {LBSC_ACC_DRAG + 1, 0},
        {LBSC_ACC_DRAG + 2, 0}, {LBSC_ACC_TIME_HEADWAY, 0}, {LBSC_ACC_BRAKE, 1},
        {LBSC_ACC_DESIRED_SPEED, 0}, {LBSC_ACC_ALPHA1, 1}, {LBSC_ACC_CLF_RATE, 1},
        {LBSC_ACC_LEAD_ACCEL_MAX, 0}, {LBSC_ACC_C_DELTA, 0}, {LBSC_ACC_SMOOTHING, 0},
    };
    lbsc_acc_kernel *k = kernel;
    int failed;
    for (size_t i = 0; i < sizeof checks / sizeof checks[0]; i++) {
        int at = checks[i].at;
        failed = lbsc_check_finite(CONSTANT_NAMES[at], c[at], checks[i].positive, at, err,
                                   err_len);
        if (failed) return failed;
    }
    if (c[LBSC_ACC_C_DELTA] < 0.0 || c[LBSC_ACC_SMOOTHING] < 0.0 ||
        c[LBSC_ACC_LEAD_ACCEL_MAX] < 0.0)
        return lbsc_fail(err, err_len,
                         c[LBSC_ACC_C_DELTA] < 0.0     ? LBSC_ACC_C_DELTA
                         : c[LBSC_ACC_SMOOTHING] < 0.0 ? LBSC_ACC_SMOOTHING
                                                       : LBSC_ACC_LEAD_ACCEL_MAX,
                         "c_delta, smoothing, lead_accel_max: must be >= 0");
    for (int i = 0; i < NB; i++)
        if (!isfinite(c[LBSC_ACC_MARGIN + i]) || c[LBSC_ACC_MARGIN + i] < 0.0)
            return lbsc_fail(err, err_len, LBSC_ACC_MARGIN + i,
                             "margins: must be finite and >= 0");
    for (int i = 0; i < N; i++)
        if (!isfinite(c[LBSC_ACC_ERROR_MAP + i]))
            return lbsc_fail(err, err_len, LBSC_ACC_ERROR_MAP + i, "error_map: must be finite");
    double n_y = c[LBSC_ACC_N_OUTPUTS];
    if (!lbsc_is_integer(n_y)) {
        char repr[48];
        lbsc_repr(n_y, repr, sizeof repr);
        return lbsc_fail(err, err_len, LBSC_ACC_N_OUTPUTS, "n_outputs: must be an integer, got %s",
                         repr);
    }
    for (int i = 0; i < NIDX; i++) {
        double j = c[LBSC_ACC_INDICES + i];
        if (!lbsc_is_integer(j)) {
            char repr[48];
            lbsc_repr(j, repr, sizeof repr);
            return lbsc_fail(err, err_len, LBSC_ACC_INDICES + i, "%s: must be an integer, got %s",
                             CONSTANT_NAMES[LBSC_ACC_INDICES + i], repr);
        }
        if (j < 0 || j >= n_y)
            return lbsc_fail(err, err_len, LBSC_ACC_INDICES + i,
                             "indices: %s at %lld is outside 0..%lld", INDEX_NAMES[i],
                             (long long)j, (long long)n_y - 1);
    }
    k->c_delta = c[LBSC_ACC_C_DELTA];
    k->smoothing = c[LBSC_ACC_SMOOTHING];
    for (int i = 0; i < NB; i++) k->margin[i] = c[LBSC_ACC_MARGIN + i];
    k->mass = c[LBSC_ACC_MASS];
    k->f0 = c[LBSC_ACC_DRAG], k->f1 = c[LBSC_ACC_DRAG + 1], k->f2 = c[LBSC_ACC_DRAG + 2];
    k->t_h = c[LBSC_ACC_TIME_HEADWAY];
    k->brake = c[LBSC_ACC_BRAKE];
    k->vd = c[LBSC_ACC_DESIRED_SPEED];
    k->alpha1 = c[LBSC_ACC_ALPHA1];
    k->rate = c[LBSC_ACC_CLF_RATE];
    k->w_max = c[LBSC_ACC_LEAD_ACCEL_MAX];
    for (int i = 0; i < N; i++) k->error_map[i] = c[LBSC_ACC_ERROR_MAP + i];
    k->n_y = (long long)n_y;
    for (int i = 0; i < NIDX; i++) k->idx[i] = (long long)c[LBSC_ACC_INDICES + i];
    k->g1 = 1.0 / k->mass;
    return 0;
}

static void acc_at(void *kernel, const double *y) {
    lbsc_acc_kernel *k = kernel;
    double *v = k->yv;
    for (int i = 0; i < NIDX; i++) v[i] = y[k->idx[i]];
    double *x = k->x;
    x[P] = v[I_P], x[V] = v[I_V], x[Z] = v[I_Z], x[V0] = v[I_V] + v[I_ZDOT];
    double s = x[V];
    memset(k->fgB, 0, sizeof k->fgB);
    k->fgB[P][0] = s;
    k->fgB[V][0] = -(k->f0 + k->f1 * s + k->f2 * s * s) / k->mass;
    k->fgB[Z][0] = x[V0] - s;
    k->fgB[V][1] = k->g1;
    k->fgB[V][2] = 1.0; /* B: ego -> v' */
    memset(k->jac, 0, sizeof k->jac);
    k->jac[P][V] = 1.0;
    k->jac[V][V] = -(k->f1 + 2.0 * k->f2 * s) / k->mass;
    k->jac[Z][V] = -1.0;
    k->jac[Z][V0] = 1.0;
}

static void acc_learning_data(const void *kernel, double t, double u, double *errors,
                              double *features) {
    const lbsc_acc_kernel *k = kernel;
    const double *v = k->yv;
    double measured[N] = {v[I_V], v[I_A], v[I_ZDOT], 0.0}, error = 0.0;
    for (int i = 0; i < N; i++) {
        double residual = measured[i] - k->fgB[i][0] - k->fgB[i][1] * u;
        error = i ? error + k->error_map[i] * residual : k->error_map[i] * residual;
    }
    errors[0] = error;
    features[0] = t, features[1] = k->x[V];
}

static void acc_rows(const void *kernel, const double *mu, const double *sigma, double *A,
                     double *b, double *values) {
    const lbsc_acc_kernel *k = kernel;
    const double *x = k->x;
    double tb[Q];
    /* Barrier.row, relative degree 1: h = z - T_h v - (v0 - v)^2 / (2 c_d g) */
    double closing = x[V0] - x[V];
    values[0] = x[Z] - k->t_h * x[V] - closing * closing / (2.0 * k->brake);
    double h = values[0] - k->margin[0];
    double grad[N] = {0.0, -k->t_h + closing / k->brake, 1.0, -closing / k->brake};
    for (int j = 0; j < Q; j++) tb[j] = lie(k, grad, 2 + j);
    double w = worst(tb, mu, sigma, k->c_delta, -1.0, 0.0) - disturbance_spread(k, grad);
    A[0] = -lie(k, grad, 1);
    b[0] = -(lie(k, grad, 0) + w + k->alpha1 * h);
    /* ControlLyapunovFunction.row: V = (v - v_d)^2 */
    double d = x[V] - k->vd;
    double vgrad[N] = {0.0, 2.0 * d, 0.0, 0.0};
    values[NB] = d * d;
    for (int j = 0; j < Q; j++) tb[j] = lie(k, vgrad, 2 + j);
    double bv = lie(k, vgrad, 0) + worst(tb, mu, sigma, k->c_delta, 1.0, k->smoothing) +
                disturbance_spread(k, vgrad);
    bv += k->rate * values[NB];
    A[NB] = lie(k, vgrad, 1);
    b[NB] = bv;
}

static void acc_model_parts(const void *kernel, double *f, double *g, double *B, double *J) {
    const lbsc_acc_kernel *k = kernel;
    for (int i = 0; i < N; i++) {
        f[i] = k->fgB[i][0];
        g[i] = k->fgB[i][1];
        for (int j = 0; j < Q; j++) B[i * Q + j] = k->fgB[i][2 + j];
        for (int j = 0; j < N; j++) J[i * N + j] = k->jac[i][j];
    }
}

const lbsc_problem_ops lbsc_acc_ops = {
    .name = "acc",
    .size = sizeof(lbsc_acc_kernel),
    .n_outputs = 6, /* len(lbsc_fmi.problems.acc.plant.ACC_OUTPUTS) */
    .n_state = N,
    .n_channels = Q,
    .n_barriers = NB,
    .feature_dims = FEATURE_DIMS,
    .n_constants = LBSC_ACC_N_CONSTANTS,
    .constant_names = CONSTANT_NAMES,
    .init = acc_init,
    .at = acc_at,
    .learning_data = acc_learning_data,
    .rows = acc_rows,
    .model_parts = acc_model_parts,
};
