/* The CCC problem's per-step constraint assembly in plain C99 (no Python): lbsc_ccc_ops
 * (kernel.h; the contract: ../problem_kernel.h).
 *
 * The kernel holds what CccProblem holds (nominal resistances, the human driver's
 * optimal-velocity law, force bounds, headway limits, CBF gains, v_d, the CLF rate) plus
 * c_delta, the barrier margins and the CLF smoothing. Per step:
 *   at(y)                  the nominal model f, g, B, J_f at the outputs y (CccProblem.model)
 *   learning_data(t, u)    model errors (model_error) and GP features (CccProblem.features)
 *   rows(mu, sigma)        Barrier.row for h1, h2 (relative degree 2), then the CLF row
 * The arithmetic follows lbsc_fmi/problems/ccc/problem.py and lbsc_fmi/control/constraints.py
 * operation by operation (the same association; no libm: V is d * d on both sides), so the
 * results agree with the reference to the last bit (the products the reference sums in order,
 * lbsc_fmi.numerics, are the loops here). Compiled with -ffp-contract=off (setup.py): no FMA
 * contraction on any target, so the same bits on every CPU.
 */
#include "kernel.h"
#include "kernel_checks.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define N LBSC_CCC_N
#define Q LBSC_CCC_Q
#define NB LBSC_CCC_NB
#define NIDX LBSC_CCC_NIDX
enum { P3, V3, P4, V4 };
enum { I_P2, I_V2, I_P3, I_V3, I_P4, I_V4, I_A3, I_A4 };
static const char *const INDEX_NAMES[NIDX] = {"p2", "v2", "p3", "v3", "p4", "v4", "a3", "a4"};

static const char *const CONSTANT_NAMES[LBSC_CCC_N_CONSTANTS] = {
    "c_delta", "smoothing", "margin:h1", "margin:h2",
    "mass", "rolling", "drag[0]", "drag[1]", "drag[2]", "k_b", "k_p",
    "acc_bounds[0]", "acc_bounds[1]",
    "optimal_velocity[0]", "optimal_velocity[1]", "optimal_velocity[2]",
    "optimal_velocity[3]", "optimal_velocity[4]",
    "headway_min", "headway_max", "alpha1", "alpha2", "desired_velocity", "clf_rate",
    "indices[p2]", "indices[v2]", "indices[p3]", "indices[v3]",
    "indices[p4]", "indices[v4]", "indices[a3]", "indices[a4]",
    "n_outputs",
};

static const int FEATURE_DIMS[Q] = {2, 3}; /* car4: (t, v4); car3: (t, v3, v2 - v3) */

/* the constants' checks: kernel_checks.h, their messages as CccKernel's were */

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

/* terms = vec @ [f | g | B] */
static void lie_terms(const lbsc_ccc_kernel *k, const double *vec, double *terms) {
    for (int j = 0; j < 2 + Q; j++) {
        double s = 0.0;
        for (int i = 0; i < N; i++) s = i ? s + vec[i] * k->fgB[i][j] : vec[i] * k->fgB[i][j];
        terms[j] = s;
    }
}

/* Barrier.row, relative degree 2, no Hessian, no disturbances. */
static void barrier_row2(const lbsc_ccc_kernel *k, const double *grad, double value,
                         double margin, const double *mu, const double *sigma, double *A,
                         double *b) {
    double h = value - margin;
    double lf_h = 0.0, grad_lf_h[N], terms[2 + Q];
    for (int i = 0; i < N; i++) lf_h = i ? lf_h + grad[i] * k->fgB[i][0] : grad[i] * k->fgB[i][0];
    for (int j = 0; j < N; j++) {
        double s = 0.0;
        for (int i = 0; i < N; i++) s = i ? s + grad[i] * k->jac[i][j] : grad[i] * k->jac[i][j];
        grad_lf_h[j] = s;
    }
    lie_terms(k, grad_lf_h, terms);
    double extra = k->alpha1 * lf_h + k->alpha2 * (lf_h + k->alpha1 * h);
    double w = worst(terms + 2, mu, sigma, k->c_delta, -1.0, 0.0) - 0.0;
    *A = -terms[1];
    *b = -(terms[0] + w + extra);
}

