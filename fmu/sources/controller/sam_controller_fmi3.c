/*
 * FMI 3.0 co-simulation interface of the SAM damping controller (sam_controller.c holds the
 * equations and the output-timing convention).
 *
 * Every function of fmi3Functions.h is defined (importers resolve them all); those of model
 * exchange, scheduled execution, clocks, event mode and non-Float64 types return fmi3Error
 * with a logged message. Every instance owns all its data: any number per process. FMU
 * states are copies of SamControllerState; serialised, they are its bytes (same FMU build
 * and platform). Errors are always sent to logMessage (category logStatusError); info
 * messages only when logging is on. A value rejected by fmi3SetFloat64 is not applied.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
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
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log;
} Instance;

static void log_message(const Instance *instance, fmi3Status status, const char *category,
                        const char *format, ...) {
    char text[512];
    va_list args;
    if (instance == NULL || instance->log == NULL) return;
    if (status == fmi3OK && !instance->logging_on) return;
    va_start(args, format);
    vsnprintf(text, sizeof(text), format, args);
    va_end(args);
    instance->log(instance->environment, status, category, text);
}

#define LOG_ERROR(instance, ...) log_message(instance, fmi3Error, "logStatusError", __VA_ARGS__)

static fmi3Status not_supported(fmi3Instance instance, const char *function) {
    LOG_ERROR((Instance *)instance, "%s is not supported by this co-simulation FMU", function);
    return fmi3Error;
}

/* ---------------------------------------------------------------- common functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    Instance *self = (Instance *)instance;
    (void)nCategories;
    (void)categories;
    if (self == NULL) return fmi3Error;
    self->logging_on = loggingOn ? 1 : 0;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "this FMU supports co-simulation only, not model exchange");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    Instance probe;
    Instance *self;
    const char *name = instanceName != NULL ? instanceName : "";
    (void)resourcePath; (void)visible; (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables; (void)nRequiredIntermediateVariables;
    (void)intermediateUpdate;
    memset(&probe, 0, sizeof(probe));
    probe.environment = instanceEnvironment;
    probe.log = logMessage;
    if (eventModeUsed) {
        LOG_ERROR(&probe, "event mode is not supported (hasEventMode is false)");
        return NULL;
    }
    if (instantiationToken == NULL ||
        strcmp(instantiationToken, SAM_CONTROLLER_INSTANTIATION_TOKEN) != 0) {
        LOG_ERROR(&probe, "instantiationToken %s does not match this FMU's %s",
                  instantiationToken ? instantiationToken : "(null)",
                  SAM_CONTROLLER_INSTANTIATION_TOKEN);
        return NULL;
    }
    self = (Instance *)calloc(1, sizeof(Instance));
    if (self == NULL) {
        LOG_ERROR(&probe, "out of memory");
        return NULL;
    }
    self->instance_name = (char *)malloc(strlen(name) + 1);
    if (self->instance_name == NULL) {
        LOG_ERROR(&probe, "out of memory");
        free(self);
        return NULL;
    }
    strcpy(self->instance_name, name);
    self->environment = instanceEnvironment;
    self->log = logMessage;
    self->logging_on = loggingOn ? 1 : 0;
    self->mode = MODE_INSTANTIATED;
    sam_controller_init(&self->state);
    return self;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "this FMU supports co-simulation only, not scheduled execution");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Instance *self = (Instance *)instance;
    if (self == NULL) return;
    free(self->instance_name);
    free(self);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Instance *self = (Instance *)instance;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (self == NULL) return fmi3Error;
    if (self->mode != MODE_INSTANTIATED) {
        LOG_ERROR(self, "fmi3EnterInitializationMode is only allowed after instantiation");
        return fmi3Error;
    }
    if (!isfinite(startTime)) {
        LOG_ERROR(self, "startTime = %.17g must be finite", startTime);
        return fmi3Error;
    }
    self->state.start_time = startTime;
    self->state.samples = 0;
    self->mode = MODE_INITIALIZATION;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Instance *self = (Instance *)instance;
    if (self == NULL) return fmi3Error;
    if (self->mode != MODE_INITIALIZATION) {
        LOG_ERROR(self, "fmi3ExitInitializationMode called outside initialization mode");
        return fmi3Error;
    }
    self->mode = MODE_STEP;
    log_message(self, fmi3OK, "logEvents", "initialized at t = %.17g s, h = %.17g s",
                sam_controller_time(&self->state), SAM_CONTROLLER_SAMPLE_PERIOD);
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return not_supported(instance, "fmi3EnterEventMode (hasEventMode is false)");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    Instance *self = (Instance *)instance;
    if (self == NULL) return fmi3Error;
    self->mode = MODE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    Instance *self = (Instance *)instance;
    if (self == NULL) return fmi3Error;
    sam_controller_init(&self->state);
    self->mode = MODE_INSTANTIATED;
    return fmi3OK;
}

/* ---------------------------------------------------------------- get and set */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues) {
    Instance *self = (Instance *)instance;
    unsigned int bad = 0;
    if (self == NULL) return fmi3Error;
    if (nValues != nValueReferences) {
        LOG_ERROR(self, "fmi3GetFloat64: nValues = %lu but every variable is a scalar and "
                  "nValueReferences = %lu", (unsigned long)nValues,
                  (unsigned long)nValueReferences);
        return fmi3Error;
    }
    if (nValueReferences > 0 && (valueReferences == NULL || values == NULL)) {
        LOG_ERROR(self, "fmi3GetFloat64: NULL array");
        return fmi3Error;
    }
    if (sam_controller_get_values(&self->state, valueReferences, nValueReferences, values, 3,
                                  &bad)) {
        LOG_ERROR(self, "fmi3GetFloat64: unknown value reference %u", bad);
        return fmi3Error;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues) {
    Instance *self = (Instance *)instance;
    char message[384];
    size_t i;
    if (self == NULL) return fmi3Error;
    if (nValues != nValueReferences) {
        LOG_ERROR(self, "fmi3SetFloat64: nValues = %lu but every variable is a scalar and "
                  "nValueReferences = %lu", (unsigned long)nValues,
                  (unsigned long)nValueReferences);
        return fmi3Error;
    }
    if (nValueReferences > 0 && (valueReferences == NULL || values == NULL)) {
        LOG_ERROR(self, "fmi3SetFloat64: NULL array");
        return fmi3Error;
    }
    if (self->mode == MODE_TERMINATED) {
        LOG_ERROR(self, "fmi3SetFloat64 is not allowed after fmi3Terminate");
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        const fmi3ValueReference vr = valueReferences[i];
        const SamVariableKind kind = sam_controller_kind(vr, 3);
        const int initializing = self->mode != MODE_STEP;
        if (kind == SAM_KIND_FIXED_PARAMETER && !initializing) {
            LOG_ERROR(self, "fmi3SetFloat64: value reference %u is a fixed parameter: it can "
                      "only be set before fmi3ExitInitializationMode", vr);
            return fmi3Error;
        }
        if (kind != SAM_KIND_INPUT && kind != SAM_KIND_TUNABLE_PARAMETER &&
            kind != SAM_KIND_FIXED_PARAMETER) {
            LOG_ERROR(self, "fmi3SetFloat64: value reference %u is not an input or a "
                      "parameter: it cannot be set", vr);
            return fmi3Error;
        }
        if (sam_controller_set(&self->state, vr, values[i], initializing, message,
                               sizeof(message))) {
            LOG_ERROR(self, "fmi3SetFloat64: %s", message);
            return fmi3Error;
        }
    }
    return fmi3OK;
}

/* The FMU has only Float64 variables: the other types exist for no value reference. */
#define NO_VARIABLES_OF_TYPE(function, value_type)                                        \
    fmi3Status function(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                        size_t nValueReferences, value_type values[], size_t nValues) {    \
        (void)valueReferences; (void)values; (void)nValues;                                \
        if (nValueReferences == 0) return fmi3OK;                                          \
        return not_supported(instance, #function " (the FMU has only Float64 variables)"); \
    }

NO_VARIABLES_OF_TYPE(fmi3GetFloat32, fmi3Float32)
NO_VARIABLES_OF_TYPE(fmi3GetInt8, fmi3Int8)
NO_VARIABLES_OF_TYPE(fmi3GetUInt8, fmi3UInt8)
NO_VARIABLES_OF_TYPE(fmi3GetInt16, fmi3Int16)
NO_VARIABLES_OF_TYPE(fmi3GetUInt16, fmi3UInt16)
NO_VARIABLES_OF_TYPE(fmi3GetInt32, fmi3Int32)
NO_VARIABLES_OF_TYPE(fmi3GetUInt32, fmi3UInt32)
NO_VARIABLES_OF_TYPE(fmi3GetInt64, fmi3Int64)
NO_VARIABLES_OF_TYPE(fmi3GetUInt64, fmi3UInt64)
NO_VARIABLES_OF_TYPE(fmi3GetBoolean, fmi3Boolean)
NO_VARIABLES_OF_TYPE(fmi3GetString, fmi3String)
NO_VARIABLES_OF_TYPE(fmi3SetFloat32, const fmi3Float32)
NO_VARIABLES_OF_TYPE(fmi3SetInt8, const fmi3Int8)
NO_VARIABLES_OF_TYPE(fmi3SetUInt8, const fmi3UInt8)
NO_VARIABLES_OF_TYPE(fmi3SetInt16, const fmi3Int16)
NO_VARIABLES_OF_TYPE(fmi3SetUInt16, const fmi3UInt16)
NO_VARIABLES_OF_TYPE(fmi3SetInt32, const fmi3Int32)
NO_VARIABLES_OF_TYPE(fmi3SetUInt32, const fmi3UInt32)
NO_VARIABLES_OF_TYPE(fmi3SetInt64, const fmi3Int64)
NO_VARIABLES_OF_TYPE(fmi3SetUInt64, const fmi3UInt64)
NO_VARIABLES_OF_TYPE(fmi3SetBoolean, const fmi3Boolean)
NO_VARIABLES_OF_TYPE(fmi3SetString, const fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues) {
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    if (nValueReferences == 0) return fmi3OK;
    return not_supported(instance, "fmi3GetBinary (the FMU has only Float64 variables)");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    if (nValueReferences == 0) return fmi3OK;
    return not_supported(instance, "fmi3SetBinary (the FMU has only Float64 variables)");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    return not_supported(instance, "fmi3GetClock (the FMU has no clocks)");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences; (void)nValueReferences; (void)values;
    return not_supported(instance, "fmi3SetClock (the FMU has no clocks)");
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    return not_supported(instance, "fmi3GetNumberOfVariableDependencies (see ModelStructure)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents;
    (void)elementIndicesOfIndependents; (void)dependencyKinds; (void)nDependencies;
    return not_supported(instance, "fmi3GetVariableDependencies (see ModelStructure)");
}

/* ---------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    Instance *self = (Instance *)instance;
    SamControllerState *copy;
    if (self == NULL || FMUState == NULL) return fmi3Error;
    copy = (SamControllerState *)*FMUState;
    if (copy == NULL) {
        copy = (SamControllerState *)malloc(sizeof(SamControllerState));
        if (copy == NULL) {
            LOG_ERROR(self, "fmi3GetFMUState: out of memory");
            return fmi3Error;
        }
    }
    memcpy(copy, &self->state, sizeof(SamControllerState));
    *FMUState = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    Instance *self = (Instance *)instance;
    char message[256];
    if (self == NULL) return fmi3Error;
    if (sam_controller_check_serialized(FMUState, sizeof(SamControllerState), message,
                                        sizeof(message))) {
        LOG_ERROR(self, "fmi3SetFMUState: %s", message);
        return fmi3Error;
    }
    memcpy(&self->state, FMUState, sizeof(SamControllerState));
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    if (instance == NULL || FMUState == NULL) return fmi3Error;
    free(*FMUState);
    *FMUState = NULL;
    return fmi3OK;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState,
                                      size_t *size) {
    (void)FMUState;
    if (instance == NULL || size == NULL) return fmi3Error;
    *size = sizeof(SamControllerState);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size) {
    Instance *self = (Instance *)instance;
    if (self == NULL) return fmi3Error;
    if (FMUState == NULL || serializedState == NULL || size < sizeof(SamControllerState)) {
        LOG_ERROR(self, "fmi3SerializeFMUState: buffer of %lu bytes, expected %lu",
                  (unsigned long)size, (unsigned long)sizeof(SamControllerState));
        return fmi3Error;
    }
    memcpy(serializedState, FMUState, sizeof(SamControllerState));
    return fmi3OK;
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState) {
    Instance *self = (Instance *)instance;
    char message[256];
    SamControllerState *copy;
    if (self == NULL || FMUState == NULL) return fmi3Error;
    if (sam_controller_check_serialized(serializedState, size, message, sizeof(message))) {
        LOG_ERROR(self, "fmi3DeserializeFMUState: %s", message);
        return fmi3Error;
    }
    copy = (SamControllerState *)*FMUState;
    if (copy == NULL) {
        copy = (SamControllerState *)malloc(sizeof(SamControllerState));
        if (copy == NULL) {
            LOG_ERROR(self, "fmi3DeserializeFMUState: out of memory");
            return fmi3Error;
        }
    }
    memcpy(copy, serializedState, sizeof(SamControllerState));
    *FMUState = copy;
    return fmi3OK;
}

/* ---------------------------------------------------------------- derivatives (absent) */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return not_supported(instance, "fmi3GetDirectionalDerivative");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns; (void)nUnknowns; (void)knowns; (void)nKnowns; (void)seed; (void)nSeed;
    (void)sensitivity; (void)nSensitivity;
    return not_supported(instance, "fmi3GetAdjointDerivative");
}

/* ---------------------------------------------------------------- configuration, clocks */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return not_supported(instance, "fmi3EnterConfigurationMode (no structural parameters)");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return not_supported(instance, "fmi3ExitConfigurationMode (no structural parameters)");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals; (void)qualifiers;
    return not_supported(instance, "fmi3GetIntervalDecimal (the FMU has no clocks)");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    (void)qualifiers;
    return not_supported(instance, "fmi3GetIntervalFraction (the FMU has no clocks)");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return not_supported(instance, "fmi3GetShiftDecimal (the FMU has no clocks)");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return not_supported(instance, "fmi3GetShiftFraction (the FMU has no clocks)");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences; (void)nValueReferences; (void)intervals;
    return not_supported(instance, "fmi3SetIntervalDecimal (the FMU has no clocks)");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return not_supported(instance, "fmi3SetIntervalFraction (the FMU has no clocks)");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences; (void)nValueReferences; (void)shifts;
    return not_supported(instance, "fmi3SetShiftDecimal (the FMU has no clocks)");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)nValueReferences; (void)counters; (void)resolutions;
    return not_supported(instance, "fmi3SetShiftFraction (the FMU has no clocks)");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return not_supported(instance, "fmi3EvaluateDiscreteStates (hasEventMode is false)");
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
    return not_supported(instance, "fmi3UpdateDiscreteStates (hasEventMode is false)");
}

