/* The QP controllers in plain C: see controller.h. Each block names the Python it follows. */
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif
#if !defined(_WIN32) && !defined(_POSIX_C_SOURCE)
#define _POSIX_C_SOURCE 199309L
#endif
#include "controller.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "clocks.h"
#include "gp_window.h"
#include "scalar_qp.h"
#include "window_codes.h"


enum { REFIT_FIRST_FULL_ = 1, REFIT_SURPRISE_ = 2, REFIT_SCHEDULE_DUE_ = 4 };
enum { STATUS_OPTIMAL = 0, STATUS_FALLBACK = 1, STATUS_INVALID_DATA = 2 };
#define MAX_ROWS (LBSC_MAX_BARRIERS + 2 + 2 * LBSC_MAX_CHANNELS + 1)

struct lbsc_controller {
    lbsc_controller_config cfg;
    void *kernel;
    lbsc_scalar_qp *qp;
    unsigned long long stability_bit;
    int q, nb, learners_ready;
    lbsc_window windows[LBSC_MAX_CHANNELS];
    int windows_made[LBSC_MAX_CHANNELS];
    double bounds[LBSC_MAX_CHANNELS][6]; /* refit bounds per channel (the noise floor's) */
    double u_prev, u_applied;
    long long n_surprises;
    /* RefitBudget: channels owed a refit, the step's reserved tokens and free ones (bits) */
    unsigned owed, reserved;
    int free_tokens;
};

static void message(char *err, size_t len, const char *format, ...) {
    if (err == NULL || len == 0) return;
    va_list args;
    va_start(args, format);
    vsnprintf(err, len, format, args);
    va_end(args);
}

/* PriorityQP's groups as LbscController._build_qp makes them: safety, the comfort level
 * (input rate, acceleration; weight sqrt(K_eps K_eta)) as strict levels, stability. */
static int build_qp(lbsc_controller *c, char *err, size_t len) {
    const lbsc_controller_config *k = &c->cfg;
    double weights[4];
    long prio[4];
    int ng = 0, comfort = (k->has_rate ? 1 : 0) + (k->n_accel > 0 ? 1 : 0);
    weights[ng] = k->K_eps, prio[ng++] = 0;
    double w = sqrt(k->K_eps * k->K_eta);
    for (int j = 0; j < comfort; j++) weights[ng] = w, prio[ng++] = 1;
    if (k->clf_row) weights[ng] = k->K_eta, prio[ng++] = comfort ? 2 : 1;
    if (comfort)
        c->stability_bit = k->clf_row ? 1ULL << (1 + comfort) : 0;
    else
        c->stability_bit = k->clf_row ? 1ULL << 1 : 0;
    c->qp = lbsc_scalar_qp_build(ng, weights, comfort ? prio : NULL, k->u_min, k->u_max, k->H,
                                 1e-7, err, len);
    return c->qp == NULL ? -1 : 0;
}

lbsc_controller *lbsc_controller_new(const lbsc_controller_config *config, char *err,
                                     size_t err_len) {
    const lbsc_problem_ops *ops = config->ops;
    if (ops->n_channels > LBSC_MAX_CHANNELS || ops->n_barriers > LBSC_MAX_BARRIERS) {
        message(err, err_len, "problem %s: more channels or barriers than supported", ops->name);
        return NULL;
    }
    for (const char *label = NULL;;) {
        if (!(isfinite(config->K_eps) && config->K_eps > 0)) label = "K_eps";
        else if (!(isfinite(config->K_eta) && config->K_eta > 0)) label = "K_eta";
        if (label != NULL) {
            message(err, err_len, "%s: slack weight must be finite and > 0", label);
            return NULL;
        }
        break;
    }
    lbsc_controller *c = calloc(1, sizeof *c);
    if (c == NULL) {
        message(err, err_len, "out of memory");
        return NULL;
    }
    c->cfg = *config;
    c->q = ops->n_channels;
    c->nb = ops->n_barriers;
    c->kernel = calloc(1, ops->size);
    if (c->kernel == NULL || ops->init(c->kernel, config->constants, err, err_len) != 0 ||
        build_qp(c, err, err_len) != 0) {
        if (c->kernel == NULL) message(err, err_len, "out of memory");
        lbsc_controller_free(c);
        return NULL;
    }
    return c;
}

void lbsc_controller_free(lbsc_controller *c) {
    if (c == NULL) return;
    for (int j = 0; j < LBSC_MAX_CHANNELS; j++)
        if (c->windows_made[j]) lbsc_window_free(&c->windows[j]);
    lbsc_scalar_qp_free(c->qp);
    free(c->kernel);
    free(c);
}

