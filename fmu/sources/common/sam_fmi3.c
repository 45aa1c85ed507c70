/* FMI 3.0 co-simulation wrapper around a SAM model (sam_model.h). Every function of
 * fmi3Functions.h is defined (an importer may resolve them all); what this co-simulation
 * FMU does not support returns fmi3Error with a log message. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "sam_model.h"
#include "sam_wrapper.h"

typedef struct {
    SamModelState state;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
    fmi3Boolean logging_on;
} Instance;

static void log_message(Instance *inst, fmi3Status status, const char *category,
                        const char *message) {
    if (inst && inst->log) inst->log(inst->environment, status, category, message);
}

/* Info messages only when logging is on (errors are always logged). */
static void log_info(Instance *inst, const char *category, const char *message) {
    if (inst && inst->logging_on) log_message(inst, fmi3OK, category, message);
}

static fmi3Status fail(Instance *inst, const char *function, const char *reason) {
    char text[512];
    snprintf(text, sizeof text, "%s (%s): %s", function, SAM_MODEL_NAME, reason);
    log_message(inst, fmi3Error, "logStatusError", text);
    return fmi3Error;
}

static fmi3Status unsupported(fmi3Instance instance, const char *function) {
    return fail((Instance *)instance, function, "not supported by this co-simulation FMU");
}

