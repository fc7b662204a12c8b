/* The CCC problem's per-step constraint assembly in plain C99 (no Python): lbsc_ccc_ops
 * implements lbsc_fmi/problems/problem_kernel.h. Used by the Python type
 * lbsc_fmi.problems.ccc._ckernel.CccKernel and by the native controller FMU.
 *
 * The constant vector (LBSC_CCC_N_CONSTANTS doubles, in lbsc_ccc_ops.constant_names' order):
 *   c_delta, smoothing, margin:h1, margin:h2,
 *   mass, rolling, drag[0..2], k_b, k_p, acc_bounds[0..1], optimal_velocity[0..4]
 *   (B_st, B_go, v_max, slope, car length), headway_min, headway_max, alpha1, alpha2,
 *   desired_velocity, clf_rate,
 *   indices[p2], indices[v2], indices[p3], indices[v3], indices[p4], indices[v4],
 *   indices[a3], indices[a4] (where those outputs are in y; integers), n_outputs (the length
 *   of y; an integer, len(lbsc_fmi.problems.ccc.plant.OUTPUTS) = lbsc_ccc_ops.n_outputs for
 *   the problem's own outputs).
 * init's checks are CccKernel's: every constant finite, mass, alpha1, alpha2, clf_rate > 0,
 * c_delta, smoothing and the margins >= 0, each index an integer in 0..n_outputs-1. Its
 * nonzero return is 1 + the position of the constant the message names (the first failing
 * check, in CccKernel's order of checks).
 */
#ifndef LBSC_CCC_KERNEL_H
#define LBSC_CCC_KERNEL_H

#include "problem_kernel.h" /* lbsc_fmi/problems: on the include path */

#define LBSC_CCC_N 4    /* state x = (p3, v3, p4, v4) */
#define LBSC_CCC_Q 2    /* learned channels car4 (v4'), car3 (v3') */
#define LBSC_CCC_NB 2   /* barriers h1 (headway >= min), h2 (headway <= max) */
#define LBSC_CCC_NIDX 8 /* the outputs read: p2, v2, p3, v3, p4, v4, a3, a4 */

/* positions in the constant vector */
enum {
    LBSC_CCC_C_DELTA,
    LBSC_CCC_SMOOTHING,
    LBSC_CCC_MARGIN, /* LBSC_CCC_NB of them */
    LBSC_CCC_MASS = LBSC_CCC_MARGIN + LBSC_CCC_NB,
    LBSC_CCC_ROLLING,
    LBSC_CCC_DRAG, /* 3 */
    LBSC_CCC_K_B = LBSC_CCC_DRAG + 3,
    LBSC_CCC_K_P,
    LBSC_CCC_ACC_BOUNDS, /* 2 */
    LBSC_CCC_OPTIMAL_VELOCITY = LBSC_CCC_ACC_BOUNDS + 2, /* 5 */
    LBSC_CCC_HEADWAY_MIN = LBSC_CCC_OPTIMAL_VELOCITY + 5,
    LBSC_CCC_HEADWAY_MAX,
    LBSC_CCC_ALPHA1,
    LBSC_CCC_ALPHA2,
    LBSC_CCC_DESIRED_VELOCITY,
    LBSC_CCC_CLF_RATE,
    LBSC_CCC_INDICES, /* LBSC_CCC_NIDX */
    LBSC_CCC_N_OUTPUTS = LBSC_CCC_INDICES + LBSC_CCC_NIDX,
    LBSC_CCC_N_CONSTANTS
};

typedef struct {
    double mass, g4, rolling, c0, c1, c2, kb, kp, acc_lo, acc_hi;
    double b_st, b_go, v_max, slope, length, head_lo, head_hi;
    double alpha1, alpha2, vd, rate, c_delta, smoothing, margin[LBSC_CCC_NB];
    long long n_y, idx[LBSC_CCC_NIDX];
    double yv[LBSC_CCC_NIDX];                  /* the picked outputs at the last at() */
    double x[LBSC_CCC_N];                      /* the state */
    double fgB[LBSC_CCC_N][2 + LBSC_CCC_Q];    /* [f | g | B] */
    double jac[LBSC_CCC_N][LBSC_CCC_N];        /* J_f */
} lbsc_ccc_kernel;

extern const lbsc_problem_ops lbsc_ccc_ops;

#endif
