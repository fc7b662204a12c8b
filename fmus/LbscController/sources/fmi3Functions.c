/*
 * The FMI 3.0 interface (Co-Simulation only, without event mode) of the native LbscController
 * FMU, over the FMI-independent runtime in runtime.c. Thin wrapper: instance bookkeeping and
 * logging; the life cycle, the variables and every check on them live in the runtime. Modeled
 * on the plants' fmus/common/sources/fmi3Functions.c.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "controller_token.h" /* MODEL_IDENTIFIER, MODEL_INSTANTIATION_TOKEN (generated) */
#include "fmi3Functions.h"
#include "runtime.h"

#if !defined(MODEL_IDENTIFIER) || !defined(MODEL_INSTANTIATION_TOKEN)
#error "controller_token.h must define MODEL_IDENTIFIER and MODEL_INSTANTIATION_TOKEN"
#endif

typedef struct {
    lbsc_runtime *runtime;
    char *instance_name;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
    int log_events;   /* fmi3OK messages ("logEvents") */
    int log_warnings; /* fmi3Warning messages; errors are always reported */
} Instance;

/* ------------------------------------------------------------------------------------------
 * Logging
 * ---------------------------------------------------------------------------------------- */

static fmi3Status status_of(int status) {
    switch (status) {
    case LBSC_LOG_OK:
        return fmi3OK;
    case LBSC_LOG_WARNING:
        return fmi3Warning;
    default:
        return fmi3Error;
    }
}

static void emit(Instance *inst, fmi3Status status, const char *category, const char *message) {
    if (inst->log_message == NULL) return;
    if (status == fmi3OK && !inst->log_events) return;
    if ((status == fmi3Warning || status == fmi3Discard) && !inst->log_warnings) return;
    inst->log_message(inst->environment, status,
                      category != NULL ? category : "logStatusError", message);
}

/* The runtime's log callback (env: the Instance). */
static void forward_log(void *env, int status, const char *category, const char *message) {
    if (env == NULL || message == NULL) return;
    emit((Instance *)env, status_of(status), category, message);
}

#if defined(__GNUC__)
__attribute__((format(printf, 4, 5)))
#endif
static void wrapper_log(Instance *inst, fmi3Status status, const char *category,
                        const char *format, ...);

static void wrapper_log(Instance *inst, fmi3Status status, const char *category,
                        const char *format, ...) {
    char message[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    emit(inst, status, category, message);
}

#define LOG_ERROR(inst, ...) wrapper_log((inst), fmi3Error, "logStatusError", __VA_ARGS__)

#define INSTANCE(instance)                                                                   \
    Instance *inst = (Instance *)(instance);                                                 \
    if (inst == NULL) return fmi3Error

static fmi3Status error(Instance *inst, const char *message) {
    LOG_ERROR(inst, "%s", message);
    return fmi3Error;
}

static fmi3Status not_supported(Instance *inst, const char *function_name) {
    LOG_ERROR(inst,
              "%s is not supported by " MODEL_IDENTIFIER " (see the capability flags in "
              "modelDescription.xml).",
              function_name);
    return fmi3Error;
}

static fmi3Status model_exchange_only(Instance *inst, const char *function_name) {
    LOG_ERROR(inst,
              "%s is only available for Model Exchange instances; " MODEL_IDENTIFIER
              " is Co-Simulation only.",
              function_name);
    return fmi3Error;
}

static fmi3Status no_event_mode(Instance *inst, const char *function_name) {
    LOG_ERROR(inst,
              "%s: " MODEL_IDENTIFIER " has no event mode (Co-Simulation with "
              "eventModeUsed = false, no clocks, no discrete states).",
              function_name);
    return fmi3Error;
}

static fmi3Status checked(int runtime_result) { return runtime_result == 0 ? fmi3OK : fmi3Error; }

/* ------------------------------------------------------------------------------------------
 * Inquire version numbers, logging, instantiation
 * ---------------------------------------------------------------------------------------- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    size_t k;
    const int on = loggingOn ? 1 : 0;
    INSTANCE(instance);
    if (nCategories == 0) {
        inst->log_events = on;
        inst->log_warnings = on;
    } else {
        if (categories == NULL) return error(inst, "fmi3SetDebugLogging: categories is NULL.");
        for (k = 0; k < nCategories; k++) {
            const char *name = categories[k];
            if (name == NULL) {
                LOG_ERROR(inst, "fmi3SetDebugLogging: category %u is NULL.", (unsigned)k);
                return fmi3Error;
            }
            if (strcmp(name, "logEvents") == 0) {
                inst->log_events = on;
            } else if (strcmp(name, "logStatusWarning") == 0 ||
                       strcmp(name, "logStatusDiscard") == 0) {
                inst->log_warnings = on;
            } else if (strcmp(name, "logStatusError") != 0 &&
                       strcmp(name, "logStatusFatal") != 0) {
                /* (errors are always reported) */
                LOG_ERROR(inst, "fmi3SetDebugLogging: unknown log category \"%s\".", name);
                return fmi3Error;
            }
        }
    }
    lbsc_runtime_set_debug_logging(inst->runtime, inst->log_events);
    return fmi3OK;
}