/* ---- the contract -------------------------------------------------------------------- */

/* CccKernel's checks, in its order. */
static int ccc_init(void *kernel, const double *c, char *err, size_t err_len) {
    static const struct { int at, positive; } checks[] = {
        {LBSC_CCC_MASS, 1}, {LBSC_CCC_ROLLING, 0}, {LBSC_CCC_DRAG, 0},
        {LBSC_CCC_DRAG + 1, 0}, {LBSC_CCC_DRAG + 2, 0}, {LBSC_CCC_K_B, 0},
        {LBSC_CCC_K_P, 0}, {LBSC_CCC_ACC_BOUNDS, 0}, {LBSC_CCC_ACC_BOUNDS + 1, 0},
        {LBSC_CCC_OPTIMAL_VELOCITY, 0}, {LBSC_CCC_OPTIMAL_VELOCITY + 1, 0},
        {LBSC_CCC_OPTIMAL_VELOCITY + 2, 0}, {LBSC_CCC_OPTIMAL_VELOCITY + 3, 0},
        {LBSC_CCC_OPTIMAL_VELOCITY + 4, 0}, {LBSC_CCC_HEADWAY_MIN, 0},
        {LBSC_CCC_HEADWAY_MAX, 0}, {LBSC_CCC_ALPHA1, 1}, {LBSC_CCC_ALPHA2, 1},
        {LBSC_CCC_DESIRED_VELOCITY, 0}, {LBSC_CCC_CLF_RATE, 1}, {LBSC_CCC_C_DELTA, 0},
        {LBSC_CCC_SMOOTHING, 0},
    };
    lbsc_ccc_kernel *k = kernel;
    int failed;
    for (size_t i = 0; i < sizeof checks / sizeof checks[0]; i++) {
        int at = checks[i].at;
        failed = lbsc_check_finite(CONSTANT_NAMES[at], c[at], checks[i].positive, at, err,
                                   err_len);
        if (failed) return failed;
    }
    if (c[LBSC_CCC_C_DELTA] < 0.0 || c[LBSC_CCC_SMOOTHING] < 0.0)
        return lbsc_fail(err, err_len,
                         c[LBSC_CCC_C_DELTA] < 0.0 ? LBSC_CCC_C_DELTA : LBSC_CCC_SMOOTHING,
                         "c_delta, smoothing: must be >= 0");
    for (int i = 0; i < NB; i++)
        if (!isfinite(c[LBSC_CCC_MARGIN + i]) || c[LBSC_CCC_MARGIN + i] < 0.0)
            return lbsc_fail(err, err_len, LBSC_CCC_MARGIN + i,
                             "margins: must be finite and >= 0");
    double n_y = c[LBSC_CCC_N_OUTPUTS];
    if (!lbsc_is_integer(n_y)) {
        char repr[48];
        lbsc_repr(n_y, repr, sizeof repr);
        return lbsc_fail(err, err_len, LBSC_CCC_N_OUTPUTS, "n_outputs: must be an integer, got %s",
                         repr);
    }
    for (int i = 0; i < NIDX; i++) {
        double j = c[LBSC_CCC_INDICES + i];
        if (!lbsc_is_integer(j)) {
            char repr[48];
            lbsc_repr(j, repr, sizeof repr);
            return lbsc_fail(err, err_len, LBSC_CCC_INDICES + i, "%s: must be an integer, got %s",
                             CONSTANT_NAMES[LBSC_CCC_INDICES + i], repr);
        }
        if (j < 0 || j >= n_y)
            return lbsc_fail(err, err_len, LBSC_CCC_INDICES + i,
                             "indices: %s at %lld is outside 0..%lld", INDEX_NAMES[i],
                             (long long)j, (long long)n_y - 1);
    }
    k->c_delta = c[LBSC_CCC_C_DELTA];
    k->smoothing = c[LBSC_CCC_SMOOTHING];
    for (int i = 0; i < NB; i++) k->margin[i] = c[LBSC_CCC_MARGIN + i];
    k->mass = c[LBSC_CCC_MASS];
    k->rolling = c[LBSC_CCC_ROLLING];
    k->c0 = c[LBSC_CCC_DRAG], k->c1 = c[LBSC_CCC_DRAG + 1], k->c2 = c[LBSC_CCC_DRAG + 2];
    k->kb = c[LBSC_CCC_K_B];
    k->kp = c[LBSC_CCC_K_P];
    k->acc_lo = c[LBSC_CCC_ACC_BOUNDS], k->acc_hi = c[LBSC_CCC_ACC_BOUNDS + 1];
    k->b_st = c[LBSC_CCC_OPTIMAL_VELOCITY], k->b_go = c[LBSC_CCC_OPTIMAL_VELOCITY + 1];
    k->v_max = c[LBSC_CCC_OPTIMAL_VELOCITY + 2], k->slope = c[LBSC_CCC_OPTIMAL_VELOCITY + 3];
    k->length = c[LBSC_CCC_OPTIMAL_VELOCITY + 4];
    k->head_lo = c[LBSC_CCC_HEADWAY_MIN], k->head_hi = c[LBSC_CCC_HEADWAY_MAX];
    k->alpha1 = c[LBSC_CCC_ALPHA1], k->alpha2 = c[LBSC_CCC_ALPHA2];
    k->vd = c[LBSC_CCC_DESIRED_VELOCITY];
    k->rate = c[LBSC_CCC_CLF_RATE];
    k->n_y = (long long)n_y;
    for (int i = 0; i < NIDX; i++) k->idx[i] = (long long)c[LBSC_CCC_INDICES + i];
    k->g4 = 1.0 / k->mass;
    return 0;
}