static fmi3Status refresh_outputs(Instance *inst, const char *function) {
    const char *message = "";
    if (inst->state.outputs_valid) return fmi3OK;
    if (sam_model_outputs(inst->state.values, &message) != 0) {
        inst->state.phase = SAM_PHASE_ERROR;
        return fail(inst, function, message);
    }
    inst->state.outputs_valid = 1;
    return fmi3OK;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                               size_t nCategories, const fmi3String categories[]) {
    (void)nCategories;
    (void)categories;
    if (!instance) return fmi3Error;
    ((Instance *)instance)->logging_on = loggingOn;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName,
                                          fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   SAM_MODEL_NAME " supports co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)instanceName; (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    Instance *inst;
    if (eventModeUsed) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       SAM_MODEL_NAME " has no events: eventModeUsed must be false");
        return NULL;
    }
    if (!instantiationToken || strcmp(instantiationToken, SAM_MODEL_INSTANTIATION_TOKEN) != 0) {
        if (logMessage)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       SAM_MODEL_NAME ": wrong instantiation token");
        return NULL;
    }
    inst = (Instance *)calloc(1, sizeof(Instance));
    if (!inst) return NULL;
    inst->environment = instanceEnvironment;
    inst->log = logMessage;
    inst->logging_on = loggingOn;
    memcpy(inst->state.values, start_values, sizeof start_values);
    inst->state.outputs_valid = 0;
    inst->state.phase = SAM_PHASE_INSTANTIATED;
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   SAM_MODEL_NAME " supports co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    Instance *inst = (Instance *)instance;
    if (!inst) return fmi3Error;
    if (inst->state.phase != SAM_PHASE_INSTANTIATED)
        return fail(inst, "fmi3EnterInitializationMode", "only allowed after instantiation");
    if (!isfinite(startTime))
        return fail(inst, "fmi3EnterInitializationMode", "startTime must be finite");
    start_experiment(&inst->state, startTime);
    inst->state.phase = SAM_PHASE_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    const char *message = "";
    char text[128];
    if (!inst) return fmi3Error;
    if (inst->state.phase != SAM_PHASE_INITIALIZATION)
        return fail(inst, "fmi3ExitInitializationMode", "not in initialization mode");
    if (sam_model_check_parameters(inst->state.values, &message) != 0) {
        inst->state.phase = SAM_PHASE_ERROR;
        return fail(inst, "fmi3ExitInitializationMode", message);
    }
    inst->state.outputs_valid = 0;
    inst->state.phase = SAM_PHASE_STEP;
    snprintf(text, sizeof text, "initialized at t = %.17g s", inst->state.values[0]);
    log_info(inst, "logEvents", text);
    return refresh_outputs(inst, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterEventMode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (!inst) return fmi3Error;
    inst->state.phase = SAM_PHASE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *inst = (Instance *)instance;
    if (!inst) return fmi3Error;
    memcpy(inst->state.values, start_values, sizeof start_values);
    inst->state.outputs_valid = 0;
    inst->state.phase = SAM_PHASE_INSTANTIATED;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    size_t i;
    if (!inst) return fmi3Error;
    if (nValues != nValueReferences)
        return fail(inst, "fmi3GetFloat64", "nValues differs from nValueReferences (scalars only)");
    if (nValueReferences > 0 && (!valueReferences || !values))
        return fail(inst, "fmi3GetFloat64", "null argument");
    if (inst->state.phase == SAM_PHASE_ERROR)
        return fail(inst, "fmi3GetFloat64", "the FMU is in the error state");
    if (refresh_outputs(inst, "fmi3GetFloat64") != fmi3OK) return fmi3Error;
    for (i = 0; i < nValueReferences; i++) {
        if (!is_variable(valueReferences[i])) {
            char text[80];
            snprintf(text, sizeof text, "unknown value reference %u",
                     (unsigned)valueReferences[i]);
            return fail(inst, "fmi3GetFloat64", text);
        }
        values[i] = inst->state.values[valueReferences[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    Instance *inst = (Instance *)instance;
    size_t i;
    if (!inst) return fmi3Error;
    if (nValues != nValueReferences)
        return fail(inst, "fmi3SetFloat64", "nValues differs from nValueReferences (scalars only)");
    if (nValueReferences > 0 && (!valueReferences || !values))
        return fail(inst, "fmi3SetFloat64", "null argument");
    if (inst->state.phase == SAM_PHASE_TERMINATED)
        return fail(inst, "fmi3SetFloat64", "not allowed after fmi3Terminate");
    for (i = 0; i < nValueReferences; i++) {
        char text[384];
        if (set_value(&inst->state, (unsigned)valueReferences[i], values[i], text, sizeof text))
            return fail(inst, "fmi3SetFloat64", text);
    }
    return fmi3OK;
}

/* Typed accessors of types this FMU has no variable of. */
#define SAM_UNSUPPORTED_GET(NAME, TYPE)                                                      \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],      \
                    size_t nValueReferences, TYPE values[], size_t nValues) {               \
        (void)valueReferences; (void)values; (void)nValues;                                 \
        return nValueReferences == 0 ? fmi3OK : unsupported(instance, #NAME);              \
    }
#define SAM_UNSUPPORTED_SET(NAME, TYPE)                                                      \
    fmi3Status NAME(fmi3Instance instance, const fmi3ValueReference valueReferences[],      \
                    size_t nValueReferences, const TYPE values[], size_t nValues) {         \
        (void)valueReferences; (void)values; (void)nValues;                                 \
        return nValueReferences == 0 ? fmi3OK : unsupported(instance, #NAME);              \
    }
SAM_UNSUPPORTED_GET(fmi3GetFloat32, fmi3Float32)
SAM_UNSUPPORTED_GET(fmi3GetInt8, fmi3Int8)
SAM_UNSUPPORTED_GET(fmi3GetUInt8, fmi3UInt8)
SAM_UNSUPPORTED_GET(fmi3GetInt16, fmi3Int16)
SAM_UNSUPPORTED_GET(fmi3GetUInt16, fmi3UInt16)
SAM_UNSUPPORTED_GET(fmi3GetInt32, fmi3Int32)
SAM_UNSUPPORTED_GET(fmi3GetUInt32, fmi3UInt32)
SAM_UNSUPPORTED_GET(fmi3GetInt64, fmi3Int64)
SAM_UNSUPPORTED_GET(fmi3GetUInt64, fmi3UInt64)
SAM_UNSUPPORTED_GET(fmi3GetBoolean, fmi3Boolean)
SAM_UNSUPPORTED_GET(fmi3GetString, fmi3String)
SAM_UNSUPPORTED_SET(fmi3SetFloat32, fmi3Float32)
SAM_UNSUPPORTED_SET(fmi3SetInt8, fmi3Int8)
SAM_UNSUPPORTED_SET(fmi3SetUInt8, fmi3UInt8)
SAM_UNSUPPORTED_SET(fmi3SetInt16, fmi3Int16)
SAM_UNSUPPORTED_SET(fmi3SetUInt16, fmi3UInt16)
SAM_UNSUPPORTED_SET(fmi3SetInt32, fmi3Int32)
SAM_UNSUPPORTED_SET(fmi3SetUInt32, fmi3UInt32)
SAM_UNSUPPORTED_SET(fmi3SetInt64, fmi3Int64)
SAM_UNSUPPORTED_SET(fmi3SetUInt64, fmi3UInt64)
SAM_UNSUPPORTED_SET(fmi3SetBoolean, fmi3Boolean)
SAM_UNSUPPORTED_SET(fmi3SetString, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues) {
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    return nValueReferences == 0 ? fmi3OK : unsupported(instance, "fmi3GetBinary");
}
fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    return nValueReferences == 0 ? fmi3OK : unsupported(instance, "fmi3SetBinary");
}
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences; (void)values;
    return nValueReferences == 0 ? fmi3OK : unsupported(instance, "fmi3GetClock");
}
fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences; (void)values;
    return nValueReferences == 0 ? fmi3OK : unsupported(instance, "fmi3SetClock");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies");
}

/* FMU state: a copy of SamModelState; serialized as a magic number and the raw struct. */
#define SAM_STATE_MAGIC 0x53414d33u /* "SAM3" */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    Instance *inst = (Instance *)instance;
    SamModelState *copy;
    if (!inst || !FMUState) return fmi3Error;
    copy = (SamModelState *)(*FMUState);
    if (!copy) copy = (SamModelState *)malloc(sizeof(SamModelState));
    if (!copy) return fail(inst, "fmi3GetFMUState", "out of memory");
    *copy = inst->state;
    *FMUState = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    Instance *inst = (Instance *)instance;
    if (!inst || !FMUState) return fmi3Error;
    inst->state = *(SamModelState *)FMUState;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    if (!instance || !FMUState) return fmi3Error;
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    (void)FMUState;
    if (!instance || !size) return fmi3Error;
    *size = sizeof(unsigned) + sizeof(SamModelState);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    Instance *inst = (Instance *)instance;
    unsigned magic = SAM_STATE_MAGIC;
    if (!inst || !FMUState || !serializedState) return fmi3Error;
    if (size < sizeof magic + sizeof(SamModelState))
        return fail(inst, "fmi3SerializeFMUState", "buffer too small");
    memcpy(serializedState, &magic, sizeof magic);
    memcpy(serializedState + sizeof magic, FMUState, sizeof(SamModelState));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    Instance *inst = (Instance *)instance;
    unsigned magic = 0;
    SamModelState *copy;
    if (!inst || !serializedState || !FMUState) return fmi3Error;
    if (size != sizeof magic + sizeof(SamModelState))
        return fail(inst, "fmi3DeserializeFMUState", "serialized state has the wrong size");
    memcpy(&magic, serializedState, sizeof magic);
    if (magic != SAM_STATE_MAGIC)
        return fail(inst, "fmi3DeserializeFMUState", "not a serialized state of this FMU");
    copy = (SamModelState *)(*FMUState);
    if (!copy) copy = (SamModelState *)malloc(sizeof(SamModelState));
    if (!copy) return fail(inst, "fmi3DeserializeFMUState", "out of memory");
    memcpy(copy, serializedState + sizeof magic, sizeof(SamModelState));
    *FMUState = copy;
    return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance,
                                        const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns,
                                        const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return unsupported(instance, "fmi3GetDirectionalDerivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return unsupported(instance, "fmi3GetAdjointDerivative");
}

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterConfigurationMode");
}
fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3ExitConfigurationMode");
}

