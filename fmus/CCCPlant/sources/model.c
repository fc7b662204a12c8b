/*
 * CCCPlant model core: equations, fixed-step RK4 co-simulation stepping, variable access,
 * life-cycle checks and FMU-state serialization. Shared by fmi2Functions.c and
 * fmi3Functions.c. See model.h and fmus/README.md.
 */
#include "model.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* ------------------------------------------------------------------------------------------
 * Variable table
 * ---------------------------------------------------------------------------------------- */

static const char *const PARAM_NAMES[CCC_N_PARAMS] = {
    "M",    "g",    "k_b",  "k_p",  "f0",   "f1",         "f2",         "v_max",     "c_a",
    "c_d",  "B_st", "B_go", "ov_slope", "car_length", "p0_1", "p0_2", "p0_3",  "p0_4",
    "p0_5", "v0_1", "v0_2", "v0_3", "v0_4", "v0_5", "internal_step"};

/* Start values: paper Table I and Sec. V-A as SPEC reads them (PlantParameters). */
static const double PARAM_START[CCC_N_PARAMS] = {
    1650.0,       /* M [kg] */
    9.81,         /* g [m/s2] */
    30.0,         /* k_b [N.s/m] */
    2000.0,       /* k_p [N.s/m] */
    0.1,          /* f0 [N] */
    5.0,          /* f1 [N.s/m] */
    0.25,         /* f2 [N.s2/m2] */
    40.0,         /* v_max [m/s] */
    0.3,          /* c_a [1] */
    0.3,          /* c_d [1] */
    25.0,         /* B_st [m] */
    100.0,        /* B_go [m] */
    40.0 / 75.0,  /* ov_slope [1/s] = v_max / (B_go - B_st) */
    0.0,          /* car_length [m] */
    240.0, 180.0, 120.0, 60.0, 0.0, /* p0_1 .. p0_5 [m] */
    18.0,  18.0,  18.0,  18.0, 18.0, /* v0_1 .. v0_5 [m/s] */
    1e-3          /* internal_step [s] */
};

static const char *const INPUT_NAMES[CCC_N_INPUTS] = {"u4", "a1_cmd", "f_roll", "g_dtheta"};
static const double INPUT_START[CCC_N_INPUTS] = {0.0, 0.0, 0.015, 0.0};

static const char *const OUTPUT_NAMES[21] = {
    "p1", "p2", "p3", "p4", "p5", "v1", "v2", "v3", "v4", "v5", "a1",
    "a2", "a3", "a4", "a5", "F1", "F2", "F3", "F4", "F5", "headway"};

static const char *const DERIVATIVE_NAMES[CCC_N_STATES] = {
    "der(p1)", "der(p2)", "der(p3)", "der(p4)", "der(p5)",
    "der(v1)", "der(v2)", "der(v3)", "der(v4)", "der(v5)"};

const char *ccc_variable_name(uint32_t vr) {
    if (vr == CCC_VR_TIME) return "time";
    if (vr >= CCC_VR_PARAM0 && vr < CCC_VR_PARAM0 + CCC_N_PARAMS)
        return PARAM_NAMES[vr - CCC_VR_PARAM0];
    if (vr >= CCC_VR_INPUT0 && vr < CCC_VR_INPUT0 + CCC_N_INPUTS)
        return INPUT_NAMES[vr - CCC_VR_INPUT0];
    if (vr >= CCC_VR_P1 && vr <= CCC_VR_HEADWAY) return OUTPUT_NAMES[vr - CCC_VR_P1];
    if (vr >= CCC_VR_DER_P1 && vr < CCC_VR_DER_P1 + CCC_N_STATES)
        return DERIVATIVE_NAMES[vr - CCC_VR_DER_P1];
    return NULL;
}

/* ------------------------------------------------------------------------------------------
 * Logging
 * ---------------------------------------------------------------------------------------- */

