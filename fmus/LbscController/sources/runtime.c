/* The native controller FMU's runtime (runtime.h): lbsc_fmi/export/runtime.py in C. */
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 199309L
#endif
#include "runtime.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clocks.h"
#include "config.h"
#include "controller.h"
#include "controller_token.h" /* MODEL_IDENTIFIER, LBSC_PROBLEM_OPS and its kernel header */


enum { INSTANTIATED, INITIALIZATION, STEPPING };

struct lbsc_runtime {
    lbsc_native_config cfg;
    unsigned vr0; /* 1 in FMI 3.0: `time` is 0 */
    lbsc_log_fn log;
    void *env;
    int debug, mode, jacobi, initializing, have_initial;
    int n_out; /* 1 input + diagnostics */
    long long decided_step;
    double start_time, time;
    double *y, *u_ref, *outputs, *values, *initial_y, *initial_ref, *constants;
    lbsc_controller *controller;
};

static int report(lbsc_runtime *r, int status, const char *format, ...) {
    char text[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    if (r->log != NULL && (status != LBSC_LOG_OK || r->debug))
        r->log(r->env, status, status == LBSC_LOG_ERROR ? "logStatusError"
                               : status == LBSC_LOG_WARNING ? "logStatusWarning" : "logEvents",
               text);
    return status == LBSC_LOG_ERROR ? -1 : 0;
}

void lbsc_runtime_set_debug_logging(lbsc_runtime *r, int on) { r->debug = on; }
double lbsc_runtime_time(const lbsc_runtime *r) { return r->time; }

void lbsc_runtime_reset(lbsc_runtime *r) {
    const lbsc_native_config *c = &r->cfg;
    lbsc_controller_free(r->controller);
    r->controller = NULL;
    memcpy(r->y, c->initial_outputs, (size_t)c->n_measurements * sizeof(double));
    for (int i = 0; i < c->n_reference_inputs; i++) r->u_ref[i] = 0.0;
    r->outputs[0] = 0.0;
    for (int i = 1; i < r->n_out; i++) r->outputs[i] = NAN;
    for (int i = 0; i < c->n_params; i++) r->values[i] = c->params[i].start;
    r->jacobi = c->jacobi;
    r->mode = INSTANTIATED;
    r->initializing = r->have_initial = 0;
    r->decided_step = -1;
    r->start_time = r->time = 0.0;
}

lbsc_runtime *lbsc_runtime_new(const char *resource_dir, int fmi_version, lbsc_log_fn log,
                               void *env) {
    char path[4096], err[1024];
    lbsc_runtime *r = calloc(1, sizeof *r);
    if (r == NULL) return NULL;
    r->log = log, r->env = env, r->vr0 = fmi_version == 3 ? 1u : 0u;
    if (resource_dir == NULL) {
        report(r, LBSC_LOG_ERROR, "no resource location: the FMU reads its configuration "
                                  "from resources/lbsc_native.txt");
        free(r);
        return NULL;
    }
    snprintf(path, sizeof path, "%s/lbsc_native.txt", resource_dir);
    if (lbsc_config_read(path, &r->cfg, err, sizeof err)) {
        report(r, LBSC_LOG_ERROR, "%s", err);
        free(r);
        return NULL;
    }
    const lbsc_native_config *c = &r->cfg;
    const lbsc_problem_ops *ops = &LBSC_PROBLEM_OPS;
    r->n_out = 1 + c->n_diag;
    const char *wrong = strcmp(c->problem, ops->name) ? "problem"
                        : c->n_measurements != ops->n_outputs ? "measurements"
                        : c->n_constants != ops->n_constants ? "constants"
                        : c->n_error_map != ops->n_channels * ops->n_state ? "error_map"
                        : c->reference == REFERENCE_SIGNAL && c->n_reference_values < 1
                            ? "reference_values" : NULL;
    if (wrong != NULL) {
        report(r, LBSC_LOG_ERROR, "%s: `%s` does not match this binary (problem %s)", path,
               wrong, ops->name);
        lbsc_runtime_free(r);
        return NULL;
    }
    size_t nm = (size_t)c->n_measurements, np = (size_t)(c->n_params ? c->n_params : 1);
    r->y = calloc(nm, sizeof(double)), r->initial_y = calloc(nm, sizeof(double));
    r->u_ref = calloc((size_t)c->n_reference_inputs + 1, sizeof(double));
    r->initial_ref = calloc((size_t)c->n_reference_inputs + 1, sizeof(double));
    r->outputs = calloc((size_t)r->n_out, sizeof(double));
    r->values = calloc(np, sizeof(double));
    r->constants = calloc((size_t)c->n_constants, sizeof(double));
    if (!r->y || !r->initial_y || !r->u_ref || !r->initial_ref || !r->outputs || !r->values ||
        !r->constants) {
        report(r, LBSC_LOG_ERROR, "out of memory");
        lbsc_runtime_free(r);
        return NULL;
    }
    lbsc_runtime_reset(r);
    return r;
}

void lbsc_runtime_free(lbsc_runtime *r) {
    if (r == NULL) return;
    lbsc_controller_free(r->controller);
    free(r->y), free(r->initial_y), free(r->u_ref), free(r->initial_ref), free(r->outputs);
    free(r->values), free(r->constants);
    lbsc_config_free(&r->cfg);
    free(r);
}

/* DesignParameter.problem: what is wrong with value (NULL: nothing). */
static int check_param(lbsc_runtime *r, const lbsc_param *p, double value) {
    if (p->kind == 'B') return 0;
    if (!isfinite(value))
        return report(r, LBSC_LOG_ERROR, "%s: must be finite, got %.17g", p->name, value);
    if (!isnan(p->min) && (value < p->min || (p->min_strict && value == p->min)))
        return report(r, LBSC_LOG_ERROR, "%s: must be %s %.17g, got %.17g", p->name,
                      p->min_strict ? ">" : ">=", p->min, value);
    if (!isnan(p->max) && (value > p->max || (p->max_strict && value == p->max)))
        return report(r, LBSC_LOG_ERROR, "%s: must be %s %.17g, got %.17g", p->name,
                      p->max_strict ? "<" : "<=", p->max, value);
    return 0;
}

/* The controller for the parameters' current values (each role applied). */
static int build_controller(lbsc_runtime *r) {
    const lbsc_native_config *c = &r->cfg;
    lbsc_controller_config k;
    memset(&k, 0, sizeof k);
    memcpy(r->constants, c->constants, (size_t)c->n_constants * sizeof(double));
    k.ops = &LBSC_PROBLEM_OPS, k.constants = r->constants, k.error_map = c->error_map;
    k.measurement_noise = c->noise, k.learn = c->learn, k.input_delay = r->jacobi;
    k.clf_row = 1, k.u_min = c->u_min, k.u_max = c->u_max, k.H = c->H;
    k.K_eps = k.K_eta = NAN;
    double accel = NAN, decel = NAN;
    struct { const char *role; double *real; int *flag; long long *count; } gp[] = {
        {"gp.window", NULL, &k.window, NULL}, {"gp.c_delta", &k.c_delta, NULL, NULL},
        {"gp.signal_variance", &k.signal_variance, NULL, NULL},
        {"gp.length_scale_time", &k.length_scale_time, NULL, NULL},
        {"gp.length_scale_velocity", &k.length_scale_velocity, NULL, NULL},
        {"gp.noise_variance", &k.noise_variance, NULL, NULL},
        {"gp.noise_variance_min", &k.noise_variance_min, NULL, NULL},
        {"gp.length_scale_min", &k.length_scale_min, NULL, NULL},
        {"gp.surprise_refit", NULL, &k.surprise_refit, NULL},
        {"gp.refit_every", NULL, NULL, &k.refit_every},
        {"gp.refit_max_iter", NULL, &k.refit_max_iter, NULL},
        {"gp.sensor_noise_aware", NULL, &k.sensor_noise_aware, NULL},
        {"gp.refit_time_limit", &k.refit_time_limit, NULL, NULL},
        {"gp.refits_per_step", NULL, &k.refits_per_step, NULL},
        {"gp.refit_max_evaluations", NULL, &k.refit_max_evaluations, NULL},
        {"gp.refit_max_line_search", NULL, &k.refit_max_line_search, NULL}};
    for (int i = 0; i < c->n_params; i++) {
        const lbsc_param *p = &c->params[i];
        double v = r->values[i];
        if (check_param(r, p, v)) return -1;
        for (int j = 0; j < p->n_roles; j++) {
            const char *role = p->roles[j];
            int index;
            if (sscanf(role, "constant:%d", &index) == 1 && index >= 0 &&
                index < c->n_constants) {
                r->constants[index] = v;
            } else if (strcmp(role, "K_eps") == 0) {
                k.K_eps = v;
            } else if (strcmp(role, "K_eta") == 0) {
                k.K_eta = v;
            } else if (strcmp(role, "rate_max") == 0) {
                k.has_rate = 1, k.rate_step = v * c->period;
            } else if (strcmp(role, "accel_max") == 0) {
                accel = v;
            } else if (strcmp(role, "decel_max") == 0) {
                decel = v;
            } else if (strcmp(role, "clf_row") == 0) {
                k.clf_row = v != 0.0;
            } else if (strcmp(role, "fixed") == 0) {
                if (v != p->start)
                    return report(r, LBSC_LOG_ERROR,
                                  "%s: the native FMU runs with its exported value %.17g only "
                                  "(this value changes the controller in a way its C code does "
                                  "not recompute); export again with the new value, or with "
                                  "--runtime python", p->name, p->start);
            } else if (strcmp(role, "none") != 0) {
                size_t g = 0;
                while (g < sizeof gp / sizeof gp[0] && strcmp(role, gp[g].role)) g++;
                if (g == sizeof gp / sizeof gp[0])
                    return report(r, LBSC_LOG_ERROR, "%s: unknown role %s", p->name, role);
                if (gp[g].real) *gp[g].real = v;
                if (gp[g].flag) *gp[g].flag = (int)v;
                if (gp[g].count) *gp[g].count = (long long)v;
            }
        }
    }
    if (!isnan(accel)) k.accel_sign[k.n_accel] = 1.0, k.accel_limit[k.n_accel++] = accel;
    if (!isnan(decel)) k.accel_sign[k.n_accel] = -1.0, k.accel_limit[k.n_accel++] = decel;
    char err[1024] = "";
    lbsc_controller_free(r->controller);
    r->controller = lbsc_controller_new(&k, err, sizeof err);
    return r->controller == NULL ? report(r, LBSC_LOG_ERROR, "%s", err) : 0;
}

/* runtime.py ControllerRuntime._decide */
static int decide(lbsc_runtime *r, long long k) {
    const lbsc_native_config *c = &r->cfg;
    double t = r->start_time + (double)k * c->period, u_ref = 0.0;
    if (c->reference == REFERENCE_SIGNAL)
        u_ref = c->reference_values[k < c->n_reference_values ? k : c->n_reference_values - 1];
    else if (c->reference == REFERENCE_FMU)
        u_ref = r->u_ref[0];
    lbsc_decision d;
    char err[1024] = "";
    double w0 = lbsc_wall_seconds(), c0 = lbsc_cpu_seconds();
    if (lbsc_controller_step(r->controller, t, r->y, u_ref, &d, err, sizeof err))
        return report(r, LBSC_LOG_ERROR, "t = %.17g s: %s", t, err);
    double wall = lbsc_wall_seconds() - w0, cpu = lbsc_cpu_seconds() - c0;
    if (!isfinite(d.u))
        return report(r, LBSC_LOG_ERROR, "t = %.17g s: the controller returned a non-finite "
                                         "input %g", t, d.u);
    double *out = r->outputs;
    out[0] = d.u;
    for (int i = 0; i < c->n_diag; i++) {
        int j = c->diag_index[i];
        double v = NAN;
        switch (c->diag_kind[i]) {
        case DIAG_BARRIER: v = d.barrier[j]; break;
        case DIAG_CLF: v = d.clf; break;
        case DIAG_SLACK_SAFETY: v = d.slack_safety; break;
        case DIAG_SLACK_STABILITY: v = d.slack_stability; break;
        case DIAG_RESIDUAL: v = d.safety_residual; break;
        case DIAG_U_REF: v = d.u_ref; break;
        case DIAG_INTERVENTION: v = d.u - d.u_ref; break;
        case DIAG_TRADED: v = d.stability_traded; break;
        case DIAG_MU: v = d.mu[j]; break;
        case DIAG_SIGMA: v = d.sigma[j]; break;
        case DIAG_QP_STATUS: v = d.qp_status; break;
        case DIAG_STEP_TIME: v = wall * 1e6; break;
        case DIAG_STEP_CPU: v = cpu * 1e6; break;
        case DIAG_QP_TIME: v = d.qp_time * 1e6; break;
        }
        out[1 + i] = v;
    }
    r->decided_step = k;
    return 0;
}

/* runtime.py ControllerRuntime._decide_initial: the first decision, taken again from scratch
 * when a watched measurement or a reference input changed since. */
static int decide_initial(lbsc_runtime *r) {
    const lbsc_native_config *c = &r->cfg;
    if (r->have_initial) {
        int same = 1;
        for (int i = 0; i < c->n_measurements; i++)
            if (c->watched[i] && !(r->initial_y[i] == r->y[i])) same = 0;
        for (int i = 0; i < c->n_reference_inputs; i++)
            if (!(r->initial_ref[i] == r->u_ref[i])) same = 0;
        if (same) return 0;
    }
    if (build_controller(r)) return -1;
    memcpy(r->initial_y, r->y, (size_t)c->n_measurements * sizeof(double));
    memcpy(r->initial_ref, r->u_ref, (size_t)c->n_reference_inputs * sizeof(double));
    r->have_initial = 1;
    return decide(r, 0);
}

int lbsc_runtime_setup(lbsc_runtime *r, double start_time) {
    if (!isfinite(start_time)) return report(r, LBSC_LOG_ERROR, "start time %g", start_time);
    r->start_time = r->time = start_time;
    return 0;
}

int lbsc_runtime_enter_initialization(lbsc_runtime *r) {
    r->mode = INITIALIZATION;
    r->initializing = 1, r->have_initial = 0, r->decided_step = -1;
    return 0;
}

int lbsc_runtime_exit_initialization(lbsc_runtime *r) {
    int rc = decide_initial(r);
    r->initializing = 0;
    r->mode = STEPPING;
    return rc;
}

int lbsc_runtime_do_step(lbsc_runtime *r, double current_time, double step_size) {
    double period = r->cfg.period;
    if (!(step_size <= period * (1 + 1e-9)))
        return report(r, LBSC_LOG_ERROR,
                      "communication step %.17g s exceeds the controller's sampling period "
                      "%.17g s; step it with h <= %.17g s", step_size, period, period);
    if (!r->have_initial && decide_initial(r)) return -1;
    double offset = (current_time - r->start_time) / period;
    double k = floor(offset + 0.5);
    if ((long long)k > r->decided_step && fabs(offset - k) <= 1e-6 &&
        decide(r, (long long)k))
        return -1;
    r->time = current_time + step_size;
    r->mode = STEPPING;
    return 0;
}

/* ------------------------------------------------------------------ variables */

enum { V_MEASUREMENT, V_REFERENCE, V_OUTPUT, V_JACOBI, V_PARAM, V_TIME, V_UNKNOWN };

static int classify(const lbsc_runtime *r, unsigned vr, int *index) {
    const lbsc_native_config *c = &r->cfg;
    if (r->vr0 && vr == 0) return V_TIME;
    long long v = (long long)vr - r->vr0;
    long long bounds[] = {c->n_measurements, c->n_reference_inputs, r->n_out, 1, c->n_params};
    for (int kind = 0; kind < 5; kind++) {
        if (v < bounds[kind]) return *index = (int)v, kind;
        v -= bounds[kind];
    }
    return V_UNKNOWN;
}

static char type_of(const lbsc_runtime *r, int kind, int index) {
    if (kind == V_JACOBI) return 'B';
    if (kind == V_PARAM) return r->cfg.params[index].kind;
    if (kind == V_OUTPUT && index > 0) {
        int d = r->cfg.diag_kind[index - 1];
        return d == DIAG_TRADED || d == DIAG_QP_STATUS ? 'I' : 'R';
    }
    return kind == V_UNKNOWN ? '?' : 'R';
}

static int wrong(lbsc_runtime *r, unsigned vr, const char *what) {
    return report(r, LBSC_LOG_ERROR, "value reference %u: %s", vr, what);
}

/* The variable's value as a double (its type checked against `type`). */
static int get(lbsc_runtime *r, unsigned vr, char type, double *value) {
    int index = 0, kind = classify(r, vr, &index);
    if (kind == V_UNKNOWN) return wrong(r, vr, "no such variable");
    char actual = kind == V_TIME ? 'R' : type_of(r, kind, index);
    if (actual != type) return wrong(r, vr, "a variable of another type");
    switch (kind) {
    case V_TIME: *value = r->time; return 0;
    case V_MEASUREMENT: *value = r->y[index]; return 0;
    case V_REFERENCE: *value = r->u_ref[index]; return 0;
    case V_JACOBI: *value = r->jacobi; return 0;
    case V_PARAM: *value = r->values[index]; return 0;
    default: /* an output: in initialization mode a function of the inputs in effect */
        if (r->initializing && decide_initial(r)) return -1;
        *value = r->outputs[index];
        return 0;
    }
}

static int set(lbsc_runtime *r, unsigned vr, char type, double value) {
    int index = 0, kind = classify(r, vr, &index);
    if (kind == V_UNKNOWN) return wrong(r, vr, "no such variable");
    if (kind == V_TIME || kind == V_OUTPUT) return wrong(r, vr, "not settable (an output)");
    if (type_of(r, kind, index) != type) return wrong(r, vr, "a variable of another type");
    if ((kind == V_JACOBI || kind == V_PARAM) && r->mode == STEPPING)
        return wrong(r, vr, "a fixed parameter: settable before the end of initialization only");
    switch (kind) {
    case V_MEASUREMENT: r->y[index] = value; break;
    case V_REFERENCE: r->u_ref[index] = value; break;
    case V_JACOBI: r->jacobi = value != 0.0; break;
    default: r->values[index] = value; break;
    }
    return 0;
}

int lbsc_runtime_get_real(lbsc_runtime *r, unsigned vr, double *value) {
    return get(r, vr, 'R', value);
}
int lbsc_runtime_set_real(lbsc_runtime *r, unsigned vr, double value) {
    return set(r, vr, 'R', value);
}
int lbsc_runtime_get_integer(lbsc_runtime *r, unsigned vr, int *value) {
    double v;
    if (get(r, vr, 'I', &v)) return -1;
    *value = isfinite(v) ? (int)v : 0;
    return 0;
}
int lbsc_runtime_set_integer(lbsc_runtime *r, unsigned vr, int value) {
    return set(r, vr, 'I', (double)value);
}
int lbsc_runtime_get_boolean(lbsc_runtime *r, unsigned vr, int *value) {
    double v;
    if (get(r, vr, 'B', &v)) return -1;
    *value = v != 0.0;
    return 0;
}
int lbsc_runtime_set_boolean(lbsc_runtime *r, unsigned vr, int value) {
    return set(r, vr, 'B', value ? 1.0 : 0.0);
}