/* Clocks: this FMU has none. */
fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal");
}
fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction");
}
fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance,
                                  const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction");
}
fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance instance,
                                const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return unsupported(instance, "fmi3EvaluateDiscreteStates");
}
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged; (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined; (void)nextEventTime;
    return unsupported(instance, "fmi3UpdateDiscreteStates");
}

/* Model exchange: not supported. */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterContinuousTimeMode");
}
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return unsupported(instance, "fmi3CompletedIntegratorStep");
}
fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return unsupported(instance, "fmi3SetTime");
}
fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return unsupported(instance, "fmi3SetContinuousStates");
}
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives; (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStateDerivatives");
}
fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    (void)eventIndicators; (void)nEventIndicators;
    return unsupported(instance, "fmi3GetEventIndicators");
}
fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return unsupported(instance, "fmi3GetContinuousStates");
}
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals; (void)nContinuousStates;
    return unsupported(instance, "fmi3GetNominalsOfContinuousStates");
}
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    if (!instance || !nEventIndicators) return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    if (!instance || !nContinuousStates) return fmi3Error;
    *nContinuousStates = 0;
    return fmi3OK;
}

/* Co-simulation. */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return unsupported(instance, "fmi3EnterStepMode (no event mode)");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance,
                                    const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return unsupported(instance, "fmi3GetOutputDerivatives");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Instance *inst = (Instance *)instance;
    const char *message = "";
    int result;
    char text[384];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!inst) return fmi3Error;
    if (eventHandlingNeeded) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation) *terminateSimulation = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastSuccessfulTime) *lastSuccessfulTime = inst->state.values[0];
    if (inst->state.phase != SAM_PHASE_STEP)
        return fail(inst, "fmi3DoStep", "not in step mode");
#ifdef SAM_MODEL_OWNS_TIME
    (void)message; (void)result;
    if (sam_model_advance(inst->state.values, currentCommunicationPoint, communicationStepSize,
                          text, sizeof text))
        return fail(inst, "fmi3DoStep", text);
#else
    if (!(communicationStepSize > 0.0))
        return fail(inst, "fmi3DoStep", "the communication step size must be > 0");
    if (fabs(currentCommunicationPoint - inst->state.values[0]) >
        1e-9 * (1.0 + fabs(currentCommunicationPoint))) {
        snprintf(text, sizeof text, "currentCommunicationPoint %.17g differs from the FMU time %.17g",
                 currentCommunicationPoint, inst->state.values[0]);
        return fail(inst, "fmi3DoStep", text);
    }
    result = sam_model_step(inst->state.values, currentCommunicationPoint,
                            communicationStepSize, &message);
    if (result == 1) {
        log_message(inst, fmi3Discard, "logStatusDiscard", message);
        return fmi3Discard;
    }
    if (result != 0) {
        inst->state.phase = SAM_PHASE_ERROR;
        return fail(inst, "fmi3DoStep", message);
    }
    inst->state.values[0] = currentCommunicationPoint + communicationStepSize;
#endif
    inst->state.outputs_valid = 0;
    if (lastSuccessfulTime) *lastSuccessfulTime = inst->state.values[0];
    return refresh_outputs(inst, "fmi3DoStep");
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition");
}