void ccc_log(const CCCLogger *logger, CCCStatus status, const char *category,
             const char *format, ...) {
    char message[1024];
    va_list args;
    if (logger == NULL || logger->function == NULL) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    logger->function(logger->context, status, category, message);
}

#define LOG_ERROR(lg, ...) ccc_log((lg), CCC_ERROR, "logStatusError", __VA_ARGS__)
#define LOG_DISCARD(lg, ...) ccc_log((lg), CCC_DISCARD, "logStatusDiscard", __VA_ARGS__)

/* ------------------------------------------------------------------------------------------
 * Equations
 * ---------------------------------------------------------------------------------------- */

static double saturate(double value, double lo, double hi) {
    if (value < lo) return lo;
    if (value > hi) return hi;
    return value; /* NaN passes through and is detected by the callers */
}

/* Optimal-velocity law (paper eq. 21). */
static double optimal_velocity(const double par[], double headway) {
    if (headway <= par[CCC_P_B_ST]) return 0.0;
    if (headway >= par[CCC_P_B_GO]) return par[CCC_P_V_MAX];
    return par[CCC_P_OV_SLOPE] * (headway - par[CCC_P_B_ST]);
}

/* Applied (saturated) wheel forces F[5] and accelerations a[5] at state x and inputs u. */
static void evaluate(const double par[], const double u[], const double x[], double force[],
                     double accel[]) {
    const double M = par[CCC_P_M];
    const double g = par[CCC_P_G];
    const double lo = -par[CCC_P_C_D] * M * g;
    const double hi = par[CCC_P_C_A] * M * g;
    const double rolling = u[CCC_U_F_ROLL] * M * g;
    const double g_dtheta = u[CCC_U_G_DTHETA];
    const double *p = x;
    const double *v = x + CCC_N_CARS;
    double resistance[CCC_N_CARS];
    double raw[CCC_N_CARS];
    int i;

    for (i = 0; i < CCC_N_CARS; i++) {
        resistance[i] = par[CCC_P_F0] + par[CCC_P_F1] * v[i] + par[CCC_P_F2] * v[i] * v[i];
    }
    /* Car 1: the force that realizes the commanded acceleration. */
    raw[0] = M * (u[CCC_U_A1_CMD] - g_dtheta) + resistance[0] + rolling;
    for (i = 1; i < CCC_N_CARS; i++) {
        if (i == 3) {
            raw[i] = u[CCC_U_U4]; /* car 4: the autonomous car's wheel force */
        } else {
            /* Cars 2, 3, 5: human drivers (paper eq. 20). */
            const double headway = p[i - 1] - p[i] - par[CCC_P_CAR_LENGTH];
            raw[i] = par[CCC_P_K_B] * (optimal_velocity(par, headway) - v[i]) +
                     par[CCC_P_K_P] * (v[i - 1] - v[i]);
        }
    }
    for (i = 0; i < CCC_N_CARS; i++) {
        force[i] = saturate(raw[i], lo, hi);
        accel[i] = (-resistance[i] - rolling) / M + g_dtheta + force[i] / M;
    }
    /* An unsaturated lead-car command is realized exactly (the formula above equals
     * a1_cmd algebraically; this removes its rounding). */
    if (force[0] == raw[0]) accel[0] = u[CCC_U_A1_CMD];
}

void ccc_derivatives(const double par[], const double u[], const double x[], double dx[]) {
    double force[CCC_N_CARS];
    double accel[CCC_N_CARS];
    int i;
    evaluate(par, u, x, force, accel);
    for (i = 0; i < CCC_N_CARS; i++) {
        dx[i] = x[CCC_N_CARS + i];
        dx[CCC_N_CARS + i] = accel[i];
    }
}