static void reject(fmi3InstanceEnvironment environment, fmi3LogMessageCallback log_message,
                   const char *message) {
    if (log_message != NULL) log_message(environment, fmi3Error, "logStatusError", message);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    reject(instanceEnvironment, logMessage,
           "fmi3InstantiateModelExchange: " MODEL_IDENTIFIER
           " supports Co-Simulation only, not Model Exchange.");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance *inst;
    const char *name = instanceName != NULL ? instanceName : MODEL_IDENTIFIER;
    size_t name_length = strlen(name);
    (void)visible;
    (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;

    if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_INSTANTIATION_TOKEN) != 0) {
        reject(instanceEnvironment, logMessage,
               "fmi3InstantiateCoSimulation: the instantiationToken does not match this "
               "binary's (expected " MODEL_INSTANTIATION_TOKEN "); the modelDescription.xml "
               "belongs to another build.");
        return NULL;
    }
    if (eventModeUsed) {
        reject(instanceEnvironment, logMessage,
               "fmi3InstantiateCoSimulation: " MODEL_IDENTIFIER " has no event mode "
               "(hasEventMode=false); instantiate it with eventModeUsed = false.");
        return NULL;
    }
    if (resourcePath == NULL) {
        reject(instanceEnvironment, logMessage,
               "fmi3InstantiateCoSimulation: no resourcePath; the controller's configuration "
               "(resources/) cannot be read.");
        return NULL;
    }
    inst = (Instance *)calloc(1, sizeof(Instance));
    if (inst == NULL) return NULL;
    inst->instance_name = (char *)calloc(name_length + 1, 1);
    if (inst->instance_name == NULL) {
        free(inst);
        return NULL;
    }
    memcpy(inst->instance_name, name, name_length + 1);
    inst->environment = instanceEnvironment;
    inst->log_message = logMessage;
    inst->log_events = loggingOn ? 1 : 0;
    inst->log_warnings = 1;
    inst->runtime = lbsc_runtime_new(resourcePath, 3, forward_log, inst);
    if (inst->runtime == NULL) { /* (the runtime logged why) */
        free(inst->instance_name);
        free(inst);
        return NULL;
    }
    lbsc_runtime_set_debug_logging(inst->runtime, inst->log_events);
    wrapper_log(inst, fmi3OK, "logEvents",
                "fmi3InstantiateCoSimulation: Co-Simulation instance \"%s\" created.", name);
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    reject(instanceEnvironment, logMessage,
           "fmi3InstantiateScheduledExecution: " MODEL_IDENTIFIER
           " does not support Scheduled Execution.");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (inst == NULL) return;
    if (inst->runtime != NULL) lbsc_runtime_free(inst->runtime);
    free(inst->instance_name);
    free(inst);
}

