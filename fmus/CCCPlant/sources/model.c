/*
 * CCCPlant model: variable table, equations and their analytic Jacobian, over the
 * model-independent core in fmu_core.c. See model.h and fmus/README.md.
 */
#include "fmu_core.h"

#include <stddef.h>
#include <string.h>

#include "CCCPlant_token.h"

const char *model_instantiation_token(void) { return MODEL_INSTANTIATION_TOKEN; }

/* ------------------------------------------------------------------------------------------
 * Variable table
 * ---------------------------------------------------------------------------------------- */

const char *const model_parameter_names[MODEL_N_PARAMS] = {
    "M",    "g",    "k_b",  "k_p",  "f0",   "f1",         "f2",         "v_max",     "c_a",
    "c_d",  "B_st", "B_go", "ov_slope", "car_length", "p0_1", "p0_2", "p0_3",  "p0_4",
    "p0_5", "v0_1", "v0_2", "v0_3", "v0_4", "v0_5", "internal_step"};

/* Start values: paper Table I and Sec. V-A as SPEC reads them (PlantParameters). */
const double model_parameter_start[MODEL_N_PARAMS] = {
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

const char *const model_input_names[MODEL_N_INPUTS] = {"u4", "a1_cmd", "f_roll", "g_dtheta"};
const double model_input_start[MODEL_N_INPUTS] = {0.0, 0.0, 0.015, 0.0};

/* Computed variables y: vr 200 .. 220 are y[0 .. 20], vr 300 .. 309 are y[21 .. 30]. */
enum { Y_P1 = 0, Y_V1 = 5, Y_A1 = 10, Y_F1 = 15, Y_HEADWAY = 20, Y_DER0 = 21 };

static const char *const COMPUTED_NAMES[MODEL_N_COMPUTED] = {
    "p1",      "p2",      "p3",      "p4",      "p5",      "v1",      "v2",      "v3",
    "v4",      "v5",      "a1",      "a2",      "a3",      "a4",      "a5",      "F1",
    "F2",      "F3",      "F4",      "F5",      "headway", "der(p1)", "der(p2)", "der(p3)",
    "der(p4)", "der(p5)", "der(v1)", "der(v2)", "der(v3)", "der(v4)", "der(v5)"};

int model_computed_index(uint32_t vr) {
    if (vr >= CCC_VR_P1 && vr <= CCC_VR_HEADWAY) return (int)(vr - CCC_VR_P1);
    if (vr >= MODEL_VR_DER0 && vr < MODEL_VR_DER0 + MODEL_N_STATES)
        return Y_DER0 + (int)(vr - MODEL_VR_DER0);
    return -1;
}

const char *model_computed_name(int index) {
    return index >= 0 && index < MODEL_N_COMPUTED ? COMPUTED_NAMES[index] : NULL;
}

FmuStatus model_check_parameter(const FmuLogger *lg, int index, double v) {
    const char *name = model_parameter_names[index];
    if (index == CCC_P_M || index == CCC_P_INTERNAL_STEP)
        return fmu_require_positive(lg, name, v);
    if (index == CCC_P_C_A || index == CCC_P_C_D)
        return fmu_require_non_negative(lg, name, v);
    return FMU_OK;
}

void model_initial_states(const double par[], double x[]) {
    int i;
    for (i = 0; i < CCC_N_CARS; i++) {
        x[i] = par[CCC_P_P0_1 + i];
        x[CCC_N_CARS + i] = par[CCC_P_V0_1 + i];
    }
}

/* ------------------------------------------------------------------------------------------
 * Equations
 * ---------------------------------------------------------------------------------------- */

/* Driving resistance F_r(v) = f0 + f1 v + f2 v^2 and its slope dF_r/dv. */
static double resistance(const double par[], double v) {
    return par[CCC_P_F0] + par[CCC_P_F1] * v + par[CCC_P_F2] * v * v;
}

static double resistance_slope(const double par[], double v) {
    return par[CCC_P_F1] + 2.0 * par[CCC_P_F2] * v;
}

/* Optimal-velocity law (paper eq. 21) and its slope dV/dB on the same branch. */
static double optimal_velocity(const double par[], double headway, double *slope) {
    if (headway <= par[CCC_P_B_ST]) {
        *slope = 0.0;
        return 0.0;
    }
    if (headway >= par[CCC_P_B_GO]) {
        *slope = 0.0;
        return par[CCC_P_V_MAX];
    }
    *slope = par[CCC_P_OV_SLOPE];
    return par[CCC_P_OV_SLOPE] * (headway - par[CCC_P_B_ST]);
}

/* The wheel forces before saturation, raw[5], at state x and inputs u; ov_slope[i] is dV/dB
 * of car i's optimal-velocity law (0 for cars 1 and 4). */
static void raw_forces(const double par[], const double u[], const double x[], double raw[],
                       double ov_slope[]) {
    const double M = par[CCC_P_M];
    const double *p = x;
    const double *v = x + CCC_N_CARS;
    int i;
    /* Car 1: the force that realizes the commanded acceleration. */
    raw[0] = M * (u[CCC_U_A1_CMD] - u[CCC_U_G_DTHETA]) + resistance(par, v[0]) +
             u[CCC_U_F_ROLL] * M * par[CCC_P_G];
    ov_slope[0] = 0.0;
    for (i = 1; i < CCC_N_CARS; i++) {
        if (i == 3) {
            raw[i] = u[CCC_U_U4]; /* car 4: the autonomous car's wheel force */
            ov_slope[i] = 0.0;
        } else {
            /* Cars 2, 3, 5: human drivers (paper eq. 20). */
            const double headway = p[i - 1] - p[i] - par[CCC_P_CAR_LENGTH];
            raw[i] = par[CCC_P_K_B] * (optimal_velocity(par, headway, &ov_slope[i]) - v[i]) +
                     par[CCC_P_K_P] * (v[i - 1] - v[i]);
        }
    }
}

/* Every car's force before and after saturation, the saturation branch (fmu_saturate), the
 * optimal-velocity slope dV/dB (0 for cars 1 and 4) and the acceleration. */
typedef struct {
    double raw[CCC_N_CARS];
    double slope[CCC_N_CARS];
    double force[CCC_N_CARS];
    double accel[CCC_N_CARS];
    int branch[CCC_N_CARS];
} Cars;

static void evaluate(const double par[], const double u[], const double x[], Cars *c) {
    const double M = par[CCC_P_M];
    const double g = par[CCC_P_G];
    const double lo = -par[CCC_P_C_D] * M * g;
    const double hi = par[CCC_P_C_A] * M * g;
    const double rolling = u[CCC_U_F_ROLL] * M * g;
    const double *v = x + CCC_N_CARS;
    int i;

    raw_forces(par, u, x, c->raw, c->slope);
    for (i = 0; i < CCC_N_CARS; i++) {
        c->force[i] = fmu_saturate(c->raw[i], lo, hi, &c->branch[i]);
        c->accel[i] =
            (-resistance(par, v[i]) - rolling) / M + u[CCC_U_G_DTHETA] + c->force[i] / M;
    }
    /* An unsaturated lead-car command is realized exactly (the formula above equals
     * a1_cmd algebraically; this removes its rounding). */
    if (c->force[0] == c->raw[0]) c->accel[0] = u[CCC_U_A1_CMD];
}

void model_derivatives(const double par[], const double u[], const double x[], double dx[]) {
    Cars cars;
    evaluate(par, u, x, &cars);
    memcpy(dx, x + CCC_N_CARS, sizeof cars.accel);
    memcpy(dx + CCC_N_CARS, cars.accel, sizeof cars.accel);
}

void model_compute(const double par[], const double u[], const double x[], double y[]) {
    Cars cars;
    evaluate(par, u, x, &cars);
    memcpy(y, x, MODEL_N_STATES * sizeof(double));
    memcpy(y + Y_A1, cars.accel, sizeof cars.accel);
    memcpy(y + Y_F1, cars.force, sizeof cars.force);
    y[Y_HEADWAY] = x[2] - x[3] - par[CCC_P_CAR_LENGTH];
    memcpy(y + Y_DER0, x + CCC_N_CARS, sizeof cars.accel);
    memcpy(y + Y_DER0 + CCC_N_CARS, cars.accel, sizeof cars.accel);
}

/* ------------------------------------------------------------------------------------------
 * Analytic Jacobian d(y)/d(x, u)
 *
 * Columns: p1..p5 (0..4), v1..v5 (5..9), u4, a1_cmd, f_roll, g_dtheta (10..13). On a
 * saturation bound (branch != 0) the force does not depend on anything; at a kink of the
 * optimal-velocity law (B = B_st, B = B_go) the slope of the branch evaluate() took. These
 * are the one-sided derivatives in the direction that keeps the current branch.
 * ---------------------------------------------------------------------------------------- */

enum { K_P1 = 0, K_V1 = 5, K_U4 = 10, K_A1_CMD, K_F_ROLL, K_G_DTHETA };

void model_jacobian(const double par[], const double u[], const double x[],
                    double jac[MODEL_N_COMPUTED][MODEL_N_KNOWNS]) {
    const double M = par[CCC_P_M];
    const double g = par[CCC_P_G];
    const double *v = x + CCC_N_CARS;
    double dforce[CCC_N_CARS][MODEL_N_KNOWNS];
    Cars cars;
    int i, j;

    memset(jac, 0, sizeof(double) * MODEL_N_COMPUTED * MODEL_N_KNOWNS);
    memset(dforce, 0, sizeof dforce);
    evaluate(par, u, x, &cars);

    /* d raw_i / d(x, u), kept only where the force is not saturated. */
    for (i = 0; i < CCC_N_CARS; i++) {
        if (cars.branch[i] != 0) continue;
        if (i == 0) {
            dforce[0][K_V1] = resistance_slope(par, v[0]);
            dforce[0][K_A1_CMD] = M;
            dforce[0][K_F_ROLL] = M * g;
            dforce[0][K_G_DTHETA] = -M;
        } else if (i == 3) {
            dforce[3][K_U4] = 1.0;
        } else {
            const double kb_slope = par[CCC_P_K_B] * cars.slope[i];
            dforce[i][K_P1 + i - 1] = kb_slope;
            dforce[i][K_P1 + i] = -kb_slope;
            dforce[i][K_V1 + i - 1] = par[CCC_P_K_P];
            dforce[i][K_V1 + i] = -par[CCC_P_K_B] - par[CCC_P_K_P];
        }
    }

    for (j = 0; j < MODEL_N_STATES; j++) jac[Y_P1 + j][j] = 1.0; /* the states themselves */
    for (i = 0; i < CCC_N_CARS; i++) {
        double *da = jac[Y_A1 + i];
        memcpy(jac[Y_F1 + i], dforce[i], sizeof dforce[i]);
        /* a_i = (-F_r(v_i) - f_roll M g)/M + g_dtheta + F_i/M */
        for (j = 0; j < MODEL_N_KNOWNS; j++) da[j] = dforce[i][j] / M;
        da[K_V1 + i] -= resistance_slope(par, v[i]) / M;
        da[K_F_ROLL] -= g;
        da[K_G_DTHETA] += 1.0;
        jac[Y_DER0 + i][K_V1 + i] = 1.0; /* der(p_i) = v_i */
    }
    if (cars.force[0] == cars.raw[0]) {
        /* The realized lead command a1 = a1_cmd (as in evaluate()): exactly, not up to the
         * rounding of the terms above that cancel. */
        memset(jac[Y_A1], 0, sizeof jac[Y_A1]);
        jac[Y_A1][K_A1_CMD] = 1.0;
    }
    jac[Y_HEADWAY][K_P1 + 2] = 1.0;
    jac[Y_HEADWAY][K_P1 + 3] = -1.0;
    for (i = 0; i < CCC_N_CARS; i++) {
        memcpy(jac[Y_DER0 + CCC_N_CARS + i], jac[Y_A1 + i], sizeof jac[Y_A1 + i]);
    }
}