/* learning.py propagated_noise: per channel the variance measurement noise adds to the
 * target, first order by finite differences at y0 (u = 0); leaves the kernel at y0. */
static void propagated_noise(lbsc_controller *c, const double *y0, double *variance) {
    const lbsc_problem_ops *ops = c->cfg.ops;
    const int n_y = ops->n_outputs, q = c->q;
    double base[LBSC_MAX_CHANNELS], errors[LBSC_MAX_CHANNELS];
    double features[LBSC_MAX_CHANNELS * LBSC_MAX_FEATURES];
    double *y = malloc((size_t)n_y * sizeof(double));
    for (int j = 0; j < q; j++) variance[j] = 0.0;
    if (y == NULL) return;
    ops->at(c->kernel, y0);
    ops->learning_data(c->kernel, 0.0, 0.0, base, features);
    for (int i = 0; i < n_y; i++) {
        double noise = c->cfg.measurement_noise[i];
        if (!(noise > 0)) continue;
        memcpy(y, y0, (size_t)n_y * sizeof(double));
        double step = 1e-6 * (fabs(y0[i]) > 1.0 ? fabs(y0[i]) : 1.0);
        y[i] += step;
        ops->at(c->kernel, y);
        ops->learning_data(c->kernel, 0.0, 0.0, errors, features);
        for (int j = 0; j < q; j++) {
            double slope = (errors[j] - base[j]) / step, s = slope * noise;
            variance[j] += s * s;
        }
    }
    free(y);
    ops->at(c->kernel, y0);
}

/* ChannelLearners.__init__: one window per channel, the design's initial values, the noise
 * floor (sensor-noise aware) as the noise bound. */
static int make_learners(lbsc_controller *c, const double *y0, char *err, size_t len) {
    const lbsc_controller_config *k = &c->cfg;
    double floors[LBSC_MAX_CHANNELS] = {0};
    if (k->sensor_noise_aware && k->measurement_noise != NULL) propagated_noise(c, y0, floors);
    for (int j = 0; j < c->q; j++) {
        int d = k->ops->feature_dims[j];
        double floor = floors[j] > k->noise_variance_min ? floors[j] : k->noise_variance_min;
        double ls[LBSC_MAX_FEATURES];
        ls[0] = k->length_scale_time;
        for (int i = 1; i < d; i++) ls[i] = k->length_scale_velocity;
        double noise = k->noise_variance > floor ? k->noise_variance : floor;
        double *b = c->bounds[j];
        b[0] = 1e-6, b[1] = 1e6;               /* WindowParams' signal_variance_bounds */
        b[2] = k->length_scale_min, b[3] = 1e3; /* length_scale_bounds */
        b[4] = floor, b[5] = 1e3;              /* noise_variance_bounds */
        int rc = lbsc_window_init(&c->windows[j], d, k->window, k->refit_every, 10);
        if (rc == 0) {
            c->windows_made[j] = 1;
            rc = lbsc_window_set_hyperparameters(&c->windows[j], k->signal_variance, ls, noise);
        }
        if (rc != 0) {
            message(err, len, "GP of channel %d: %s", j, lbsc_window_strerror(rc));
            return -1;
        }
    }
    c->learners_ready = 1;
    return 0;
}

static int refit(lbsc_controller *c, int j, char *err, size_t len) {
    lbsc_refit_info info;
    const lbsc_controller_config *k = &c->cfg;
    const lbsc_refit_limits limits = {k->refit_max_iter, k->refit_max_evaluations,
                                      k->refit_max_line_search,
                                      k->refit_time_limit > 0 ? k->refit_time_limit : 0.0};
    int rc = lbsc_window_refit(&c->windows[j], c->bounds[j], &limits, &info);
    if (rc < 0) {
        message(err, len, "GP refit of channel %d: %s", j, lbsc_window_strerror(rc));
        return -1;
    }
    return 0;
}

static int predict(lbsc_controller *c, int j, const double *x, double *mu, double *sigma,
                   char *err, size_t len) {
    lbsc_window *w = &c->windows[j];
    double latent;
    int rc = lbsc_window_predict(w, x, mu, &latent);
    if (rc < 0) {
        message(err, len, "GP of channel %d: %s", j, lbsc_window_strerror(rc));
        return -1;
    }
    *sigma = sqrt(latent * latent + w->noise);
    return 0;
}

