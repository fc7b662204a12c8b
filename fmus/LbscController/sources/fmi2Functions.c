/*
 * The FMI 2.0 interface (Co-Simulation only) of the native LbscController FMU, over the
 * FMI-independent runtime in runtime.c. Thin wrapper: instance bookkeeping, memory callbacks,
 * logging and the resource-location URI; the life cycle, the variables and every check on them
 * live in the runtime. Modeled on the plants' fmus/common/sources/fmi2Functions.c.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "controller_token.h" /* MODEL_IDENTIFIER, MODEL_INSTANTIATION_TOKEN (generated) */
#include "fmi2Functions.h"
#include "runtime.h"

#if !defined(MODEL_IDENTIFIER) || !defined(MODEL_INSTANTIATION_TOKEN)
#error "controller_token.h must define MODEL_IDENTIFIER and MODEL_INSTANTIATION_TOKEN"
#endif

typedef struct {
    lbsc_runtime *runtime;
    fmi2CallbackFunctions callbacks;
    char *instance_name;
    int log_events;   /* fmi2OK messages ("logEvents") */
    int log_warnings; /* fmi2Warning messages; errors are always reported */
} Instance;

/* ------------------------------------------------------------------------------------------
 * Memory and logging
 * ---------------------------------------------------------------------------------------- */

static void *allocate(const fmi2CallbackFunctions *cb, size_t size) {
    if (cb != NULL && cb->allocateMemory != NULL) return cb->allocateMemory(1, size);
    return calloc(1, size);
}

static void release(const fmi2CallbackFunctions *cb, void *p) {
    if (p == NULL) return;
    if (cb != NULL && cb->freeMemory != NULL) {
        cb->freeMemory(p);
    } else {
        free(p);
    }
}

static fmi2Status status_of(int status) {
    switch (status) {
    case LBSC_LOG_OK:
        return fmi2OK;
    case LBSC_LOG_WARNING:
        return fmi2Warning;
    default:
        return fmi2Error;
    }
}

/* One complete message to the importer's logger, which takes it as a printf format: '%' is
 * escaped. */
static void emit(Instance *inst, fmi2Status status, const char *category, const char *message) {
    char escaped[2048];
    size_t i, k = 0;
    if (inst->callbacks.logger == NULL) return;
    if (status == fmi2OK && !inst->log_events) return;
    if ((status == fmi2Warning || status == fmi2Discard) && !inst->log_warnings) return;
    for (i = 0; message[i] != '\0' && k + 2 < sizeof escaped; i++) {
        if (message[i] == '%') escaped[k++] = '%';
        escaped[k++] = message[i];
    }
    escaped[k] = '\0';
    inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->instance_name, status,
                           category != NULL ? category : "logStatusError", escaped);
}

/* The runtime's log callback (env: the Instance). */
static void forward_log(void *env, int status, const char *category, const char *message) {
    if (env == NULL || message == NULL) return;
    emit((Instance *)env, status_of(status), category, message);
}

#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static void wrapper_log(Instance *inst, fmi2Status status, const char *category,
                        const char *format, ...);

