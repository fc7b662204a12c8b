/* EngineFloor: an FMI 2.0 co-simulation binary that computes nothing.
 *
 * `lbsc-fmi bench engines` packs it under a controller FMU's own modelDescription.xml (the
 * same variables, value references and model identifier), so an engine runs the same
 * interface with the same calls and the FMU's share of a step is nil. What the engine then
 * costs per step is its own floor: no controller FMU, however fast, can step below it.
 *
 * Every set value is kept by value reference and read back as it was set; a value never set
 * reads as 0 (or "" for a string). doStep only checks its arguments. Model Exchange, FMU
 * state and derivatives are not provided (fmi2Error), as the model description says none of
 * them.
 */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    double *reals;
    int *integers;
    size_t size; /* entries in reals and integers (booleans share integers) */
    fmi2CallbackFunctions callbacks;
    fmi2String name;
} Floor;

static fmi2Status grow(Floor *floor, const fmi2ValueReference vr[], size_t nvr) {
    size_t needed = floor->size;
    for (size_t i = 0; i < nvr; i++) {
        if ((size_t)vr[i] + 1 > needed) needed = (size_t)vr[i] + 1;
    }
    if (needed == floor->size) return fmi2OK;
    double *reals = realloc(floor->reals, needed * sizeof *reals);
    if (!reals) return fmi2Error;
    floor->reals = reals;
    int *integers = realloc(floor->integers, needed * sizeof *integers);
    if (!integers) return fmi2Error;
    floor->integers = integers;
    memset(reals + floor->size, 0, (needed - floor->size) * sizeof *reals);
    memset(integers + floor->size, 0, (needed - floor->size) * sizeof *integers);
    floor->size = needed;
    return fmi2OK;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c, (void)on, (void)n, (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String token,
                              fmi2String resources, const fmi2CallbackFunctions *callbacks,
                              fmi2Boolean visible, fmi2Boolean logging) {
    (void)token, (void)resources, (void)visible, (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    Floor *floor = calloc(1, sizeof *floor);
    if (!floor) return NULL;
    if (callbacks) floor->callbacks = *callbacks;
    floor->name = name;
    return floor;
}

void fmi2FreeInstance(fmi2Component c) {
    Floor *floor = c;
    if (!floor) return;
    free(floor->reals);
    free(floor->integers);
    free(floor);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined, (void)tol, (void)start, (void)stop_defined, (void)stop;
    return c ? fmi2OK : fmi2Error;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }
fmi2Status fmi2Terminate(fmi2Component c) { return c ? fmi2OK : fmi2Error; }

fmi2Status fmi2Reset(fmi2Component c) {
    Floor *floor = c;
    if (!floor) return fmi2Error;
    memset(floor->reals, 0, floor->size * sizeof *floor->reals);
    memset(floor->integers, 0, floor->size * sizeof *floor->integers);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Floor *floor = c;
    if (!floor || grow(floor, vr, nvr) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) value[i] = floor->reals[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Floor *floor = c;
    if (!floor || grow(floor, vr, nvr) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) floor->reals[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Floor *floor = c;
    if (!floor || grow(floor, vr, nvr) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) value[i] = floor->integers[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Floor *floor = c;
    if (!floor || grow(floor, vr, nvr) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) floor->integers[vr[i]] = value[i];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    return fmi2GetInteger(c, vr, nvr, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    return fmi2SetInteger(c, vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr;
    if (!c) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) value[i] = "";
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr, (void)nvr, (void)value;
    return c ? fmi2OK : fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior_state) {
    (void)t, (void)no_prior_state;
    return c && h >= 0 ? fmi2OK : fmi2Error;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return c ? fmi2OK : fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s;
    if (!c) return fmi2Error;
    *value = fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s;
    if (!c) return fmi2Error;
    *value = fmi2False; /* fmi2Terminated: never */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

/* Not provided: FMU state, derivatives, Model Exchange. C99 wants parameter names in a
 * definition; these ignore theirs. */
#if defined(__GNUC__)
#pragma GCC diagnostic ignored "-Wunused-parameter"
#endif
#define NOT_PROVIDED(declaration) \
    declaration { return fmi2Error; }

NOT_PROVIDED(fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s))
NOT_PROVIDED(fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s))
NOT_PROVIDED(fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s))
NOT_PROVIDED(fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n))
NOT_PROVIDED(fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[],
                                               size_t n))
NOT_PROVIDED(fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                                 fmi2FMUstate *s))
NOT_PROVIDED(fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                      const fmi2ValueReference u[], size_t nu,
                                                      const fmi2ValueReference z[], size_t nz,
                                                      const fmi2Real du[], fmi2Real dz[]))
NOT_PROVIDED(fmi2Status fmi2SetRealInputDerivatives(fmi2Component c,
                                                     const fmi2ValueReference vr[], size_t n,
                                                     const fmi2Integer order[],
                                                     const fmi2Real value[]))
NOT_PROVIDED(fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,
                                                      const fmi2ValueReference vr[], size_t n,
                                                      const fmi2Integer order[],
                                                      fmi2Real value[]))
NOT_PROVIDED(fmi2Status fmi2EnterEventMode(fmi2Component c))
NOT_PROVIDED(fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info))
NOT_PROVIDED(fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c))
NOT_PROVIDED(fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set,
                                                     fmi2Boolean *enter, fmi2Boolean *term))
NOT_PROVIDED(fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t))
NOT_PROVIDED(fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n))
NOT_PROVIDED(fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n))
NOT_PROVIDED(fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n))
NOT_PROVIDED(fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n))
NOT_PROVIDED(fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[],
                                                           size_t n))