/* refit_budget.py RefitBudget: start_step, owed, grant. */
static void budget_start(lbsc_controller *c) {
    int left = c->cfg.refits_per_step;
    if (left <= 0) return;
    c->reserved = 0;
    for (int j = 0; j < c->q && left > 0; j++)
        if (c->owed & (1u << j)) c->reserved |= 1u << j, left--;
    c->free_tokens = left;
}

static int budget_owed(const lbsc_controller *c, int j) { return (c->reserved >> j) & 1u; }

static int budget_grant(lbsc_controller *c, int j) {
    const unsigned bit = 1u << j;
    if (c->cfg.refits_per_step <= 0) return 1;
    if (c->reserved & bit) {
        c->reserved &= ~bit;
    } else if (c->free_tokens > 0) {
        c->free_tokens--;
    } else {
        c->owed |= bit;
        return 0;
    }
    c->owed &= ~bit;
    return 1;
}

static int refit_predict(lbsc_controller *c, int j, const double *x, double *mu,
                         double *sigma, char *err, size_t len) {
    return refit(c, j, err, len) || predict(c, j, x, mu, sigma, err, len) ? -1 : 0;
}

/* ChannelLearners._settle after a channel's update (and its scheduled or owed refit). */
static int settle(lbsc_controller *c, int j, double observed, const double *x, double *mu,
                  double *sigma, char *err, size_t len) {
    const lbsc_controller_config *k = &c->cfg;
    const lbsc_window *w = &c->windows[j];
    int first_full = w->n_seen == w->w;
    int surprised = k->surprise_refit && fabs(observed - *mu) > k->c_delta * *sigma &&
                    w->n_obs >= 3;
    if (!(first_full || surprised)) return 0;
    c->n_surprises += surprised;
    return budget_grant(c, j) ? refit_predict(c, j, x, mu, sigma, err, len) : 0;
}

/* ChannelLearners.observe_values (compiled path: observe_all, then _after_update, _serve and
 * _settle for a channel that wants a refit or is owed one). */
static int observe(lbsc_controller *c, const double *errors, const double *features, double *mu,
                   double *sigma, char *err, size_t len) {
    const lbsc_controller_config *k = &c->cfg;
    int flags[LBSC_MAX_CHANNELS];
    budget_start(c);
    for (int j = 0; j < c->q; j++) {
        mu[j] = sigma[j] = NAN;
        flags[j] = lbsc_window_observe(&c->windows[j], features + j * LBSC_MAX_FEATURES,
                                       errors[j], k->c_delta, k->surprise_refit, &mu[j],
                                       &sigma[j]);
        if (flags[j] < 0) {
            message(err, len, "GP of channel %d: %s", j, lbsc_window_strerror(flags[j]));
            return -1;
        }
    }
    for (int j = 0; j < c->q; j++) {
        const int due = (flags[j] & REFIT_SCHEDULE_DUE_) != 0;
        if (!(flags[j] || budget_owed(c, j))) continue;
        const double *x = features + j * LBSC_MAX_FEATURES;
        if (due || budget_owed(c, j)) {
            if (due) { /* hold_refit: observe left the window for the refit */
                int rc = lbsc_window_factorize(&c->windows[j]);
                if (rc) {
                    message(err, len, "GP of channel %d: %s", j, lbsc_window_strerror(rc));
                    return -1;
                }
            }
            if (predict(c, j, x, &mu[j], &sigma[j], err, len)) return -1;
            if (budget_grant(c, j) && refit_predict(c, j, x, &mu[j], &sigma[j], err, len))
                return -1;
            if (settle(c, j, errors[j], x, &mu[j], &sigma[j], err, len)) return -1;
            continue;
        }
        /* FIRST_FULL and/or SURPRISE: observe already decided (and predicted) */
        c->n_surprises += (flags[j] & REFIT_SURPRISE_) != 0;
        if (budget_grant(c, j) && refit_predict(c, j, x, &mu[j], &sigma[j], err, len))
            return -1;
    }
    return 0;
}

