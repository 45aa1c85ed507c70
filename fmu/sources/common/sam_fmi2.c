/* FMI 2.0 co-simulation wrapper around a SAM model (sam_model.h). Every function of
 * fmi2Functions.h is defined; what a co-simulation FMU without model exchange does not
 * support returns fmi2Error with a log message. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "sam_model.h"
#include "sam_wrapper.h"

typedef struct {
    SamModelState state;
    fmi2CallbackFunctions callbacks;
    char *instance_name;
    fmi2Boolean logging_on;
} Instance;

static void log_message(Instance *inst, fmi2Status status, const char *category,
                        const char *message) {
    if (inst && inst->callbacks.logger) {
        inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->instance_name,
                               status, category, "%s", message);
    }
}

/* Info messages only when logging is on (errors are always logged). */
static void log_info(Instance *inst, const char *category, const char *message) {
    if (inst && inst->logging_on) log_message(inst, fmi2OK, category, message);
}

static void *allocate(const fmi2CallbackFunctions *callbacks, size_t size) {
    if (callbacks->allocateMemory) return callbacks->allocateMemory(1, size);
    return calloc(1, size);
}

static void release(const fmi2CallbackFunctions *callbacks, void *memory) {
    if (!memory) return;
    if (callbacks->freeMemory) callbacks->freeMemory(memory);
    else free(memory);
}

static fmi2Status fail(Instance *inst, const char *function, const char *reason) {
    char text[512];
    snprintf(text, sizeof text, "%s (%s): %s", function, SAM_MODEL_NAME, reason);
    log_message(inst, fmi2Error, "logStatusError", text);
    return fmi2Error;
}

static fmi2Status unsupported(fmi2Component c, const char *function) {
    return fail((Instance *)c, function, "not supported by this co-simulation FMU");
}

static fmi2Status refresh_outputs(Instance *inst, const char *function) {
    const char *message = "";
    if (inst->state.outputs_valid) return fmi2OK;
    if (sam_model_outputs(inst->state.values, &message) != 0) {
        inst->state.phase = SAM_PHASE_ERROR;
        return fail(inst, function, message);
    }
    inst->state.outputs_valid = 1;
    return fmi2OK;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    if (!c) return fmi2Error;
    ((Instance *)c)->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    Instance *inst;
    const char *name = instanceName ? instanceName : "";
    if (!functions) return NULL;
    if (fmuType != fmi2CoSimulation) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s supports co-simulation only",
                              SAM_MODEL_NAME);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, SAM_MODEL_INSTANTIATION_TOKEN) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error,
                              "logStatusError", "%s: wrong GUID %s, expected %s",
                              SAM_MODEL_NAME, fmuGUID ? fmuGUID : "(null)",
                              SAM_MODEL_INSTANTIATION_TOKEN);
        return NULL;
    }
    inst = (Instance *)allocate(functions, sizeof(Instance));
    if (!inst) return NULL;
    memset(inst, 0, sizeof(Instance));
    inst->callbacks = *functions;
    inst->logging_on = loggingOn;
    inst->instance_name = (char *)allocate(functions, strlen(name) + 1);
    if (inst->instance_name) strcpy(inst->instance_name, name);
    memcpy(inst->state.values, start_values, sizeof start_values);
    inst->state.outputs_valid = 0;
    inst->state.phase = SAM_PHASE_INSTANTIATED;
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return;
    fmi2CallbackFunctions callbacks = inst->callbacks;
    release(&callbacks, inst->instance_name);
    release(&callbacks, inst);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (inst->state.phase != SAM_PHASE_INSTANTIATED)
        return fail(inst, "fmi2SetupExperiment", "only allowed after fmi2Instantiate");
    if (!isfinite(startTime)) return fail(inst, "fmi2SetupExperiment", "startTime must be finite");
    start_experiment(&inst->state, startTime);
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    if (inst->state.phase != SAM_PHASE_INSTANTIATED)
        return fail(inst, "fmi2EnterInitializationMode", "only allowed after instantiation");
    inst->state.phase = SAM_PHASE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    const char *message = "";
    char text[128];
    if (!inst) return fmi2Error;
    if (inst->state.phase != SAM_PHASE_INITIALIZATION)
        return fail(inst, "fmi2ExitInitializationMode", "not in initialization mode");
    if (sam_model_check_parameters(inst->state.values, &message) != 0) {
        inst->state.phase = SAM_PHASE_ERROR;
        return fail(inst, "fmi2ExitInitializationMode", message);
    }
    inst->state.outputs_valid = 0;
    inst->state.phase = SAM_PHASE_STEP;
    snprintf(text, sizeof text, "initialized at t = %.17g s", inst->state.values[0]);
    log_info(inst, "logEvents", text);
    return refresh_outputs(inst, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    inst->state.phase = SAM_PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!inst) return fmi2Error;
    memcpy(inst->state.values, start_values, sizeof start_values);
    inst->state.outputs_valid = 0;
    inst->state.phase = SAM_PHASE_INSTANTIATED;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t i;
    if (!inst) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(inst, "fmi2GetReal", "null argument");
    if (inst->state.phase == SAM_PHASE_ERROR)
        return fail(inst, "fmi2GetReal", "the FMU is in the error state");
    if (refresh_outputs(inst, "fmi2GetReal") != fmi2OK) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (!is_variable(vr[i])) {
            char text[80];
            snprintf(text, sizeof text, "unknown value reference %u", (unsigned)vr[i]);
            return fail(inst, "fmi2GetReal", text);
        }
        value[i] = inst->state.values[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *inst = (Instance *)c;
    size_t i;
    if (!inst) return fmi2Error;
    if (nvr > 0 && (!vr || !value)) return fail(inst, "fmi2SetReal", "null argument");
    if (inst->state.phase == SAM_PHASE_TERMINATED)
        return fail(inst, "fmi2SetReal", "not allowed after fmi2Terminate");
    for (i = 0; i < nvr; i++) {
        char text[384];
        if (set_value(&inst->state, (unsigned)vr[i], value[i], text, sizeof text))
            return fail(inst, "fmi2SetReal", text);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2GetInteger");
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2GetBoolean");
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2GetString");
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2SetInteger");
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2SetBoolean");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr; (void)value;
    return nvr == 0 ? fmi2OK : unsupported(c, "fmi2SetString");
}

/* FMU state: a copy of SamModelState; serialized as a magic number and the raw struct. */
#define SAM_STATE_MAGIC 0x53414d31u /* "SAM1" */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    SamModelState *copy;
    if (!inst || !FMUstate) return fmi2Error;
    copy = (SamModelState *)(*FMUstate);
    if (!copy) copy = (SamModelState *)allocate(&inst->callbacks, sizeof(SamModelState));
    if (!copy) return fail(inst, "fmi2GetFMUstate", "out of memory");
    *copy = inst->state;
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *inst = (Instance *)c;
    if (!inst || !FMUstate) return fmi2Error;
    inst->state = *(SamModelState *)FMUstate;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    if (!inst || !FMUstate) return fmi2Error;
    release(&inst->callbacks, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    if (!c || !size) return fmi2Error;
    *size = sizeof(unsigned) + sizeof(SamModelState);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    Instance *inst = (Instance *)c;
    unsigned magic = SAM_STATE_MAGIC;
    if (!inst || !FMUstate || !serializedState) return fmi2Error;
    if (size < sizeof magic + sizeof(SamModelState))
        return fail(inst, "fmi2SerializeFMUstate", "buffer too small");
    memcpy(serializedState, &magic, sizeof magic);
    memcpy(serializedState + sizeof magic, FMUstate, sizeof(SamModelState));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    Instance *inst = (Instance *)c;
    unsigned magic = 0;
    SamModelState *copy;
    if (!inst || !serializedState || !FMUstate) return fmi2Error;
    if (size != sizeof magic + sizeof(SamModelState))
        return fail(inst, "fmi2DeSerializeFMUstate", "serialized state has the wrong size");
    memcpy(&magic, serializedState, sizeof magic);
    if (magic != SAM_STATE_MAGIC)
        return fail(inst, "fmi2DeSerializeFMUstate", "not a serialized state of this FMU");
    copy = (SamModelState *)(*FMUstate);
    if (!copy) copy = (SamModelState *)allocate(&inst->callbacks, sizeof(SamModelState));
    if (!copy) return fail(inst, "fmi2DeSerializeFMUstate", "out of memory");
    memcpy(copy, serializedState + sizeof magic, sizeof(SamModelState));
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

/* Model exchange: not supported. */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return unsupported(c, "fmi2EnterEventMode"); }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    (void)eventInfo;
    return unsupported(c, "fmi2NewDiscreteStates");
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return unsupported(c, "fmi2EnterContinuousTimeMode");
}
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return unsupported(c, "fmi2CompletedIntegratorStep");
}
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return unsupported(c, "fmi2SetTime");
}
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return unsupported(c, "fmi2SetContinuousStates");
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives; (void)nx;
    return unsupported(c, "fmi2GetDerivatives");
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators; (void)ni;
    return unsupported(c, "fmi2GetEventIndicators");
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x; (void)nx;
    return unsupported(c, "fmi2GetContinuousStates");
}
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal; (void)nx;
    return unsupported(c, "fmi2GetNominalsOfContinuousStates");
}