/* One classical Runge-Kutta step of size h with the inputs held constant. */
static void rk4_step(const double par[], const double u[], double x[], double h) {
    double k1[CCC_N_STATES], k2[CCC_N_STATES], k3[CCC_N_STATES], k4[CCC_N_STATES];
    double tmp[CCC_N_STATES];
    int j;
    ccc_derivatives(par, u, x, k1);
    for (j = 0; j < CCC_N_STATES; j++) tmp[j] = x[j] + 0.5 * h * k1[j];
    ccc_derivatives(par, u, tmp, k2);
    for (j = 0; j < CCC_N_STATES; j++) tmp[j] = x[j] + 0.5 * h * k2[j];
    ccc_derivatives(par, u, tmp, k3);
    for (j = 0; j < CCC_N_STATES; j++) tmp[j] = x[j] + h * k3[j];
    ccc_derivatives(par, u, tmp, k4);
    for (j = 0; j < CCC_N_STATES; j++) {
        x[j] += (h / 6.0) * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
    }
}

static int all_finite(const double values[], size_t n) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (!isfinite(values[i])) return 0;
    }
    return 1;
}

/* Index of the first non-finite entry, or -1. */
static int first_non_finite(const double values[], size_t n) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (!isfinite(values[i])) return (int)i;
    }
    return -1;
}

static void states_from_parameters(CCCModel *m) {
    int i;
    for (i = 0; i < CCC_N_CARS; i++) {
        m->x[i] = m->par[CCC_P_P0_1 + i];
        m->x[CCC_N_CARS + i] = m->par[CCC_P_V0_1 + i];
    }
}

static const char *state_name(int j) { return OUTPUT_NAMES[j]; /* p1..p5, v1..v5 */ }

/* ------------------------------------------------------------------------------------------
 * Life cycle
 * ---------------------------------------------------------------------------------------- */

void ccc_reset(CCCModel *m, CCCInterface interface_type) {
    memset(m, 0, sizeof *m);
    memcpy(m->par, PARAM_START, sizeof m->par);
    memcpy(m->u, INPUT_START, sizeof m->u);
    states_from_parameters(m);
    m->time = 0.0;
    m->t_anchor = 0.0;
    m->h_anchor = 0.0;
    m->n_anchor = 0;
    m->mode = CCC_MODE_INSTANTIATED;
    m->interface_type = interface_type;
}

static const char *mode_name(int mode) {
    switch (mode) {
    case CCC_MODE_INSTANTIATED: return "Instantiated";
    case CCC_MODE_INITIALIZATION: return "Initialization Mode";
    case CCC_MODE_EVENT: return "Event Mode";
    case CCC_MODE_CONTINUOUS_TIME: return "Continuous-Time Mode";
    case CCC_MODE_STEP: return "Step Mode";
    case CCC_MODE_TERMINATED: return "Terminated";
    default: return "an unknown mode";
    }
}

CCCStatus ccc_require_mode(const CCCModel *m, const CCCLogger *lg, int allowed,
                           const char *function_name) {
    if (m->mode & allowed) return CCC_OK;
    LOG_ERROR(lg, "%s must not be called in %s.", function_name, mode_name(m->mode));
    return CCC_ERROR;
}

CCCStatus ccc_setup_experiment(CCCModel *m, const CCCLogger *lg, double start_time) {
    if (ccc_require_mode(m, lg, CCC_MODE_INSTANTIATED | CCC_MODE_INITIALIZATION,
                         "setupExperiment") != CCC_OK)
        return CCC_ERROR;
    if (!isfinite(start_time)) {
        LOG_ERROR(lg, "The start time must be finite, got %g.", start_time);
        return CCC_ERROR;
    }
    m->time = start_time;
    m->t_anchor = start_time;
    m->h_anchor = 0.0;
    m->n_anchor = 0;
    return CCC_OK;
}

CCCStatus ccc_enter_initialization_mode(CCCModel *m, const CCCLogger *lg) {
    if (ccc_require_mode(m, lg, CCC_MODE_INSTANTIATED, "enterInitializationMode") != CCC_OK)
        return CCC_ERROR;
    m->mode = CCC_MODE_INITIALIZATION;
    return CCC_OK;
}

