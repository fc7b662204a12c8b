/*
 * ACCPlant: adaptive cruise control (Ames, Grizzle, Tabuada, CDC 2014; the system of the
 * CBF-CLF-Helper ACC demo). The controlled car at position p and speed v follows a lead car
 * at speed v_lead, z is the distance between them:
 *
 *   p' = v,   v' = a = (F - F_r(v))/m,   z' = v_lead - v,
 *   F_r(v) = f0 + f1 v + f2 v^2,   F = min(max(F_w, -c_d m g), c_a m g).
 *
 * Sizes and value references of the model; the equations are in model.c, the
 * model-independent FMU machinery in fmu_core.c and the FMI 2.0 / 3.0 wrappers
 * (fmus/common/sources). See fmus/README.md.
 */
#ifndef ACCPLANT_MODEL_H
#define ACCPLANT_MODEL_H

#define MODEL_IDENTIFIER "ACCPlant"
#define MODEL_N_STATES 3 /* p, v, z */
#define MODEL_N_PARAMS 11
#define MODEL_N_INPUTS 2
#define MODEL_N_COMPUTED 9 /* p, v, z, a, z_dot, F, der(p), der(v), der(z) */
#define MODEL_N_EVENT_INDICATORS 0

/* Parameter indices into FmuModel.par; value reference = index + 1. The order is the field
 * order of lbsc_fmi.problems.acc.plant.AccPlantParameters. */
enum {
    ACC_P_M = 0,
    ACC_P_G,
    ACC_P_F0,
    ACC_P_F1,
    ACC_P_F2,
    ACC_P_C_A,
    ACC_P_C_D,
    ACC_P_P_INIT,
    ACC_P_V_INIT,
    ACC_P_Z_INIT,
    ACC_P_INTERNAL_STEP
};
#define MODEL_P_INTERNAL_STEP ACC_P_INTERNAL_STEP

/* Input indices into FmuModel.u; value reference = MODEL_VR_INPUT0 + index. */
enum { ACC_U_F_W = 0, ACC_U_V_LEAD };

/* Value references (identical in the FMI 2.0 and FMI 3.0 model descriptions). */
#define MODEL_VR_TIME 0u     /* FMI 3.0 only: the independent variable */
#define MODEL_VR_PARAM0 1u   /* 1 .. 11: parameters */
#define MODEL_VR_INPUT0 100u /* 100, 101: F_w, v_lead */
#define MODEL_VR_STATE0 200u /* 200 .. 202: p, v, z */
#define MODEL_VR_DER0 300u   /* 300 .. 302: der(p), der(v), der(z) */
enum {
    ACC_VR_P = 200,
    ACC_VR_V = 201,
    ACC_VR_Z = 202,
    ACC_VR_A = 203,
    ACC_VR_Z_DOT = 204,
    ACC_VR_FORCE = 205
};

#endif /* ACCPLANT_MODEL_H */