/* ---------------------------------------------------------------- model exchange (absent) */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return not_supported(instance, "fmi3EnterContinuousTimeMode (model exchange)");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return not_supported(instance, "fmi3CompletedIntegratorStep (model exchange)");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return not_supported(instance, "fmi3SetTime (model exchange)");
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return not_supported(instance, "fmi3SetContinuousStates (model exchange)");
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives; (void)nContinuousStates;
    return not_supported(instance, "fmi3GetContinuousStateDerivatives (model exchange)");
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators) {
    (void)eventIndicators; (void)nEventIndicators;
    return not_supported(instance, "fmi3GetEventIndicators (model exchange)");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates; (void)nContinuousStates;
    return not_supported(instance, "fmi3GetContinuousStates (model exchange)");
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals; (void)nContinuousStates;
    return not_supported(instance, "fmi3GetNominalsOfContinuousStates (model exchange)");
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    Instance *self = (Instance *)instance;
    if (self == NULL || nEventIndicators == NULL) return fmi3Error;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    Instance *self = (Instance *)instance;
    if (self == NULL || nContinuousStates == NULL) return fmi3Error;
    *nContinuousStates = 0;
    return fmi3OK;
}

/* ---------------------------------------------------------------- co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return not_supported(instance, "fmi3EnterStepMode (hasEventMode is false: the FMU is in "
                         "step mode after fmi3ExitInitializationMode)");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return not_supported(instance, "fmi3GetOutputDerivatives (maxOutputDerivativeOrder is 0)");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Instance *self = (Instance *)instance;
    char message[384];
    (void)noSetFMUStatePriorToCurrentPoint;
    if (self == NULL) return fmi3Error;
    if (eventHandlingNeeded != NULL) *eventHandlingNeeded = fmi3False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi3False;
    if (earlyReturn != NULL) *earlyReturn = fmi3False;
    if (self->mode != MODE_STEP) {
        LOG_ERROR(self, "fmi3DoStep is only allowed in step mode");
        if (lastSuccessfulTime != NULL) *lastSuccessfulTime = sam_controller_time(&self->state);
        return fmi3Error;
    }
    if (sam_controller_do_step(&self->state, currentCommunicationPoint, communicationStepSize,
                               message, sizeof(message))) {
        LOG_ERROR(self, "fmi3DoStep: %s", message);
        if (lastSuccessfulTime != NULL) *lastSuccessfulTime = sam_controller_time(&self->state);
        return fmi3Error;
    }
    if (lastSuccessfulTime != NULL) *lastSuccessfulTime = sam_controller_time(&self->state);
    return fmi3OK;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return not_supported(instance, "fmi3ActivateModelPartition (scheduled execution)");
}