CCCStatus ccc_exit_initialization_mode(CCCModel *m, const CCCLogger *lg, int event_mode_used) {
    double dx[CCC_N_STATES];
    int bad;
    if (ccc_require_mode(m, lg, CCC_MODE_INITIALIZATION, "exitInitializationMode") != CCC_OK)
        return CCC_ERROR;
    states_from_parameters(m);
    ccc_derivatives(m->par, m->u, m->x, dx);
    bad = first_non_finite(dx, CCC_N_STATES);
    if (bad >= 0) {
        LOG_ERROR(lg,
                  "exitInitializationMode: the initial %s is not finite (%g); check the "
                  "parameters and inputs.",
                  DERIVATIVE_NAMES[bad], dx[bad]);
        return CCC_ERROR;
    }
    m->t_anchor = m->time;
    m->h_anchor = 0.0;
    m->n_anchor = 0;
    if (m->interface_type == CCC_MODEL_EXCHANGE || event_mode_used) {
        m->mode = CCC_MODE_EVENT;
    } else {
        m->mode = CCC_MODE_STEP;
    }
    return CCC_OK;
}

CCCStatus ccc_terminate(CCCModel *m, const CCCLogger *lg) {
    if (ccc_require_mode(m, lg,
                         CCC_MODE_INITIALIZATION | CCC_MODE_EVENT | CCC_MODE_CONTINUOUS_TIME |
                             CCC_MODE_STEP | CCC_MODE_TERMINATED,
                         "terminate") != CCC_OK)
        return CCC_ERROR;
    m->mode = CCC_MODE_TERMINATED;
    return CCC_OK;
}

/* ------------------------------------------------------------------------------------------
 * Variable access
 * ---------------------------------------------------------------------------------------- */

CCCStatus ccc_get_real(const CCCModel *m, const CCCLogger *lg, const uint32_t vr[], size_t nvr,
                       double value[]) {
    double force[CCC_N_CARS];
    double accel[CCC_N_CARS];
    int evaluated = 0;
    size_t k;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        LOG_ERROR(lg, "getReal/getFloat64: NULL argument.");
        return CCC_ERROR;
    }
    for (k = 0; k < nvr; k++) {
        const uint32_t r = vr[k];
        if (r == CCC_VR_TIME) {
            value[k] = m->time;
        } else if (r >= CCC_VR_PARAM0 && r < CCC_VR_PARAM0 + CCC_N_PARAMS) {
            value[k] = m->par[r - CCC_VR_PARAM0];
        } else if (r >= CCC_VR_INPUT0 && r < CCC_VR_INPUT0 + CCC_N_INPUTS) {
            value[k] = m->u[r - CCC_VR_INPUT0];
        } else if (r >= CCC_VR_P1 && r < CCC_VR_P1 + CCC_N_STATES) {
            value[k] = m->x[r - CCC_VR_P1];
        } else if (r == CCC_VR_HEADWAY) {
            value[k] = m->x[2] - m->x[3] - m->par[CCC_P_CAR_LENGTH];
        } else if (r >= CCC_VR_DER_P1 && r < CCC_VR_DER_P1 + CCC_N_CARS) {
            value[k] = m->x[CCC_N_CARS + (r - CCC_VR_DER_P1)];
        } else if ((r >= CCC_VR_A1 && r < CCC_VR_A1 + 2 * CCC_N_CARS) ||
                   (r >= CCC_VR_DER_V1 && r < CCC_VR_DER_V1 + CCC_N_CARS)) {
            if (!evaluated) {
                evaluate(m->par, m->u, m->x, force, accel);
                evaluated = 1;
            }
            if (r >= CCC_VR_DER_V1) {
                value[k] = accel[r - CCC_VR_DER_V1];
            } else if (r < CCC_VR_FORCE1) {
                value[k] = accel[r - CCC_VR_A1];
            } else {
                value[k] = force[r - CCC_VR_FORCE1];
            }
        } else {
            LOG_ERROR(lg, "getReal/getFloat64: unknown value reference %u.", (unsigned)r);
            return CCC_ERROR;
        }
    }
    return CCC_OK;
}

