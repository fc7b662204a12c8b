/* The ACC problem's per-step constraint assembly in plain C99 (no Python): lbsc_acc_ops
 * implements lbsc_fmi/problems/problem_kernel.h. Used by the Python type
 * lbsc_fmi.problems.acc._ckernel.AccKernel and by the native controller FMU.
 *
 * The constant vector (LBSC_ACC_N_CONSTANTS doubles, in lbsc_acc_ops.constant_names' order):
 *   c_delta, smoothing, margin:h,
 *   mass, drag[0..2], time_headway, brake, desired_speed, alpha1, clf_rate, lead_accel_max,
 *   error_map[0..3] (the channel's row of B^+),
 *   indices[p], indices[v], indices[z], indices[a], indices[z_dot] (where those outputs are
 *   in y; integers), n_outputs (the length of y; an integer,
 *   len(lbsc_fmi.problems.acc.plant.ACC_OUTPUTS) = lbsc_acc_ops.n_outputs for the problem's
 *   own outputs).
 * init's checks are AccKernel's: every constant finite, mass, brake, alpha1, clf_rate > 0,
 * c_delta, smoothing, lead_accel_max and the margin >= 0, each index an integer in
 * 0..n_outputs-1. Its nonzero return is 1 + the position of the constant the message names
 * (the first failing check, in AccKernel's order of checks).
 */
#ifndef LBSC_ACC_KERNEL_H
#define LBSC_ACC_KERNEL_H

#include "problem_kernel.h" /* lbsc_fmi/problems: on the include path */

#define LBSC_ACC_N 4    /* state x = (p, v, z, v0) */
#define LBSC_ACC_Q 1    /* learned channel ego (v') */
#define LBSC_ACC_NB 1   /* barrier h (the braking-distance headway) */
#define LBSC_ACC_NIDX 5 /* the outputs read: p, v, z, a, z_dot */

/* positions in the constant vector */
enum {
    LBSC_ACC_C_DELTA,
    LBSC_ACC_SMOOTHING,
    LBSC_ACC_MARGIN, /* LBSC_ACC_NB of them */
    LBSC_ACC_MASS = LBSC_ACC_MARGIN + LBSC_ACC_NB,
    LBSC_ACC_DRAG, /* 3 */
    LBSC_ACC_TIME_HEADWAY = LBSC_ACC_DRAG + 3,
    LBSC_ACC_BRAKE,
    LBSC_ACC_DESIRED_SPEED,
    LBSC_ACC_ALPHA1,
    LBSC_ACC_CLF_RATE,
    LBSC_ACC_LEAD_ACCEL_MAX,
    LBSC_ACC_ERROR_MAP, /* LBSC_ACC_N */
    LBSC_ACC_INDICES = LBSC_ACC_ERROR_MAP + LBSC_ACC_N, /* LBSC_ACC_NIDX */
    LBSC_ACC_N_OUTPUTS = LBSC_ACC_INDICES + LBSC_ACC_NIDX,
    LBSC_ACC_N_CONSTANTS
};

typedef struct {
    double mass, g1, f0, f1, f2, t_h, brake, vd, alpha1, rate, w_max;
    double c_delta, smoothing, margin[LBSC_ACC_NB], error_map[LBSC_ACC_N];
    long long n_y, idx[LBSC_ACC_NIDX];
    double yv[LBSC_ACC_NIDX];               /* the picked outputs at the last at() */
    double x[LBSC_ACC_N];                   /* the state */
    double fgB[LBSC_ACC_N][2 + LBSC_ACC_Q]; /* [f | g | B] */
    double jac[LBSC_ACC_N][LBSC_ACC_N];     /* J_f */
} lbsc_acc_kernel;

extern const lbsc_problem_ops lbsc_acc_ops;

#endif
