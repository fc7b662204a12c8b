/* The native controller FMU's configuration file, resources/lbsc_native.txt, as the export
 * (lbsc_fmi/export/native.py) writes it: one `key value...` line each, `#` comments.
 *
 *   format 1                       problem NAME          controller NAME
 *   period T                       measurements N        reference_inputs R
 *   initial_outputs y_1 .. y_N     watched w_1 .. w_N    (1: a change retakes the first decision)
 *   reference none|signal|fmu      reference_values u_0 .. (kind signal: u_ref per step)
 *   noise s_1 .. s_N               (measurement noise standard deviations; optional)
 *   error_map ..                   (B^+ by rows)         constants .. (the kernel's init vector)
 *   u_min X   u_max X   H X   learn 0|1   jacobi 0|1
 *   diag KIND [INDEX]              one per diagnostic output, in output order
 *   param NAME R|I|B VALUE MIN MAX MIN_STRICT MAX_STRICT ROLE[,ROLE...]
 *
 * A parameter's roles say what its value sets in the controller (lbsc_fmi/export/native.py
 * decides them): `constant:I` (the kernel constant I), `K_eps`, `K_eta`, `rate_max`,
 * `accel_max`, `decel_max`, `clf_row`, `gp.<field>`, `none` (no effect on this controller),
 * `fixed` (an effect this FMU cannot recompute: another value is refused). MIN/MAX `nan`: none.
 */
#ifndef LBSC_CONTROLLER_CONFIG_H
#define LBSC_CONTROLLER_CONFIG_H

#include <stddef.h>

#define LBSC_MAX_ROLES 4

enum {
    DIAG_BARRIER, DIAG_CLF, DIAG_SLACK_SAFETY, DIAG_SLACK_STABILITY, DIAG_RESIDUAL, DIAG_U_REF,
    DIAG_INTERVENTION, DIAG_TRADED, DIAG_MU, DIAG_SIGMA, DIAG_QP_STATUS, DIAG_STEP_TIME,
    DIAG_STEP_CPU, DIAG_QP_TIME, N_DIAG_KINDS
};
enum { REFERENCE_NONE, REFERENCE_SIGNAL, REFERENCE_FMU };

typedef struct {
    char name[96];
    char kind; /* 'R', 'I', 'B' */
    double start, min, max;
    int min_strict, max_strict;
    int n_roles;
    char roles[LBSC_MAX_ROLES][48];
} lbsc_param;

typedef struct {
    char problem[32], controller[32];
    double period;
    int n_measurements, n_reference_inputs;
    double *initial_outputs;
    int *watched;
    int reference;
    double *reference_values;
    int n_reference_values;
    double *noise; /* NULL: none stated */
    double *error_map;
    int n_error_map;
    double *constants;
    int n_constants;
    double u_min, u_max, H;
    int learn, jacobi;
    int n_diag;
    int *diag_kind, *diag_index;
    int n_params;
    lbsc_param *params;
} lbsc_native_config;

/* 0, or nonzero with the file, line and problem in err. */
int lbsc_config_read(const char *path, lbsc_native_config *out, char *err, size_t err_len);
void lbsc_config_free(lbsc_native_config *config);

#endif