static CCCStatus check_parameter_value(const CCCLogger *lg, int index, double v) {
    const char *name = PARAM_NAMES[index];
    if ((index == CCC_P_M || index == CCC_P_INTERNAL_STEP) && !(v > 0.0)) {
        LOG_ERROR(lg, "Parameter %s must be > 0, got %.17g; the value was not set.", name, v);
        return CCC_ERROR;
    }
    if ((index == CCC_P_C_A || index == CCC_P_C_D) && !(v >= 0.0)) {
        LOG_ERROR(lg, "Parameter %s must be >= 0, got %.17g; the value was not set.", name, v);
        return CCC_ERROR;
    }
    return CCC_OK;
}

CCCStatus ccc_set_real(CCCModel *m, const CCCLogger *lg, const uint32_t vr[], size_t nvr,
                       const double value[]) {
    size_t k;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        LOG_ERROR(lg, "setReal/setFloat64: NULL argument.");
        return CCC_ERROR;
    }
    /* Check everything first: a refused call changes nothing. */
    for (k = 0; k < nvr; k++) {
        const uint32_t r = vr[k];
        const char *name = ccc_variable_name(r);
        if (name == NULL) {
            LOG_ERROR(lg, "setReal/setFloat64: unknown value reference %u.", (unsigned)r);
            return CCC_ERROR;
        }
        if (r >= CCC_VR_PARAM0 && r < CCC_VR_PARAM0 + CCC_N_PARAMS) {
            if (!(m->mode & (CCC_MODE_INSTANTIATED | CCC_MODE_INITIALIZATION))) {
                LOG_ERROR(lg,
                          "Parameter %s has variability \"fixed\": it can only be set before "
                          "the end of initialization (the FMU is in %s).",
                          name, mode_name(m->mode));
                return CCC_ERROR;
            }
        } else if (r >= CCC_VR_INPUT0 && r < CCC_VR_INPUT0 + CCC_N_INPUTS) {
            if (m->mode == CCC_MODE_TERMINATED) {
                LOG_ERROR(lg, "Input %s cannot be set after terminate.", name);
                return CCC_ERROR;
            }
        } else {
            LOG_ERROR(lg, "Variable %s (value reference %u) is not an input or parameter and "
                          "cannot be set.",
                      name, (unsigned)r);
            return CCC_ERROR;
        }
        if (!isfinite(value[k])) {
            LOG_ERROR(lg, "Non-finite value %g for %s refused; the variable keeps its value.",
                      value[k], name);
            return CCC_ERROR;
        }
        if (r < CCC_VR_INPUT0 &&
            check_parameter_value(lg, (int)(r - CCC_VR_PARAM0), value[k]) != CCC_OK)
            return CCC_ERROR;
    }
    for (k = 0; k < nvr; k++) {
        const uint32_t r = vr[k];
        if (r < CCC_VR_INPUT0) {
            m->par[r - CCC_VR_PARAM0] = value[k];
        } else {
            m->u[r - CCC_VR_INPUT0] = value[k];
        }
    }
    if (m->mode & (CCC_MODE_INSTANTIATED | CCC_MODE_INITIALIZATION)) states_from_parameters(m);
    return CCC_OK;
}

/* ------------------------------------------------------------------------------------------
 * Model exchange
 * ---------------------------------------------------------------------------------------- */

