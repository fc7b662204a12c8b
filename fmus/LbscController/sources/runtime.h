/* The native controller FMU's runtime, independent of the FMI version: the export's
 * configuration (resources/lbsc_native.txt, written by lbsc_fmi/export/native.py), the
 * variables by value reference, and the life cycle with the PythonFMU export's rules
 * (lbsc_fmi/export/runtime.py): the decision for the start time taken in initialization mode
 * at the first output read (or at its exit), taken again from scratch when a watched
 * measurement or a reference input changes there; one decision per sample instant
 * t_k = t_start + k T in do_step; a communication step longer than T refused.
 *
 * Value references: FMI 2.0 numbers the variables from 0 in the order inputs, outputs,
 * parameters; FMI 3.0 gives 0 to `time` and the same order from 1 (fmi_version selects).
 * Every function returns 0, or nonzero after logging what went wrong through `log`.
 */
#ifndef LBSC_CONTROLLER_RUNTIME_H
#define LBSC_CONTROLLER_RUNTIME_H

#include <stddef.h>

enum { LBSC_LOG_OK = 0, LBSC_LOG_WARNING = 1, LBSC_LOG_ERROR = 3 };

/* status: LBSC_LOG_*; category: "logStatusWarning", "logStatusError", "logEvents" */
typedef void (*lbsc_log_fn)(void *env, int status, const char *category, const char *message);

typedef struct lbsc_runtime lbsc_runtime;

/* NULL (after logging) when the configuration in resource_dir cannot be read. */
lbsc_runtime *lbsc_runtime_new(const char *resource_dir, int fmi_version, lbsc_log_fn log,
                               void *env);
void lbsc_runtime_free(lbsc_runtime *r);
/* Back to the instantiated state: start values, no decision, no learned state. */
void lbsc_runtime_reset(lbsc_runtime *r);
void lbsc_runtime_set_debug_logging(lbsc_runtime *r, int on);

int lbsc_runtime_setup(lbsc_runtime *r, double start_time);
int lbsc_runtime_enter_initialization(lbsc_runtime *r);
int lbsc_runtime_exit_initialization(lbsc_runtime *r);
int lbsc_runtime_do_step(lbsc_runtime *r, double current_time, double step_size);
double lbsc_runtime_time(const lbsc_runtime *r);

/* By value reference; a variable of another type, an unknown reference, writing an output,
 * or a parameter after initialization is an error. Integer and Boolean values as int. */
int lbsc_runtime_get_real(lbsc_runtime *r, unsigned vr, double *value);
int lbsc_runtime_set_real(lbsc_runtime *r, unsigned vr, double value);
int lbsc_runtime_get_integer(lbsc_runtime *r, unsigned vr, int *value);
int lbsc_runtime_set_integer(lbsc_runtime *r, unsigned vr, int value);
int lbsc_runtime_get_boolean(lbsc_runtime *r, unsigned vr, int *value);
int lbsc_runtime_set_boolean(lbsc_runtime *r, unsigned vr, int value);

#endif
