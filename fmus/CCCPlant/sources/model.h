/*
 * CCCPlant: the connected-cruise-control plant (five cars on a straight road).
 *
 * Sizes and value references of the model; the equations are in model.c, the
 * model-independent FMU machinery in fmu_core.c and the FMI 2.0 / 3.0 wrappers
 * (fmus/common/sources). Car i follows car i-1; car 1 leads, car 4 is the autonomous car.
 * See fmus/README.md for the equations, the numerics and the variable table.
 */
#ifndef CCCPLANT_MODEL_H
#define CCCPLANT_MODEL_H

#define MODEL_IDENTIFIER "CCCPlant"
#define CCC_N_CARS 5
#define MODEL_N_STATES 10 /* p1..p5, v1..v5, in this order */
#define MODEL_N_PARAMS 25
#define MODEL_N_INPUTS 4
#define MODEL_N_COMPUTED 31 /* p1..p5, v1..v5, a1..a5, F1..F5, headway, der(p1)..der(v5) */
#define MODEL_N_EVENT_INDICATORS 0

/* Parameter indices into FmuModel.par; value reference = index + 1. The order is the
 * field order of lbsc_fmi.plant.parameters.PlantParameters. */
enum {
    CCC_P_M = 0,
    CCC_P_G,
    CCC_P_K_B,
    CCC_P_K_P,
    CCC_P_F0,
    CCC_P_F1,
    CCC_P_F2,
    CCC_P_V_MAX,
    CCC_P_C_A,
    CCC_P_C_D,
    CCC_P_B_ST,
    CCC_P_B_GO,
    CCC_P_OV_SLOPE,
    CCC_P_CAR_LENGTH,
    CCC_P_P0_1, /* .. CCC_P_P0_1 + 4 */
    CCC_P_V0_1 = CCC_P_P0_1 + CCC_N_CARS, /* .. CCC_P_V0_1 + 4 */
    CCC_P_INTERNAL_STEP = CCC_P_V0_1 + CCC_N_CARS
};
#define MODEL_P_INTERNAL_STEP CCC_P_INTERNAL_STEP

/* Input indices into FmuModel.u; value reference = MODEL_VR_INPUT0 + index. */
enum { CCC_U_U4 = 0, CCC_U_A1_CMD, CCC_U_F_ROLL, CCC_U_G_DTHETA };

/* Value references (identical in the FMI 2.0 and FMI 3.0 model descriptions). */
#define MODEL_VR_TIME 0u    /* FMI 3.0 only: the independent variable */
#define MODEL_VR_PARAM0 1u  /* 1 .. 25: parameters */
#define MODEL_VR_INPUT0 100u /* 100 .. 103: u4, a1_cmd, f_roll, g_dtheta */
#define MODEL_VR_STATE0 200u /* 200 .. 209: p1 .. p5, v1 .. v5 */
#define MODEL_VR_DER0 300u   /* 300 .. 309: der(p1) .. der(v5) */
enum {
    CCC_VR_P1 = 200,      /* 200 .. 204: p1 .. p5 */
    CCC_VR_V1 = 205,      /* 205 .. 209: v1 .. v5 */
    CCC_VR_A1 = 210,      /* 210 .. 214: a1 .. a5 */
    CCC_VR_FORCE1 = 215,  /* 215 .. 219: F1 .. F5 */
    CCC_VR_HEADWAY = 220, /* p3 - p4 - car_length */
    CCC_VR_DER_P1 = 300,  /* 300 .. 304: der(p1) .. der(p5) */
    CCC_VR_DER_V1 = 305   /* 305 .. 309: der(v1) .. der(v5) */
};

#endif /* CCCPLANT_MODEL_H */