static CCCStatus check_nx(const CCCLogger *lg, size_t n, size_t expected, const char *what) {
    if (n != expected) {
        LOG_ERROR(lg, "%s: expected %u values, got %u.", what, (unsigned)expected, (unsigned)n);
        return CCC_ERROR;
    }
    return CCC_OK;
}

CCCStatus ccc_set_time(CCCModel *m, const CCCLogger *lg, double time) {
    if (ccc_require_mode(m, lg, CCC_MODE_EVENT | CCC_MODE_CONTINUOUS_TIME, "setTime") != CCC_OK)
        return CCC_ERROR;
    if (!isfinite(time)) {
        LOG_ERROR(lg, "setTime: non-finite time %g refused.", time);
        return CCC_ERROR;
    }
    m->time = time;
    return CCC_OK;
}

CCCStatus ccc_set_continuous_states(CCCModel *m, const CCCLogger *lg, const double x[],
                                    size_t nx) {
    int bad;
    if (ccc_require_mode(m, lg, CCC_MODE_EVENT | CCC_MODE_CONTINUOUS_TIME,
                         "setContinuousStates") != CCC_OK)
        return CCC_ERROR;
    if (check_nx(lg, nx, CCC_N_STATES, "setContinuousStates") != CCC_OK) return CCC_ERROR;
    if (x == NULL) {
        LOG_ERROR(lg, "setContinuousStates: NULL argument.");
        return CCC_ERROR;
    }
    bad = first_non_finite(x, CCC_N_STATES);
    if (bad >= 0) {
        LOG_ERROR(lg, "setContinuousStates: non-finite %s = %g refused.", state_name(bad),
                  x[bad]);
        return CCC_ERROR;
    }
    memcpy(m->x, x, sizeof m->x);
    return CCC_OK;
}

CCCStatus ccc_get_continuous_states(const CCCModel *m, const CCCLogger *lg, double x[],
                                    size_t nx) {
    if (check_nx(lg, nx, CCC_N_STATES, "getContinuousStates") != CCC_OK) return CCC_ERROR;
    if (x == NULL) {
        LOG_ERROR(lg, "getContinuousStates: NULL argument.");
        return CCC_ERROR;
    }
    memcpy(x, m->x, sizeof m->x);
    return CCC_OK;
}

CCCStatus ccc_get_derivatives(const CCCModel *m, const CCCLogger *lg, double dx[], size_t nx) {
    int bad;
    if (check_nx(lg, nx, CCC_N_STATES, "getDerivatives") != CCC_OK) return CCC_ERROR;
    if (dx == NULL) {
        LOG_ERROR(lg, "getDerivatives: NULL argument.");
        return CCC_ERROR;
    }
    ccc_derivatives(m->par, m->u, m->x, dx);
    bad = first_non_finite(dx, CCC_N_STATES);
    if (bad >= 0) {
        LOG_ERROR(lg, "getDerivatives: %s is not finite (%g) at t = %.17g.",
                  DERIVATIVE_NAMES[bad], dx[bad], m->time);
        return CCC_ERROR;
    }
    return CCC_OK;
}

CCCStatus ccc_get_nominals(const CCCModel *m, const CCCLogger *lg, double nominals[],
                           size_t nx) {
    size_t j;
    (void)m;
    if (check_nx(lg, nx, CCC_N_STATES, "getNominalsOfContinuousStates") != CCC_OK)
        return CCC_ERROR;
    if (nominals == NULL) {
        LOG_ERROR(lg, "getNominalsOfContinuousStates: NULL argument.");
        return CCC_ERROR;
    }
    for (j = 0; j < nx; j++) nominals[j] = 1.0;
    return CCC_OK;
}

CCCStatus ccc_get_event_indicators(const CCCModel *m, const CCCLogger *lg, double z[],
                                   size_t nz) {
    (void)m;
    (void)z;
    return check_nx(lg, nz, CCC_N_EVENT_INDICATORS, "getEventIndicators");
}

/* ------------------------------------------------------------------------------------------
 * Co-simulation
 * ---------------------------------------------------------------------------------------- */