static void ccc_at(void *kernel, const double *y) {
    lbsc_ccc_kernel *k = kernel;
    double *v = k->yv;
    for (int i = 0; i < NIDX; i++) v[i] = y[k->idx[i]];
    double p2 = v[I_P2], v2 = v[I_V2], p3 = v[I_P3], v3 = v[I_V3], v4 = v[I_V4];
    double lo = k->acc_lo, hi = k->acc_hi, c0 = k->c0, c1 = k->c1, c2 = k->c2;
    double gap = p2 - p3 - k->length;
    int in_ramp = k->b_st < gap && gap < k->b_go;
    double v_opt = in_ramp ? k->slope * (gap - k->b_st) : (gap <= k->b_st ? 0.0 : k->v_max);
    double raw = k->kb * (v_opt - v3) + k->kp * (v2 - v3);
    int saturated = !(lo < raw && raw < hi);
    double clipped = lo > raw ? lo : raw; /* Python's min(max(raw, lo), hi) */
    clipped = hi < clipped ? hi : clipped;
    double a3 = clipped - (k->rolling + c0 + c1 * v3 + c2 * v3 * v3);
    k->x[P3] = p3, k->x[V3] = v3, k->x[P4] = v[I_P4], k->x[V4] = v4;
    memset(k->fgB, 0, sizeof k->fgB);
    k->fgB[P3][0] = v3;
    k->fgB[V3][0] = a3;
    k->fgB[P4][0] = v4;
    k->fgB[V4][0] = -(k->rolling + c0 + c1 * v4 + c2 * v4 * v4);
    k->fgB[V4][1] = k->g4;
    k->fgB[V4][2] = 1.0; /* B: car4 -> v4' */
    k->fgB[V3][3] = 1.0; /* car3 -> v3' */
    memset(k->jac, 0, sizeof k->jac);
    k->jac[P3][V3] = 1.0;
    k->jac[P4][V4] = 1.0;
    k->jac[V3][P3] = (saturated || !in_ramp) ? 0.0 : -k->kb * k->slope;
    k->jac[V3][V3] = (saturated ? 0.0 : -(k->kb + k->kp)) - (c1 + 2.0 * c2 * v3);
    k->jac[V4][V4] = -(c1 + 2.0 * c2 * v4);
}