/* accel.py acceleration_rows (m = 1): per learned channel and bound, in the input's unit. */
static int acceleration_rows(const lbsc_controller *c, const double *mu, double *al,
                             double *bl) {
    const lbsc_problem_ops *ops = c->cfg.ops;
    double f[LBSC_MAX_FEATURES * 4], g[LBSC_MAX_FEATURES * 4];
    double B[LBSC_MAX_FEATURES * 4 * LBSC_MAX_CHANNELS], J[LBSC_MAX_FEATURES * 4 * 32];
    const int n = ops->n_state;
    ops->model_parts(c->kernel, f, g, B, J);
    int rows = 0;
    for (int k = 0; k < c->q; k++) {
        const double *e = c->cfg.error_map + (size_t)k * n;
        double drift = 0.0, gain = 0.0;
        for (int i = 0; i < n; i++) drift += e[i] * f[i];
        for (int i = 0; i < n; i++) gain += e[i] * g[i];
        double norm = sqrt(gain * gain);
        if (!(norm > 0.0)) continue;
        double accel = drift + (c->cfg.learn ? mu[k] : 0.0);
        for (int b = 0; b < c->cfg.n_accel; b++) {
            double sign = c->cfg.accel_sign[b];
            al[rows] = sign * gain / norm;
            bl[rows] = (sign * accel - c->cfg.accel_limit[b]) / norm;
            rows++;
        }
    }
    return rows;
}

int lbsc_controller_step(lbsc_controller *c, double t, const double *y, double u_ref,
                         lbsc_decision *out, char *err, size_t err_len) {
    const lbsc_controller_config *k = &c->cfg;
    const lbsc_problem_ops *ops = k->ops;
    const int nb = c->nb;
    double mu[LBSC_MAX_CHANNELS], sigma[LBSC_MAX_CHANNELS];
    double A[LBSC_MAX_BARRIERS + 1], b[LBSC_MAX_BARRIERS + 1], values[LBSC_MAX_BARRIERS + 1];
    if (k->learn && !c->learners_ready && make_learners(c, y, err, err_len)) return -1;
    ops->at(c->kernel, y);
    if (k->learn) {
        double errors[LBSC_MAX_CHANNELS], features[LBSC_MAX_CHANNELS * LBSC_MAX_FEATURES];
        ops->learning_data(c->kernel, t, c->u_applied, errors, features);
        if (observe(c, errors, features, mu, sigma, err, err_len)) return -1;
        ops->rows(c->kernel, mu, sigma, A, b, values);
    } else {
        double zeros[LBSC_MAX_CHANNELS] = {0};
        for (int j = 0; j < c->q; j++) mu[j] = sigma[j] = NAN;
        ops->rows(c->kernel, zeros, zeros, A, b, values);
    }
    double t0 = lbsc_wall_seconds();
    double al[MAX_ROWS], bl[MAX_ROWS];
    long counts[4];
    int ng = 0, n = 0;
    const double u_prev = c->u_prev;
    for (int i = 0; i < nb; i++) al[n] = A[i], bl[n++] = b[i];
    counts[ng++] = nb;
    if (k->has_rate) {
        al[n] = 1.0, bl[n++] = -u_prev - k->rate_step;
        al[n] = -1.0, bl[n++] = u_prev - k->rate_step;
        counts[ng++] = 2;
    }
    if (k->n_accel) {
        int rows = acceleration_rows(c, mu, al + n, bl + n);
        n += rows;
        counts[ng++] = rows;
    }
    if (k->clf_row) {
        al[n] = A[nb], bl[n++] = b[nb];
        counts[ng++] = 1;
    }
    double slacks[4];
    lbsc_scalar_result res;
    int rc = lbsc_scalar_qp_solve(c->qp, al, bl, counts, u_ref, &res, slacks, err, err_len);
    if (rc < 0) return -1;
    double u;
    if (rc == 0) {
        u = res.u;
        out->qp_status = STATUS_OPTIMAL;
        out->stability_traded = (res.traded & c->stability_bit) != 0;
    } else { /* the reference path's case: hold the previous input */
        int finite = 1;
        for (int i = 0; i < n; i++) finite &= isfinite(al[i]) && isfinite(bl[i]);
        u = u_prev;
        out->qp_status = finite ? STATUS_FALLBACK : STATUS_INVALID_DATA;
        out->stability_traded = 0;
        for (int g = 0; g < ng; g++) slacks[g] = NAN;
    }
    out->qp_time = lbsc_wall_seconds() - t0;
    double residual = A[0] * u + b[0];
    for (int i = 1; i < nb; i++)
        if (A[i] * u + b[i] > residual) residual = A[i] * u + b[i];
    out->u = u;
    out->u_ref = u_ref;
    for (int i = 0; i < nb; i++) out->barrier[i] = values[i];
    out->clf = values[nb];
    out->slack_safety = slacks[0];
    out->slack_stability = k->clf_row ? slacks[ng - 1] : NAN;
    out->safety_residual = residual;
    for (int j = 0; j < c->q; j++) out->mu[j] = mu[j], out->sigma[j] = sigma[j];
    c->u_applied = k->input_delay ? c->u_prev : u;
    c->u_prev = u;
    return 0;
}
