/*
 * FMI 2.0 co-simulation interface of the SAM damping controller (sam_controller.c holds the
 * equations and the output-timing convention).
 *
 * Every instance owns all its data (no globals): any number of instances per process.
 * FMU states are copies of SamControllerState; serialised, they are its bytes (same FMU
 * build and platform only, as FMI 2.0 allows). Errors are always reported through the
 * logger (category logStatusError), whatever the debug-logging setting; info messages only
 * when logging is on. A value rejected by fmi2SetReal is not applied.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "sam_controller.h"

typedef enum {
    MODE_INSTANTIATED,
    MODE_INITIALIZATION,
    MODE_STEP,
    MODE_TERMINATED
} Mode;

typedef struct {
    SamControllerState state;
    Mode mode;
    int logging_on;
    char *instance_name;
    fmi2CallbackFunctions callbacks;
} Instance;

static void log_message(const Instance *instance, fmi2Status status, const char *category,
                        const char *format, ...) {
    char text[512];
    va_list args;
    if (instance == NULL || instance->callbacks.logger == NULL) return;
    if (status == fmi2OK && !instance->logging_on) return;
    va_start(args, format);
    vsnprintf(text, sizeof(text), format, args);
    va_end(args);
    instance->callbacks.logger(instance->callbacks.componentEnvironment,
                               instance->instance_name, status, category, "%s", text);
}

#define LOG_ERROR(instance, ...) log_message(instance, fmi2Error, "logStatusError", __VA_ARGS__)

static fmi2Status not_supported(fmi2Component c, const char *function) {
    LOG_ERROR((Instance *)c, "%s is not supported by this co-simulation FMU", function);
    return fmi2Error;
}

static void *allocate(const Instance *instance, size_t size) {
    if (instance->callbacks.allocateMemory != NULL)
        return instance->callbacks.allocateMemory(1, size);
    return calloc(1, size);
}

static void release(const Instance *instance, void *memory) {
    if (memory == NULL) return;
    if (instance->callbacks.freeMemory != NULL) instance->callbacks.freeMemory(memory);
    else free(memory);
}

/* ---------------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *instance = (Instance *)c;
    (void)nCategories;
    (void)categories;
    if (instance == NULL) return fmi2Error;
    instance->logging_on = loggingOn ? 1 : 0;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance *instance;
    Instance probe;
    const char *name = instanceName != NULL ? instanceName : "";
    (void)fmuResourceLocation;
    (void)visible;
    memset(&probe, 0, sizeof(probe));
    if (functions != NULL) probe.callbacks = *functions;
    probe.instance_name = (char *)name;
    if (fmuType != fmi2CoSimulation) {
        LOG_ERROR(&probe, "this FMU supports co-simulation only, not model exchange");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, SAM_CONTROLLER_INSTANTIATION_TOKEN) != 0) {
        LOG_ERROR(&probe, "GUID %s does not match this FMU's %s", fmuGUID ? fmuGUID : "(null)",
                  SAM_CONTROLLER_INSTANTIATION_TOKEN);
        return NULL;
    }
    instance = (Instance *)allocate(&probe, sizeof(Instance));
    if (instance == NULL) {
        LOG_ERROR(&probe, "out of memory");
        return NULL;
    }
    memset(instance, 0, sizeof(*instance));
    instance->callbacks = probe.callbacks;
    instance->instance_name = (char *)allocate(&probe, strlen(name) + 1);
    if (instance->instance_name == NULL) {
        LOG_ERROR(&probe, "out of memory");
        release(&probe, instance);
        return NULL;
    }
    strcpy(instance->instance_name, name);
    instance->logging_on = loggingOn ? 1 : 0;
    instance->mode = MODE_INSTANTIATED;
    sam_controller_init(&instance->state);
    return instance;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *instance = (Instance *)c;
    fmi2CallbackFunctions callbacks;
    Instance holder;
    if (instance == NULL) return;
    callbacks = instance->callbacks;
    memset(&holder, 0, sizeof(holder));
    holder.callbacks = callbacks;
    release(&holder, instance->instance_name);
    release(&holder, instance);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *instance = (Instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (instance == NULL) return fmi2Error;
    if (instance->mode != MODE_INSTANTIATED) {
        LOG_ERROR(instance, "fmi2SetupExperiment is only allowed after fmi2Instantiate");
        return fmi2Error;
    }
    if (!isfinite(startTime)) {
        LOG_ERROR(instance, "startTime = %.17g must be finite", startTime);
        return fmi2Error;
    }
    instance->state.start_time = startTime;
    instance->state.samples = 0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (instance->mode != MODE_INSTANTIATED) {
        LOG_ERROR(instance, "fmi2EnterInitializationMode is only allowed after fmi2Instantiate");
        return fmi2Error;
    }
    instance->mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (instance->mode != MODE_INITIALIZATION) {
        LOG_ERROR(instance, "fmi2ExitInitializationMode called outside initialization mode");
        return fmi2Error;
    }
    instance->mode = MODE_STEP;
    log_message(instance, fmi2OK, "logEvents", "initialized at t = %.17g s, h = %.17g s",
                sam_controller_time(&instance->state), SAM_CONTROLLER_SAMPLE_PERIOD);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    instance->mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    sam_controller_init(&instance->state);
    instance->mode = MODE_INSTANTIATED;
    return fmi2OK;
}

/* ---------------------------------------------------------------- get and set */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *instance = (Instance *)c;
    unsigned int bad = 0;
    if (instance == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        LOG_ERROR(instance, "fmi2GetReal: NULL array");
        return fmi2Error;
    }
    if (sam_controller_get_values(&instance->state, vr, nvr, value, 2, &bad)) {
        LOG_ERROR(instance, "fmi2GetReal: unknown value reference %u", bad);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *instance = (Instance *)c;
    char message[384];
    size_t i;
    if (instance == NULL) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        LOG_ERROR(instance, "fmi2SetReal: NULL array");
        return fmi2Error;
    }
    if (instance->mode == MODE_TERMINATED) {
        LOG_ERROR(instance, "fmi2SetReal is not allowed after fmi2Terminate");
        return fmi2Error;
    }
    for (i = 0; i < nvr; i++) {
        const SamVariableKind kind = sam_controller_kind(vr[i], 2);
        const int initializing = instance->mode != MODE_STEP;
        if (kind == SAM_KIND_FIXED_PARAMETER && !initializing) {
            LOG_ERROR(instance, "fmi2SetReal: value reference %u is a fixed parameter: it can "
                      "only be set before fmi2ExitInitializationMode", vr[i]);
            return fmi2Error;
        }
        if (kind != SAM_KIND_INPUT && kind != SAM_KIND_TUNABLE_PARAMETER &&
            kind != SAM_KIND_FIXED_PARAMETER) {
            LOG_ERROR(instance, "fmi2SetReal: value reference %u is not an input or a "
                      "parameter: it cannot be set", vr[i]);
            return fmi2Error;
        }
        if (sam_controller_set(&instance->state, vr[i], value[i], initializing, message,
                               sizeof(message))) {
            LOG_ERROR(instance, "fmi2SetReal: %s", message);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    return not_supported(c, "fmi2GetInteger (the FMU has no Integer variables)");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    return not_supported(c, "fmi2GetBoolean (the FMU has no Boolean variables)");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    return not_supported(c, "fmi2GetString (the FMU has no String variables)");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    return not_supported(c, "fmi2SetInteger (the FMU has no Integer variables)");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    return not_supported(c, "fmi2SetBoolean (the FMU has no Boolean variables)");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr; (void)value;
    if (nvr == 0) return fmi2OK;
    return not_supported(c, "fmi2SetString (the FMU has no String variables)");
}

/* ---------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *instance = (Instance *)c;
    SamControllerState *copy;
    if (instance == NULL || FMUstate == NULL) return fmi2Error;
    copy = (SamControllerState *)*FMUstate;
    if (copy == NULL) {
        copy = (SamControllerState *)allocate(instance, sizeof(SamControllerState));
        if (copy == NULL) {
            LOG_ERROR(instance, "fmi2GetFMUstate: out of memory");
            return fmi2Error;
        }
    }
    memcpy(copy, &instance->state, sizeof(SamControllerState));
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *instance = (Instance *)c;
    char message[256];
    if (instance == NULL) return fmi2Error;
    if (sam_controller_check_serialized(FMUstate, sizeof(SamControllerState), message,
                                        sizeof(message))) {
        LOG_ERROR(instance, "fmi2SetFMUstate: %s", message);
        return fmi2Error;
    }
    memcpy(&instance->state, FMUstate, sizeof(SamControllerState));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *instance = (Instance *)c;
    if (instance == NULL || FMUstate == NULL) return fmi2Error;
    release(instance, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    if (c == NULL || size == NULL) return fmi2Error;
    *size = sizeof(SamControllerState);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    if (FMUstate == NULL || serializedState == NULL || size < sizeof(SamControllerState)) {
        LOG_ERROR(instance, "fmi2SerializeFMUstate: buffer of %lu bytes, expected %lu",
                  (unsigned long)size, (unsigned long)sizeof(SamControllerState));
        return fmi2Error;
    }
    memcpy(serializedState, FMUstate, sizeof(SamControllerState));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *instance = (Instance *)c;
    char message[256];
    SamControllerState *copy;
    if (instance == NULL || FMUstate == NULL) return fmi2Error;
    if (sam_controller_check_serialized(serializedState, size, message, sizeof(message))) {
        LOG_ERROR(instance, "fmi2DeSerializeFMUstate: %s", message);
        return fmi2Error;
    }
    copy = (SamControllerState *)*FMUstate;
    if (copy == NULL) {
        copy = (SamControllerState *)allocate(instance, sizeof(SamControllerState));
        if (copy == NULL) {
            LOG_ERROR(instance, "fmi2DeSerializeFMUstate: out of memory");
            return fmi2Error;
        }
    }
    memcpy(copy, serializedState, sizeof(SamControllerState));
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown;
    (void)dvKnown; (void)dvUnknown;
    return not_supported(c, "fmi2GetDirectionalDerivative");
}

/* ---------------------------------------------------------------- co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return not_supported(c, "fmi2SetRealInputDerivatives (canInterpolateInputs is false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return not_supported(c, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *instance = (Instance *)c;
    char message[384];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (instance == NULL) return fmi2Error;
    if (instance->mode != MODE_STEP) {
        LOG_ERROR(instance, "fmi2DoStep is only allowed after fmi2ExitInitializationMode");
        return fmi2Error;
    }
    if (sam_controller_do_step(&instance->state, currentCommunicationPoint,
                               communicationStepSize, message, sizeof(message))) {
        LOG_ERROR(instance, "fmi2DoStep: %s", message);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return not_supported(c, "fmi2CancelStep (doStep never returns fmi2Pending)");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return not_supported(c, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *instance = (Instance *)c;
    if (instance != NULL && s == fmi2LastSuccessfulTime && value != NULL) {
        *value = sam_controller_time(&instance->state);
        return fmi2OK;
    }
    return not_supported(c, "fmi2GetRealStatus for this status kind");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return not_supported(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *instance = (Instance *)c;
    if (instance != NULL && s == fmi2Terminated && value != NULL) {
        *value = fmi2False;
        return fmi2OK;
    }
    return not_supported(c, "fmi2GetBooleanStatus for this status kind");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return not_supported(c, "fmi2GetStringStatus");
}

/* ---------------------------------------------------------------- model exchange (absent) */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    return not_supported(c, "fmi2EnterEventMode (model exchange)");
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    (void)eventInfo;
    return not_supported(c, "fmi2NewDiscreteStates (model exchange)");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return not_supported(c, "fmi2EnterContinuousTimeMode (model exchange)");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return not_supported(c, "fmi2CompletedIntegratorStep (model exchange)");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return not_supported(c, "fmi2SetTime (model exchange)");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return not_supported(c, "fmi2SetContinuousStates (model exchange)");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives; (void)nx;
    return not_supported(c, "fmi2GetDerivatives (model exchange)");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators; (void)ni;
    return not_supported(c, "fmi2GetEventIndicators (model exchange)");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return not_supported(c, "fmi2GetContinuousStates (model exchange)");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal; (void)nx;
    return not_supported(c, "fmi2GetNominalsOfContinuousStates (model exchange)");
}
