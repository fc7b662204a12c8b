/*
 * CCCPlant: the connected-cruise-control plant (five cars on a straight road).
 *
 * The model core shared by the FMI 2.0 and FMI 3.0 wrappers (fmi2Functions.c,
 * fmi3Functions.c). Plain C99, no dependency beyond libc/libm, no global state:
 * everything lives in CCCModel, a plain-data struct that is also the FMU state
 * (fmi2GetFMUstate / fmi3GetFMUState copy it, serialization writes its bytes).
 *
 * Car i follows car i-1; car 1 leads, car 4 is the autonomous car. See
 * fmus/README.md for the equations, the numerics and the variable table.
 */
#ifndef CCCPLANT_MODEL_H
#define CCCPLANT_MODEL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CCC_MODEL_IDENTIFIER "CCCPlant"
#define CCC_N_CARS 5
#define CCC_N_STATES 10 /* p1..p5, v1..v5, in this order */
#define CCC_N_PARAMS 25
#define CCC_N_INPUTS 4
#define CCC_N_EVENT_INDICATORS 0

/* Status codes: numerically equal to fmi2Status and fmi3Status (OK .. Fatal). */
typedef enum {
    CCC_OK = 0,
    CCC_WARNING = 1,
    CCC_DISCARD = 2,
    CCC_ERROR = 3,
    CCC_FATAL = 4
} CCCStatus;

/* Parameter indices into CCCModel.par; value reference = index + 1. The order is the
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

/* Input indices into CCCModel.u; value reference = CCC_VR_INPUT0 + index. */
enum { CCC_U_U4 = 0, CCC_U_A1_CMD, CCC_U_F_ROLL, CCC_U_G_DTHETA };

/* Value references (identical in the FMI 2.0 and FMI 3.0 model descriptions). */
enum {
    CCC_VR_TIME = 0,         /* FMI 3.0 only: the independent variable */
    CCC_VR_PARAM0 = 1,       /* 1 .. 25: parameters */
    CCC_VR_INPUT0 = 100,     /* 100 .. 103: u4, a1_cmd, f_roll, g_dtheta */
    CCC_VR_P1 = 200,         /* 200 .. 204: p1 .. p5 */
    CCC_VR_V1 = 205,         /* 205 .. 209: v1 .. v5 */
    CCC_VR_A1 = 210,         /* 210 .. 214: a1 .. a5 */
    CCC_VR_FORCE1 = 215,     /* 215 .. 219: F1 .. F5 */
    CCC_VR_HEADWAY = 220,    /* p3 - p4 - car_length */
    CCC_VR_DER_P1 = 300,     /* 300 .. 304: der(p1) .. der(p5) */
    CCC_VR_DER_V1 = 305      /* 305 .. 309: der(v1) .. der(v5) */
};

/* Life-cycle modes (the union of the FMI 2.0 and 3.0 state machines that we use). */
typedef enum {
    CCC_MODE_INSTANTIATED = 1 << 0,
    CCC_MODE_INITIALIZATION = 1 << 1,
    CCC_MODE_EVENT = 1 << 2,
    CCC_MODE_CONTINUOUS_TIME = 1 << 3,
    CCC_MODE_STEP = 1 << 4,
    CCC_MODE_TERMINATED = 1 << 5
} CCCMode;

#define CCC_MODE_ANY 0x3F

typedef enum { CCC_MODEL_EXCHANGE = 0, CCC_CO_SIMULATION = 1 } CCCInterface;

/* The complete FMU state: plain data only (no pointers), so it can be copied and
 * serialized byte for byte. */
typedef struct {
    double par[CCC_N_PARAMS];
    double u[CCC_N_INPUTS];
    double x[CCC_N_STATES];
    double time;       /* the FMU's current time */
    double t_anchor;   /* co-simulation: time = t_anchor + n_anchor * h_anchor */
    double h_anchor;   /* the communication step of the current run of equal steps */
    uint64_t n_anchor; /* steps taken since t_anchor */
    int32_t mode;      /* a CCCMode */
    int32_t interface_type; /* a CCCInterface */
} CCCModel;

/* Logging: the wrappers forward to their FMI callback. Categories used:
 * "logStatusError", "logStatusWarning", "logEvents". */
typedef void (*CCCLogFunction)(void *context, CCCStatus status, const char *category,
                               const char *message);
typedef struct {
    CCCLogFunction function;
    void *context;
} CCCLogger;

void ccc_log(const CCCLogger *logger, CCCStatus status, const char *category,
             const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* Name of a value reference ("M", "u4", "der(v3)", ...), NULL if unknown. */
const char *ccc_variable_name(uint32_t vr);

/* Life cycle. ccc_reset puts the model in the instantiated mode with all start values. */
void ccc_reset(CCCModel *m, CCCInterface interface_type);
CCCStatus ccc_require_mode(const CCCModel *m, const CCCLogger *lg, int allowed,
                           const char *function_name);
CCCStatus ccc_setup_experiment(CCCModel *m, const CCCLogger *lg, double start_time);
CCCStatus ccc_enter_initialization_mode(CCCModel *m, const CCCLogger *lg);
/* Leaves initialization: to event mode (model exchange, or co-simulation with
 * event_mode_used) or to step mode (co-simulation). */
CCCStatus ccc_exit_initialization_mode(CCCModel *m, const CCCLogger *lg, int event_mode_used);
CCCStatus ccc_terminate(CCCModel *m, const CCCLogger *lg);

/* Variable access (all variables are Float64 / Real). */
CCCStatus ccc_get_real(const CCCModel *m, const CCCLogger *lg, const uint32_t vr[], size_t nvr,
                       double value[]);
CCCStatus ccc_set_real(CCCModel *m, const CCCLogger *lg, const uint32_t vr[], size_t nvr,
                       const double value[]);

/* Model exchange. */
void ccc_derivatives(const double par[], const double u[], const double x[], double dx[]);
CCCStatus ccc_set_time(CCCModel *m, const CCCLogger *lg, double time);
CCCStatus ccc_set_continuous_states(CCCModel *m, const CCCLogger *lg, const double x[],
                                    size_t nx);
CCCStatus ccc_get_continuous_states(const CCCModel *m, const CCCLogger *lg, double x[],
                                    size_t nx);
CCCStatus ccc_get_derivatives(const CCCModel *m, const CCCLogger *lg, double dx[], size_t nx);
CCCStatus ccc_get_nominals(const CCCModel *m, const CCCLogger *lg, double nominals[], size_t nx);
CCCStatus ccc_get_event_indicators(const CCCModel *m, const CCCLogger *lg, double z[],
                                   size_t nz);

/* Co-simulation: one communication step of size h from current_communication_point. */
CCCStatus ccc_do_step(CCCModel *m, const CCCLogger *lg, double current_communication_point,
                      double communication_step_size);

/* FMU state serialization: a fixed header (magic, layout version, size, token) followed by
 * the bytes of CCCModel. */
size_t ccc_serialized_size(void);
void ccc_serialize(const CCCModel *m, const char *token, unsigned char *buffer);
CCCStatus ccc_deserialize(CCCModel *m, const CCCLogger *lg, const char *token,
                          const unsigned char *buffer, size_t size);

#ifdef __cplusplus
}
#endif

#endif /* CCCPLANT_MODEL_H */