/* Two step sizes are "the same" when they differ only by the rounding of a master that
 * computes h = t_{n+1} - t_n from exact grid times (a few ulps of |t| + |h|). */
static int same_step_size(double h, double h_anchor, double t) {
    if (!(h_anchor > 0.0)) return 0;
    return fabs(h - h_anchor) <= 4.0 * DBL_EPSILON * (fabs(t) + fabs(h));
}

CCCStatus ccc_do_step(CCCModel *m, const CCCLogger *lg, double current_communication_point,
                      double communication_step_size) {
    const double tc = current_communication_point;
    const double H = communication_step_size;
    double x_saved[CCC_N_STATES];
    double dx[CCC_N_STATES];
    double ratio, h;
    uint64_t n, i;
    int bad;

    if (ccc_require_mode(m, lg, CCC_MODE_STEP, "doStep") != CCC_OK) return CCC_ERROR;
    if (!isfinite(tc) || !isfinite(H) || !(H > 0.0)) {
        LOG_ERROR(lg,
                  "doStep refused: currentCommunicationPoint (%.17g) must be finite and "
                  "communicationStepSize (%.17g) finite and > 0.",
                  tc, H);
        return CCC_ERROR;
    }
    if (fabs(tc - m->time) > 1e-9 * fmax(1.0, fabs(m->time))) {
        LOG_ERROR(lg,
                  "doStep refused: currentCommunicationPoint %.17g differs from the FMU's "
                  "time %.17g (tolerance 1e-9*max(1,|t|)); the FMU stays at t = %.17g.",
                  tc, m->time, m->time);
        return CCC_ERROR;
    }
    ratio = H / m->par[CCC_P_INTERNAL_STEP];
    if (!(ratio <= 1e9)) {
        LOG_ERROR(lg,
                  "doStep refused: communicationStepSize %.17g needs more than 1e9 sub-steps "
                  "of internal_step %.17g.",
                  H, m->par[CCC_P_INTERNAL_STEP]);
        return CCC_ERROR;
    }
    n = (uint64_t)ceil(ratio - 1e-9);
    if (n < 1) n = 1;
    h = H / (double)n;

    memcpy(x_saved, m->x, sizeof x_saved);
    for (i = 0; i < n; i++) rk4_step(m->par, m->u, m->x, h);
    ccc_derivatives(m->par, m->u, m->x, dx);
    if (!all_finite(m->x, CCC_N_STATES) || !all_finite(dx, CCC_N_STATES)) {
        bad = first_non_finite(m->x, CCC_N_STATES);
        if (bad >= 0) {
            LOG_DISCARD(lg,
                        "doStep from t = %.17g with h = %.17g: state %s became non-finite (%g); "
                        "the step is rejected and the state kept at t = %.17g.",
                        tc, H, state_name(bad), m->x[bad], m->time);
        } else {
            bad = first_non_finite(dx, CCC_N_STATES);
            LOG_DISCARD(lg,
                        "doStep from t = %.17g with h = %.17g: %s became non-finite (%g); the "
                        "step is rejected and the state kept at t = %.17g.",
                        tc, H, DERIVATIVE_NAMES[bad], dx[bad], m->time);
        }
        /* Discard, not Error: the step is not taken, the instance stays usable at t (the
         * master may retry with other inputs or a smaller step; lastSuccessfulTime = t). */
        memcpy(m->x, x_saved, sizeof x_saved);
        return CCC_DISCARD;
    }

    /* Drift-free time: t = t_anchor + n * h over a run of equal steps. */
    if (!same_step_size(H, m->h_anchor, m->time)) {
        m->t_anchor = m->time;
        m->h_anchor = H;
        m->n_anchor = 0;
    }
    m->n_anchor += 1;
    m->time = m->t_anchor + (double)m->n_anchor * m->h_anchor;
    return CCC_OK;
}