static void wrapper_log(Instance *inst, fmi2Status status, const char *category,
                        const char *format, ...) {
    char message[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    emit(inst, status, category, message);
}

#define LOG_ERROR(inst, ...) wrapper_log((inst), fmi2Error, "logStatusError", __VA_ARGS__)

#define INSTANCE(c)                                                                          \
    Instance *inst = (Instance *)(c);                                                        \
    if (inst == NULL) return fmi2Error

static fmi2Status not_supported(Instance *inst, const char *function_name) {
    LOG_ERROR(inst,
              "%s is not supported by " MODEL_IDENTIFIER " (see the capability flags in "
              "modelDescription.xml).",
              function_name);
    return fmi2Error;
}

static fmi2Status co_simulation_only(Instance *inst, const char *function_name) {
    LOG_ERROR(inst,
              "%s is only available for Model Exchange instances; " MODEL_IDENTIFIER
              " is Co-Simulation only.",
              function_name);
    return fmi2Error;
}

static fmi2Status checked(int runtime_result) { return runtime_result == 0 ? fmi2OK : fmi2Error; }

/* ------------------------------------------------------------------------------------------
 * fmuResourceLocation: a file URI to a local path (as the plants' fmu_core.c)
 * ---------------------------------------------------------------------------------------- */

static int hex_value(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

static int is_ascii_letter(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); }

/* The scheme is case-insensitive (RFC 3986). */
static int starts_with_file_scheme(const char *uri) {
    static const char scheme[] = "file:";
    size_t k;
    for (k = 0; k + 1 < sizeof scheme; k++) {
        char c = uri[k];
        if (c >= 'A' && c <= 'Z') c = (char)(c - 'A' + 'a');
        if (c != scheme[k]) return 0;
    }
    return 1;
}

/* The percent-decoded local path of a file URI (malloc'd), or NULL for anything else. */
static char *path_from_file_uri(const char *uri) {
    const char *p;
    char *path;
    size_t k = 0;
    if (uri == NULL || !starts_with_file_scheme(uri)) return NULL;
    p = uri + 5;
    if (p[0] == '/' && p[1] == '/') { /* an authority: empty or localhost only */
        p += 2;
        if (strncmp(p, "localhost", 9) == 0) p += 9;
        if (*p != '/') return NULL;
    }
    if (*p != '/') return NULL;
    /* file:///C:/dir is the Windows path C:/dir */
    if (is_ascii_letter(p[1]) && (p[2] == ':' || p[2] == '|') && (p[3] == '/' || p[3] == '\0'))
        p++;
    path = (char *)malloc(strlen(p) + 1);
    if (path == NULL) return NULL;
    for (; *p != '\0' && *p != '?' && *p != '#'; p++) {
        char c = *p;
        if (c == '%' && hex_value(p[1]) >= 0 && hex_value(p[2]) >= 0) {
            c = (char)(hex_value(p[1]) * 16 + hex_value(p[2]));
            p += 2;
            if (c == '\0') {
                free(path);
                return NULL;
            }
        }
        path[k++] = c;
    }
    path[k] = '\0';
    return path;
}

/* ------------------------------------------------------------------------------------------
 * Common functions
 * ---------------------------------------------------------------------------------------- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    size_t k;
    const int on = loggingOn ? 1 : 0;
    INSTANCE(c);
    if (nCategories == 0) {
        inst->log_events = on;
        inst->log_warnings = on;
    } else {
        if (categories == NULL) {
            LOG_ERROR(inst, "fmi2SetDebugLogging: categories is NULL.");
            return fmi2Error;
        }
        for (k = 0; k < nCategories; k++) {
            const char *name = categories[k];
            if (name == NULL) {
                LOG_ERROR(inst, "fmi2SetDebugLogging: category %u is NULL.", (unsigned)k);
                return fmi2Error;
            }
            if (strcmp(name, "logEvents") == 0) {
                inst->log_events = on;
            } else if (strcmp(name, "logStatusWarning") == 0 ||
                       strcmp(name, "logStatusDiscard") == 0) {
                inst->log_warnings = on;
            } else if (strcmp(name, "logStatusError") != 0 &&
                       strcmp(name, "logStatusFatal") != 0) {
                /* (errors are always reported) */
                LOG_ERROR(inst, "fmi2SetDebugLogging: unknown log category \"%s\".", name);
                return fmi2Error;
            }
        }
    }
    lbsc_runtime_set_debug_logging(inst->runtime, inst->log_events);
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance *inst;
    const char *name = instanceName != NULL ? instanceName : MODEL_IDENTIFIER;
    size_t name_length = strlen(name);
    char *resources;
    (void)visible;

    if (functions == NULL) return NULL;
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger != NULL)
            functions->logger(functions->componentEnvironment, name, fmi2Error,
                              "logStatusError",
                              fmuType == fmi2ModelExchange
                                  ? "fmi2Instantiate: " MODEL_IDENTIFIER
                                    " supports Co-Simulation only, not Model Exchange."
                                  : "fmi2Instantiate: unknown fmuType.");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_INSTANTIATION_TOKEN) != 0) {
        if (functions->logger != NULL)
            /* A complete message (the token has no '%'): the logger takes it as a format. */
            functions->logger(functions->componentEnvironment, name, fmi2Error,
                              "logStatusError",
                              "fmi2Instantiate: the GUID does not match this binary's "
                              "(expected " MODEL_INSTANTIATION_TOKEN "); the "
                              "modelDescription.xml belongs to another build.");
        return NULL;
    }
    inst = (Instance *)allocate(functions, sizeof(Instance));
    if (inst == NULL) return NULL;
    memset(inst, 0, sizeof *inst);
    inst->callbacks = *functions;
    inst->instance_name = (char *)allocate(functions, name_length + 1);
    if (inst->instance_name == NULL) {
        release(functions, inst);
        return NULL;
    }
    memcpy(inst->instance_name, name, name_length + 1);
    inst->log_events = loggingOn ? 1 : 0;
    inst->log_warnings = 1;
    resources = path_from_file_uri(fmuResourceLocation);
    if (resources == NULL) {
        LOG_ERROR(inst,
                  "fmi2Instantiate: fmuResourceLocation \"%s\" is not a local file URI; the "
                  "controller's configuration (resources/) cannot be read.",
                  fmuResourceLocation != NULL ? fmuResourceLocation : "(null)");
        fmi2FreeInstance(inst);
        return NULL;
    }
    inst->runtime = lbsc_runtime_new(resources, 2, forward_log, inst);
    free(resources);
    if (inst->runtime == NULL) { /* (the runtime logged why) */
        fmi2FreeInstance(inst);
        return NULL;
    }
    lbsc_runtime_set_debug_logging(inst->runtime, inst->log_events);
    wrapper_log(inst, fmi2OK, "logEvents", "fmi2Instantiate: Co-Simulation instance created.");
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    fmi2CallbackFunctions callbacks;
    if (inst == NULL) return;
    if (inst->runtime != NULL) lbsc_runtime_free(inst->runtime);
    callbacks = inst->callbacks;
    release(&callbacks, inst->instance_name);
    release(&callbacks, inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    INSTANCE(c);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    return checked(lbsc_runtime_setup(inst->runtime, startTime));
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    INSTANCE(c);
    return checked(lbsc_runtime_enter_initialization(inst->runtime));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    INSTANCE(c);
    return checked(lbsc_runtime_exit_initialization(inst->runtime));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    INSTANCE(c);
    wrapper_log(inst, fmi2OK, "logEvents", "fmi2Terminate: terminated.");
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    INSTANCE(c);
    lbsc_runtime_reset(inst->runtime);
    wrapper_log(inst, fmi2OK, "logEvents", "fmi2Reset: back to the instantiated state.");
    return fmi2OK;
}