/* Co-simulation. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *inst = (Instance *)c;
    const char *message = "";
    int result;
    char text[384];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!inst) return fmi2Error;
    if (inst->state.phase != SAM_PHASE_STEP)
        return fail(inst, "fmi2DoStep", "not in step mode");
#ifdef SAM_MODEL_OWNS_TIME
    (void)message; (void)result;
    if (sam_model_advance(inst->state.values, currentCommunicationPoint, communicationStepSize,
                          text, sizeof text))
        return fail(inst, "fmi2DoStep", text);
#else
    if (!(communicationStepSize > 0.0))
        return fail(inst, "fmi2DoStep", "the communication step size must be > 0");
    if (fabs(currentCommunicationPoint - inst->state.values[0]) >
        1e-9 * (1.0 + fabs(currentCommunicationPoint))) {
        snprintf(text, sizeof text, "currentCommunicationPoint %.17g differs from the FMU time %.17g",
                 currentCommunicationPoint, inst->state.values[0]);
        return fail(inst, "fmi2DoStep", text);
    }
    result = sam_model_step(inst->state.values, currentCommunicationPoint,
                            communicationStepSize, &message);
    if (result == 1) {
        log_message(inst, fmi2Discard, "logStatusDiscard", message);
        return fmi2Discard;
    }
    if (result != 0) {
        inst->state.phase = SAM_PHASE_ERROR;
        return fail(inst, "fmi2DoStep", message);
    }
    inst->state.values[0] = currentCommunicationPoint + communicationStepSize;
#endif
    inst->state.outputs_valid = 0;
    return refresh_outputs(inst, "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStatus");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = (Instance *)c;
    if (!inst || !value) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->state.values[0];
        return fmi2OK;
    }
    return unsupported(c, "fmi2GetRealStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (c && value && s == fmi2Terminated) {
        *value = fmi2False; /* the FMU never asks to end the simulation */
        return fmi2OK;
    }
    return unsupported(c, "fmi2GetBooleanStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStringStatus");
}