/* ------------------------------------------------------------------------------------------
 * FMU state serialization
 * ---------------------------------------------------------------------------------------- */

#define CCC_STATE_MAGIC "CCCPlant-state\0" /* 16 bytes with the terminator */
#define CCC_STATE_LAYOUT 1u
#define CCC_TOKEN_BYTES 64

typedef struct {
    char magic[16];
    uint32_t layout;
    uint32_t model_size;
    char token[CCC_TOKEN_BYTES];
} CCCStateHeader;

size_t ccc_serialized_size(void) { return sizeof(CCCStateHeader) + sizeof(CCCModel); }

void ccc_serialize(const CCCModel *m, const char *token, unsigned char *buffer) {
    CCCStateHeader header;
    memset(&header, 0, sizeof header);
    memcpy(header.magic, CCC_STATE_MAGIC, sizeof header.magic);
    header.layout = CCC_STATE_LAYOUT;
    header.model_size = (uint32_t)sizeof(CCCModel);
    strncpy(header.token, token, CCC_TOKEN_BYTES - 1);
    memcpy(buffer, &header, sizeof header);
    memcpy(buffer + sizeof header, m, sizeof *m);
}

static int valid_mode(int mode) {
    return mode == CCC_MODE_INSTANTIATED || mode == CCC_MODE_INITIALIZATION ||
           mode == CCC_MODE_EVENT || mode == CCC_MODE_CONTINUOUS_TIME ||
           mode == CCC_MODE_STEP || mode == CCC_MODE_TERMINATED;
}

CCCStatus ccc_deserialize(CCCModel *m, const CCCLogger *lg, const char *token,
                          const unsigned char *buffer, size_t size) {
    CCCStateHeader header;
    CCCModel candidate;
    char expected_token[CCC_TOKEN_BYTES];
    int j;
    if (buffer == NULL || size != ccc_serialized_size()) {
        LOG_ERROR(lg, "deserializeFMUState: expected %u bytes, got %u.",
                  (unsigned)ccc_serialized_size(), (unsigned)size);
        return CCC_ERROR;
    }
    memcpy(&header, buffer, sizeof header);
    memset(expected_token, 0, sizeof expected_token);
    strncpy(expected_token, token, CCC_TOKEN_BYTES - 1);
    if (memcmp(header.magic, CCC_STATE_MAGIC, sizeof header.magic) != 0 ||
        header.layout != CCC_STATE_LAYOUT || header.model_size != sizeof(CCCModel)) {
        LOG_ERROR(lg, "deserializeFMUState: the bytes are not a CCCPlant FMU state.");
        return CCC_ERROR;
    }
    if (memcmp(header.token, expected_token, CCC_TOKEN_BYTES) != 0) {
        LOG_ERROR(lg, "deserializeFMUState: the state was saved by a different build of "
                      "CCCPlant (instantiation token mismatch).");
        return CCC_ERROR;
    }
    memcpy(&candidate, buffer + sizeof header, sizeof candidate);
    if (!valid_mode(candidate.mode) ||
        (candidate.interface_type != CCC_MODEL_EXCHANGE &&
         candidate.interface_type != CCC_CO_SIMULATION) ||
        !all_finite(candidate.par, CCC_N_PARAMS) || !all_finite(candidate.u, CCC_N_INPUTS) ||
        !all_finite(candidate.x, CCC_N_STATES) || !isfinite(candidate.time) ||
        !isfinite(candidate.t_anchor) || !isfinite(candidate.h_anchor)) {
        LOG_ERROR(lg, "deserializeFMUState: the state is corrupt.");
        return CCC_ERROR;
    }
    for (j = 0; j < CCC_N_PARAMS; j++) {
        if (check_parameter_value(lg, j, candidate.par[j]) != CCC_OK) return CCC_ERROR;
    }
    *m = candidate;
    return CCC_OK;
}