/* ------------------------------------------------------------------------------------------
 * Variable access (stops at the first error)
 * ---------------------------------------------------------------------------------------- */

static fmi2Status check_arrays(Instance *inst, const void *vr, size_t nvr, const void *value,
                               const char *function_name) {
    if (nvr == 0 || (vr != NULL && value != NULL)) return fmi2OK;
    LOG_ERROR(inst, "%s: NULL value reference or value array.", function_name);
    return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    size_t k;
    INSTANCE(c);
    if (check_arrays(inst, vr, nvr, value, "fmi2GetReal") != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++)
        if (lbsc_runtime_get_real(inst->runtime, vr[k], &value[k]) != 0) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    size_t k;
    INSTANCE(c);
    if (check_arrays(inst, vr, nvr, value, "fmi2SetReal") != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++)
        if (lbsc_runtime_set_real(inst->runtime, vr[k], value[k]) != 0) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    size_t k;
    INSTANCE(c);
    if (check_arrays(inst, vr, nvr, value, "fmi2GetInteger") != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        int v = 0;
        if (lbsc_runtime_get_integer(inst->runtime, vr[k], &v) != 0) return fmi2Error;
        value[k] = (fmi2Integer)v;
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    size_t k;
    INSTANCE(c);
    if (check_arrays(inst, vr, nvr, value, "fmi2SetInteger") != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++)
        if (lbsc_runtime_set_integer(inst->runtime, vr[k], (int)value[k]) != 0)
            return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    size_t k;
    INSTANCE(c);
    if (check_arrays(inst, vr, nvr, value, "fmi2GetBoolean") != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++) {
        int v = 0;
        if (lbsc_runtime_get_boolean(inst->runtime, vr[k], &v) != 0) return fmi2Error;
        value[k] = v ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    size_t k;
    INSTANCE(c);
    if (check_arrays(inst, vr, nvr, value, "fmi2SetBoolean") != fmi2OK) return fmi2Error;
    for (k = 0; k < nvr; k++)
        if (lbsc_runtime_set_boolean(inst->runtime, vr[k], value[k] != fmi2False ? 1 : 0) != 0)
            return fmi2Error;
    return fmi2OK;
}

static fmi2Status no_strings(Instance *inst, size_t nvr, const char *function_name) {
    if (nvr == 0) return fmi2OK;
    LOG_ERROR(inst, "%s: " MODEL_IDENTIFIER " has no variables of type String.",
              function_name);
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    INSTANCE(c);
    (void)vr;
    (void)value;
    return no_strings(inst, nvr, "fmi2GetString");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    INSTANCE(c);
    (void)vr;
    (void)value;
    return no_strings(inst, nvr, "fmi2SetString");
}

/* ------------------------------------------------------------------------------------------
 * FMU state and directional derivatives: not supported
 * ---------------------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    INSTANCE(c);
    (void)FMUstate;
    return not_supported(inst, "fmi2GetFMUstate (canGetAndSetFMUstate=false)");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    INSTANCE(c);
    (void)FMUstate;
    return not_supported(inst, "fmi2SetFMUstate (canGetAndSetFMUstate=false)");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    INSTANCE(c);
    (void)FMUstate;
    return not_supported(inst, "fmi2FreeFMUstate (canGetAndSetFMUstate=false)");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    INSTANCE(c);
    (void)FMUstate;
    (void)size;
    return not_supported(inst, "fmi2SerializedFMUstateSize (canSerializeFMUstate=false)");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    INSTANCE(c);
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return not_supported(inst, "fmi2SerializeFMUstate (canSerializeFMUstate=false)");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    INSTANCE(c);
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return not_supported(inst, "fmi2DeSerializeFMUstate (canSerializeFMUstate=false)");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    INSTANCE(c);
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return not_supported(inst,
                         "fmi2GetDirectionalDerivative (providesDirectionalDerivative=false)");
}

/* ------------------------------------------------------------------------------------------
 * Model Exchange: not provided (Co-Simulation only)
 * ---------------------------------------------------------------------------------------- */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    INSTANCE(c);
    return co_simulation_only(inst, "fmi2EnterEventMode");
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    INSTANCE(c);
    (void)eventInfo;
    return co_simulation_only(inst, "fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    INSTANCE(c);
    return co_simulation_only(inst, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return co_simulation_only(inst, "fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    INSTANCE(c);
    (void)time;
    return co_simulation_only(inst, "fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    INSTANCE(c);
    (void)x;
    (void)nx;
    return co_simulation_only(inst, "fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    INSTANCE(c);
    (void)derivatives;
    (void)nx;
    return co_simulation_only(inst, "fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    INSTANCE(c);
    (void)eventIndicators;
    (void)ni;
    return co_simulation_only(inst, "fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    INSTANCE(c);
    (void)x;
    (void)nx;
    return co_simulation_only(inst, "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    INSTANCE(c);
    (void)x_nominal;
    (void)nx;
    return co_simulation_only(inst, "fmi2GetNominalsOfContinuousStates");
}

/* ------------------------------------------------------------------------------------------
 * Co-Simulation
 * ---------------------------------------------------------------------------------------- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    INSTANCE(c);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return not_supported(inst, "fmi2SetRealInputDerivatives (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    INSTANCE(c);
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return not_supported(inst, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    INSTANCE(c);
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    return checked(
        lbsc_runtime_do_step(inst->runtime, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    INSTANCE(c);
    return not_supported(inst, "fmi2CancelStep (doStep is synchronous)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    INSTANCE(c);
    if (value == NULL) return fmi2Error;
    if (s == fmi2DoStepStatus) {
        *value = fmi2OK;
        return fmi2OK;
    }
    return not_supported(inst, "fmi2GetStatus for this status kind");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE(c);
    if (value == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = lbsc_runtime_time(inst->runtime);
        return fmi2OK;
    }
    return not_supported(inst, "fmi2GetRealStatus for this status kind");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    INSTANCE(c);
    (void)s;
    (void)value;
    return not_supported(inst, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE(c);
    if (value == NULL) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = fmi2False;
        return fmi2OK;
    }
    return not_supported(inst, "fmi2GetBooleanStatus for this status kind");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    INSTANCE(c);
    (void)s;
    (void)value;
    return not_supported(inst, "fmi2GetStringStatus");
}
