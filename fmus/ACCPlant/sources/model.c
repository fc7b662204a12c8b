/*
 * ACCPlant model: variable table, equations and their analytic Jacobian, over the
 * model-independent core in fmu_core.c. See model.h and fmus/README.md.
 */
#include "fmu_core.h"

#include <stddef.h>
#include <string.h>

#include "ACCPlant_token.h"

const char *model_instantiation_token(void) { return MODEL_INSTANTIATION_TOKEN; }

/* ------------------------------------------------------------------------------------------
 * Variable table
 * ---------------------------------------------------------------------------------------- */

const char *const model_parameter_names[MODEL_N_PARAMS] = {
    "m", "g", "f0", "f1", "f2", "c_a", "c_d", "p_init", "v_init", "z_init", "internal_step"};

/* Start values: Ames et al. (CDC 2014) as the CBF-CLF-Helper ACC demo uses them. */
const double model_parameter_start[MODEL_N_PARAMS] = {
    1650.0, /* m [kg] */
    9.81,   /* g [m/s2] */
    0.1,    /* f0 [N] */
    5.0,    /* f1 [N.s/m] */
    0.25,   /* f2 [N.s2/m2] */
    0.3,    /* c_a [1] */
    0.3,    /* c_d [1] */
    0.0,    /* p_init [m] */
    20.0,   /* v_init [m/s] */
    100.0,  /* z_init [m] */
    1e-3    /* internal_step [s] */
};

const char *const model_input_names[MODEL_N_INPUTS] = {"F_w", "v_lead"};
const double model_input_start[MODEL_N_INPUTS] = {0.0, 13.89};

/* Computed variables y: vr 200 .. 205 are y[0 .. 5], vr 300 .. 302 are y[6 .. 8]. */
enum { Y_P = 0, Y_V, Y_Z, Y_A, Y_Z_DOT, Y_F, Y_DER_P, Y_DER_V, Y_DER_Z };

static const char *const COMPUTED_NAMES[MODEL_N_COMPUTED] = {
    "p", "v", "z", "a", "z_dot", "F", "der(p)", "der(v)", "der(z)"};

int model_computed_index(uint32_t vr) {
    if (vr >= ACC_VR_P && vr <= ACC_VR_FORCE) return (int)(vr - ACC_VR_P);
    if (vr >= MODEL_VR_DER0 && vr < MODEL_VR_DER0 + MODEL_N_STATES)
        return Y_DER_P + (int)(vr - MODEL_VR_DER0);
    return -1;
}

const char *model_computed_name(int index) {
    return index >= 0 && index < MODEL_N_COMPUTED ? COMPUTED_NAMES[index] : NULL;
}

FmuStatus model_check_parameter(const FmuLogger *lg, int index, double v) {
    const char *name = model_parameter_names[index];
    if (index == ACC_P_M || index == ACC_P_INTERNAL_STEP)
        return fmu_require_positive(lg, name, v);
    if (index == ACC_P_C_A || index == ACC_P_C_D)
        return fmu_require_non_negative(lg, name, v);
    return FMU_OK;
}

void model_initial_states(const double par[], double x[]) {
    x[0] = par[ACC_P_P_INIT];
    x[1] = par[ACC_P_V_INIT];
    x[2] = par[ACC_P_Z_INIT];
}

/* ------------------------------------------------------------------------------------------
 * Equations
 * ---------------------------------------------------------------------------------------- */

/* Applied (saturated) force, acceleration and the saturation branch at (x, u). */
static double evaluate(const double par[], const double u[], const double x[], double *accel,
                       int *branch) {
    const double m = par[ACC_P_M];
    const double g = par[ACC_P_G];
    const double v = x[1];
    const double resistance = par[ACC_P_F0] + par[ACC_P_F1] * v + par[ACC_P_F2] * v * v;
    const double force =
        fmu_saturate(u[ACC_U_F_W], -par[ACC_P_C_D] * m * g, par[ACC_P_C_A] * m * g, branch);
    *accel = (force - resistance) / m;
    return force;
}

void model_derivatives(const double par[], const double u[], const double x[], double dx[]) {
    int branch;
    dx[0] = x[1];
    evaluate(par, u, x, &dx[1], &branch);
    dx[2] = u[ACC_U_V_LEAD] - x[1];
}

void model_compute(const double par[], const double u[], const double x[], double y[]) {
    int branch;
    memcpy(y, x, MODEL_N_STATES * sizeof(double));
    y[Y_F] = evaluate(par, u, x, &y[Y_A], &branch);
    y[Y_Z_DOT] = u[ACC_U_V_LEAD] - x[1];
    y[Y_DER_P] = x[1];
    y[Y_DER_V] = y[Y_A];
    y[Y_DER_Z] = y[Y_Z_DOT];
}

/* ------------------------------------------------------------------------------------------
 * Analytic Jacobian d(y)/d(x, u)
 *
 * Columns: p, v, z (0..2), F_w, v_lead (3, 4). On a saturation bound (F_w outside
 * [-c_d m g, c_a m g]) the applied force does not depend on F_w: the one-sided derivative in
 * the direction that keeps the current branch.
 * ---------------------------------------------------------------------------------------- */

enum { K_P = 0, K_V, K_Z, K_F_W, K_V_LEAD };

void model_jacobian(const double par[], const double u[], const double x[],
                    double jac[MODEL_N_COMPUTED][MODEL_N_KNOWNS]) {
    const double m = par[ACC_P_M];
    const double d_resistance = par[ACC_P_F1] + 2.0 * par[ACC_P_F2] * x[1];
    double accel;
    int branch, j;
    memset(jac, 0, sizeof(double) * MODEL_N_COMPUTED * MODEL_N_KNOWNS);
    evaluate(par, u, x, &accel, &branch);
    for (j = 0; j < MODEL_N_STATES; j++) jac[Y_P + j][j] = 1.0;
    jac[Y_F][K_F_W] = branch == 0 ? 1.0 : 0.0;
    jac[Y_A][K_V] = -d_resistance / m;
    jac[Y_A][K_F_W] = jac[Y_F][K_F_W] / m;
    jac[Y_Z_DOT][K_V] = -1.0;
    jac[Y_Z_DOT][K_V_LEAD] = 1.0;
    jac[Y_DER_P][K_V] = 1.0;
    memcpy(jac[Y_DER_V], jac[Y_A], sizeof jac[Y_A]);
    memcpy(jac[Y_DER_Z], jac[Y_Z_DOT], sizeof jac[Y_Z_DOT]);
}