/* ------------------------------------------------------------------------------------------
 * Initialization, events, termination, reset
 * ---------------------------------------------------------------------------------------- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    INSTANCE(instance);
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (lbsc_runtime_setup(inst->runtime, startTime) != 0) return fmi3Error;
    return checked(lbsc_runtime_enter_initialization(inst->runtime));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE(instance);
    /* eventModeUsed = false: the instance is now in step mode. */
    return checked(lbsc_runtime_exit_initialization(inst->runtime));
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    INSTANCE(instance);
    return no_event_mode(inst, "fmi3EnterEventMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    INSTANCE(instance);
    wrapper_log(inst, fmi3OK, "logEvents", "fmi3Terminate: terminated.");
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    INSTANCE(instance);
    lbsc_runtime_reset(inst->runtime);
    wrapper_log(inst, fmi3OK, "logEvents", "fmi3Reset: back to the instantiated state.");
    return fmi3OK;
}

/* ------------------------------------------------------------------------------------------
 * Getting and setting variable values (scalars only; stops at the first error)
 * ---------------------------------------------------------------------------------------- */

static fmi3Status check_arrays(Instance *inst, const void *vr, size_t nvr, const void *values,
                               size_t n_values, const char *function_name) {
    if (n_values != nvr) {
        LOG_ERROR(inst,
                  "%s: nValues (%u) must equal nValueReferences (%u); all variables are "
                  "scalars.",
                  function_name, (unsigned)n_values, (unsigned)nvr);
        return fmi3Error;
    }
    if (nvr == 0 || (vr != NULL && values != NULL)) return fmi3OK;
    LOG_ERROR(inst, "%s: NULL value reference or value array.", function_name);
    return fmi3Error;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    size_t k;
    INSTANCE(instance);
    if (check_arrays(inst, valueReferences, nValueReferences, values, nValues,
                     "fmi3GetFloat64") != fmi3OK)
        return fmi3Error;
    for (k = 0; k < nValueReferences; k++)
        if (lbsc_runtime_get_real(inst->runtime, valueReferences[k], &values[k]) != 0)
            return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    size_t k;
    INSTANCE(instance);
    if (check_arrays(inst, valueReferences, nValueReferences, values, nValues,
                     "fmi3SetFloat64") != fmi3OK)
        return fmi3Error;
    for (k = 0; k < nValueReferences; k++)
        if (lbsc_runtime_set_real(inst->runtime, valueReferences[k], values[k]) != 0)
            return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues) {
    size_t k;
    INSTANCE(instance);
    if (check_arrays(inst, valueReferences, nValueReferences, values, nValues,
                     "fmi3GetInt32") != fmi3OK)
        return fmi3Error;
    for (k = 0; k < nValueReferences; k++) {
        int v = 0;
        if (lbsc_runtime_get_integer(inst->runtime, valueReferences[k], &v) != 0)
            return fmi3Error;
        values[k] = (fmi3Int32)v;
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues) {
    size_t k;
    INSTANCE(instance);
    if (check_arrays(inst, valueReferences, nValueReferences, values, nValues,
                     "fmi3SetInt32") != fmi3OK)
        return fmi3Error;
    for (k = 0; k < nValueReferences; k++)
        if (lbsc_runtime_set_integer(inst->runtime, valueReferences[k], (int)values[k]) != 0)
            return fmi3Error;
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues) {
    size_t k;
    INSTANCE(instance);
    if (check_arrays(inst, valueReferences, nValueReferences, values, nValues,
                     "fmi3GetBoolean") != fmi3OK)
        return fmi3Error;
    for (k = 0; k < nValueReferences; k++) {
        int v = 0;
        if (lbsc_runtime_get_boolean(inst->runtime, valueReferences[k], &v) != 0)
            return fmi3Error;
        values[k] = v ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues) {
    size_t k;
    INSTANCE(instance);
    if (check_arrays(inst, valueReferences, nValueReferences, values, nValues,
                     "fmi3SetBoolean") != fmi3OK)
        return fmi3Error;
    for (k = 0; k < nValueReferences; k++)
        if (lbsc_runtime_set_boolean(inst->runtime, valueReferences[k], values[k] ? 1 : 0) != 0)
            return fmi3Error;
    return fmi3OK;
}

static fmi3Status no_variables(Instance *inst, size_t nvr, const char *type_name) {
    if (nvr == 0) return fmi3OK;
    LOG_ERROR(inst, MODEL_IDENTIFIER " has no variables of type %s.", type_name);
    return fmi3Error;
}

#define NO_GETTER(function, type, type_name)                                                 \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[],   \
                        size_t nValueReferences, type values[], size_t nValues) {            \
        INSTANCE(instance);                                                                  \
        (void)valueReferences;                                                               \
        (void)values;                                                                        \
        (void)nValues;                                                                       \
        return no_variables(inst, nValueReferences, type_name);                              \
    }

#define NO_SETTER(function, type, type_name)                                                 \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[],   \
                        size_t nValueReferences, const type values[], size_t nValues) {      \
        INSTANCE(instance);                                                                  \
        (void)valueReferences;                                                               \
        (void)values;                                                                        \
        (void)nValues;                                                                       \
        return no_variables(inst, nValueReferences, type_name);                              \
    }

