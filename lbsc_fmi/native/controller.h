/* The QP controllers of lbsc-fmi in plain C (no Python): LBSC, LBSC-paper, LBSC-N and the
 * CBF-CLF-QP, for one controlled input (m = 1), on a problem's step kernel
 * (lbsc_fmi/problems/problem_kernel.h). What the native controller FMU runs.
 *
 * It is the compiled core's lean step (lbsc_fmi/control/lbsc.py LbscController._lean_step,
 * with lbsc_fmi/control/learning.py ChannelLearners' compiled path and
 * lbsc_fmi/control/accel.py), operation for operation, over the same C code the compiled
 * core calls through its extension modules: the problem kernel, the GP window
 * (gp_window.c, refit in gp_refit.c) and the scalar QP (scalar_qp.c). So the native FMU's
 * decisions are those of the native master on the compiled core (tests/test_native_fmu.py).
 * Not here: stale link data (the FMU treats its inputs as fresh, as the PythonFMU export
 * does) and the QP's reference path for the calls the closed form does not handle
 * (non-finite rows, overflowing sums): the decision then falls back to the previous input
 * with qp_status FALLBACK (2 if a row is not finite: INVALID_DATA).
 */
#ifndef LBSC_NATIVE_CONTROLLER_H
#define LBSC_NATIVE_CONTROLLER_H

#include <stddef.h>

#include "problem_kernel.h"

#define LBSC_MAX_CHANNELS 8
#define LBSC_MAX_BARRIERS 8

typedef struct {
    const lbsc_problem_ops *ops;
    const double *constants;       /* ops->n_constants: the kernel's init vector */
    const double *error_map;       /* q x n by rows: B^+ (the acceleration rows) */
    const double *measurement_noise; /* n_outputs standard deviations, or NULL */
    int learn;                     /* 0: the nominal CBF-CLF-QP (c_delta 0 in constants) */
    int input_delay;               /* 1: the plant runs each step with the decision before */
    int clf_row;
    double K_eps, K_eta;           /* safety and stability slack weights */
    int has_rate;                  /* the comfort level's input-rate rows */
    double rate_step;              /* input_rate_max * control period */
    int n_accel;                   /* acceleration bounds: 0, 1 or 2 */
    double accel_sign[2], accel_limit[2];
    double u_min, u_max, H;        /* bounds and input cost (m = 1) */
    /* the GP design (lbsc_fmi.scenario.design.GpDesign) */
    int window;
    double c_delta, signal_variance, length_scale_time, length_scale_velocity;
    double noise_variance, noise_variance_min, length_scale_min;
    int surprise_refit, refit_max_iter, sensor_noise_aware;
    long long refit_every;
    double refit_time_limit;       /* <= 0: none */
    int refits_per_step;           /* <= 0: no limit (lbsc_fmi/control/refit_budget.py) */
    int refit_max_evaluations, refit_max_line_search;
} lbsc_controller_config;

typedef struct {
    double u, u_ref;
    double barrier[LBSC_MAX_BARRIERS];
    double clf;
    double slack_safety, slack_stability, safety_residual;
    double mu[LBSC_MAX_CHANNELS], sigma[LBSC_MAX_CHANNELS];
    int qp_status, stability_traded;
    double qp_time;                /* s */
} lbsc_decision;

typedef struct lbsc_controller lbsc_controller;

/* NULL with a message in err for a configuration it cannot run. */
lbsc_controller *lbsc_controller_new(const lbsc_controller_config *config, char *err,
                                     size_t err_len);
void lbsc_controller_free(lbsc_controller *c);
/* The decision at (t, y) with reference input u_ref; 0, or nonzero with a message in err. */
int lbsc_controller_step(lbsc_controller *c, double t, const double *y, double u_ref,
                         lbsc_decision *out, char *err, size_t err_len);

#endif