static void ccc_learning_data(const void *kernel, double t, double u, double *errors,
                              double *features) {
    const lbsc_ccc_kernel *k = kernel;
    const double *v = k->yv;
    double measured[N] = {v[I_V3], v[I_A3], v[I_V4], v[I_A4]}, residual[N];
    for (int i = 0; i < N; i++) residual[i] = measured[i] - k->fgB[i][0] - k->fgB[i][1] * u;
    for (int j = 0; j < Q; j++) { /* error_map = B^T */
        double s = 0.0;
        for (int i = 0; i < N; i++)
            s = i ? s + k->fgB[i][2 + j] * residual[i] : k->fgB[i][2 + j] * residual[i];
        errors[j] = s;
    }
    double *f4 = features, *f3 = features + LBSC_MAX_FEATURES;
    f4[0] = t, f4[1] = v[I_V4];
    f3[0] = t, f3[1] = v[I_V3], f3[2] = v[I_V2] - v[I_V3];
}

static void ccc_rows(const void *kernel, const double *mu, const double *sigma, double *A,
                     double *b, double *values) {
    const lbsc_ccc_kernel *k = kernel;
    const double *x = k->x;
    static const double up[N] = {1.0, 0.0, -1.0, 0.0}, down[N] = {-1.0, 0.0, 1.0, 0.0};
    values[0] = x[P3] - x[P4] - k->length - k->head_lo;
    values[1] = k->head_hi - (x[P3] - x[P4] - k->length);
    barrier_row2(k, up, values[0], k->margin[0], mu, sigma, &A[0], &b[0]);
    barrier_row2(k, down, values[1], k->margin[1], mu, sigma, &A[1], &b[1]);
    /* ControlLyapunovFunction.row: V = 1/2 (v4 - v_d)^2 */
    double d = x[V4] - k->vd, grad[N] = {0.0, 0.0, 0.0, d}, terms[2 + Q];
    values[NB] = 0.5 * (d * d);
    lie_terms(k, grad, terms);
    double bv = terms[0] + worst(terms + 2, mu, sigma, k->c_delta, 1.0, k->smoothing) + 0.0;
    bv += k->rate * values[NB];
    A[NB] = terms[1];
    b[NB] = bv;
}

static void ccc_model_parts(const void *kernel, double *f, double *g, double *B, double *J) {
    const lbsc_ccc_kernel *k = kernel;
    for (int i = 0; i < N; i++) {
        f[i] = k->fgB[i][0];
        g[i] = k->fgB[i][1];
        for (int j = 0; j < Q; j++) B[i * Q + j] = k->fgB[i][2 + j];
        for (int j = 0; j < N; j++) J[i * N + j] = k->jac[i][j];
    }
}

const lbsc_problem_ops lbsc_ccc_ops = {
    .name = "ccc",
    .size = sizeof(lbsc_ccc_kernel),
    .n_outputs = 21, /* len(lbsc_fmi.problems.ccc.plant.OUTPUTS) */
    .n_state = N,
    .n_channels = Q,
    .n_barriers = NB,
    .feature_dims = FEATURE_DIMS,
    .n_constants = LBSC_CCC_N_CONSTANTS,
    .constant_names = CONSTANT_NAMES,
    .init = ccc_init,
    .at = ccc_at,
    .learning_data = ccc_learning_data,
    .rows = ccc_rows,
    .model_parts = ccc_model_parts,
};