NO_GETTER(fmi3GetFloat32, fmi3Float32, "Float32")
NO_GETTER(fmi3GetInt8, fmi3Int8, "Int8")
NO_GETTER(fmi3GetUInt8, fmi3UInt8, "UInt8")
NO_GETTER(fmi3GetInt16, fmi3Int16, "Int16")
NO_GETTER(fmi3GetUInt16, fmi3UInt16, "UInt16")
NO_GETTER(fmi3GetUInt32, fmi3UInt32, "UInt32")
NO_GETTER(fmi3GetInt64, fmi3Int64, "Int64")
NO_GETTER(fmi3GetUInt64, fmi3UInt64, "UInt64")
NO_GETTER(fmi3GetString, fmi3String, "String")
NO_SETTER(fmi3SetFloat32, fmi3Float32, "Float32")
NO_SETTER(fmi3SetInt8, fmi3Int8, "Int8")
NO_SETTER(fmi3SetUInt8, fmi3UInt8, "UInt8")
NO_SETTER(fmi3SetInt16, fmi3Int16, "Int16")
NO_SETTER(fmi3SetUInt16, fmi3UInt16, "UInt16")
NO_SETTER(fmi3SetUInt32, fmi3UInt32, "UInt32")
NO_SETTER(fmi3SetInt64, fmi3Int64, "Int64")
NO_SETTER(fmi3SetUInt64, fmi3UInt64, "UInt64")
NO_SETTER(fmi3SetString, fmi3String, "String")

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_variables(inst, nValueReferences, "Binary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_variables(inst, nValueReferences, "Binary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)values;
    return no_variables(inst, nValueReferences, "Clock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)values;
    return no_variables(inst, nValueReferences, "Clock");
}

/* ------------------------------------------------------------------------------------------
 * Variable dependencies, partial derivatives, FMU state: not supported
 * ---------------------------------------------------------------------------------------- */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    INSTANCE(instance);
    (void)valueReference;
    (void)nDependencies;
    return not_supported(inst, "fmi3GetNumberOfVariableDependencies (use the ModelStructure)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    INSTANCE(instance);
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return not_supported(inst, "fmi3GetVariableDependencies (use the ModelStructure)");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    INSTANCE(instance);
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return not_supported(inst,
                         "fmi3GetDirectionalDerivative (providesDirectionalDerivatives=false)");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    INSTANCE(instance);
    (void)unknowns;
    (void)nUnknowns;
    (void)knowns;
    (void)nKnowns;
    (void)seed;
    (void)nSeed;
    (void)sensitivity;
    (void)nSensitivity;
    return not_supported(inst, "fmi3GetAdjointDerivative (providesAdjointDerivatives=false)");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE(instance);
    (void)FMUState;
    return not_supported(inst, "fmi3GetFMUState (canGetAndSetFMUState=false)");
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    INSTANCE(instance);
    (void)FMUState;
    return not_supported(inst, "fmi3SetFMUState (canGetAndSetFMUState=false)");
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE(instance);
    (void)FMUState;
    return not_supported(inst, "fmi3FreeFMUState (canGetAndSetFMUState=false)");
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    INSTANCE(instance);
    (void)FMUState;
    (void)size;
    return not_supported(inst, "fmi3SerializedFMUStateSize (canSerializeFMUState=false)");
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    INSTANCE(instance);
    (void)FMUState;
    (void)serializedState;
    (void)size;
    return not_supported(inst, "fmi3SerializeFMUState (canSerializeFMUState=false)");
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    INSTANCE(instance);
    (void)serializedState;
    (void)size;
    (void)FMUState;
    return not_supported(inst, "fmi3DeserializeFMUState (canSerializeFMUState=false)");
}

/* ------------------------------------------------------------------------------------------
 * Configuration mode, clocks, discrete states: not used by this FMU
 * ---------------------------------------------------------------------------------------- */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    INSTANCE(instance);
    return not_supported(inst, "fmi3EnterConfigurationMode (no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    INSTANCE(instance);
    return not_supported(inst, "fmi3ExitConfigurationMode (no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)intervals;
    (void)qualifiers;
    return no_variables(inst, nValueReferences, "Clock");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return no_variables(inst, nValueReferences, "Clock");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)shifts;
    return no_variables(inst, nValueReferences, "Clock");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    return no_variables(inst, nValueReferences, "Clock");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)intervals;
    return no_variables(inst, nValueReferences, "Clock");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    return no_variables(inst, nValueReferences, "Clock");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)shifts;
    return no_variables(inst, nValueReferences, "Clock");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)counters;
    (void)resolutions;
    return no_variables(inst, nValueReferences, "Clock");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    INSTANCE(instance);
    return no_event_mode(inst, "fmi3EvaluateDiscreteStates");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    INSTANCE(instance);
    (void)discreteStatesNeedUpdate;
    (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined;
    (void)nextEventTime;
    return no_event_mode(inst, "fmi3UpdateDiscreteStates");
}

/* ------------------------------------------------------------------------------------------
 * Model Exchange: not provided (Co-Simulation only)
 * ---------------------------------------------------------------------------------------- */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    INSTANCE(instance);
    return model_exchange_only(inst, "fmi3EnterContinuousTimeMode");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    (void)enterEventMode;
    (void)terminateSimulation;
    return model_exchange_only(inst, "fmi3CompletedIntegratorStep");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    INSTANCE(instance);
    (void)time;
    return model_exchange_only(inst, "fmi3SetTime");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    INSTANCE(instance);
    (void)continuousStates;
    (void)nContinuousStates;
    return model_exchange_only(inst, "fmi3SetContinuousStates");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    INSTANCE(instance);
    (void)derivatives;
    (void)nContinuousStates;
    return model_exchange_only(inst, "fmi3GetContinuousStateDerivatives");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    INSTANCE(instance);
    (void)eventIndicators;
    (void)nEventIndicators;
    return model_exchange_only(inst, "fmi3GetEventIndicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    INSTANCE(instance);
    (void)continuousStates;
    (void)nContinuousStates;
    return model_exchange_only(inst, "fmi3GetContinuousStates");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    INSTANCE(instance);
    (void)nominals;
    (void)nContinuousStates;
    return model_exchange_only(inst, "fmi3GetNominalsOfContinuousStates");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    INSTANCE(instance);
    (void)nEventIndicators;
    return model_exchange_only(inst, "fmi3GetNumberOfEventIndicators");
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    INSTANCE(instance);
    (void)nContinuousStates;
    return model_exchange_only(inst, "fmi3GetNumberOfContinuousStates");
}

/* ------------------------------------------------------------------------------------------
 * Co-Simulation
 * ---------------------------------------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    INSTANCE(instance);
    return fmi3OK; /* (already in step mode after initialization: no event mode) */
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    INSTANCE(instance);
    (void)valueReferences;
    (void)nValueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    return not_supported(inst, "fmi3GetOutputDerivatives (maxOutputDerivativeOrder=0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    fmi3Status status;
    INSTANCE(instance);
    (void)noSetFMUStatePriorToCurrentPoint;
    status = checked(
        lbsc_runtime_do_step(inst->runtime, currentCommunicationPoint, communicationStepSize));
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = lbsc_runtime_time(inst->runtime);
    return status;
}

/* ------------------------------------------------------------------------------------------
 * Scheduled Execution: not supported
 * ---------------------------------------------------------------------------------------- */

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    INSTANCE(instance);
    (void)clockReference;
    (void)activationTime;
    return not_supported(inst, "fmi3ActivateModelPartition");
}
