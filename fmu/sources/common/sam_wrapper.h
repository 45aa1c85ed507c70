/* What the FMI 2.0 and FMI 3.0 wrappers (sam_fmi2.c, sam_fmi3.c) share beyond sam_model.h:
 * the variable table and the version-independent parts of starting an experiment and of
 * setting a value. Included by the wrappers only. */
#ifndef SAM_WRAPPER_H
#define SAM_WRAPPER_H

#include <math.h>
#include <stdio.h>

#include "sam_model.h"

static const double start_values[SAM_MODEL_VARIABLE_COUNT] = SAM_MODEL_START_VALUES;
static const int causalities[SAM_MODEL_VARIABLE_COUNT] = SAM_MODEL_CAUSALITIES;

/* Whether vr names a variable that can be read. */
static int is_variable(unsigned int vr) {
    return vr < SAM_MODEL_VARIABLE_COUNT && causalities[vr] != SAM_CAUSALITY_NONE;
}

static void start_experiment(SamModelState *state, double start_time) {
#ifdef SAM_MODEL_OWNS_TIME
    sam_model_start(state->values, start_time);
#else
    state->values[0] = start_time;
#endif
    state->outputs_valid = 0;
}

/* Set values[vr] after the checks of when and what may be set: 0, or 1 with `text` (then
 * nothing changed). */
static int set_value(SamModelState *state, unsigned int vr, double value, char *text,
                     size_t size) {
    const int causality = vr < SAM_MODEL_VARIABLE_COUNT ? causalities[vr] : SAM_CAUSALITY_NONE;
    const int initializing = state->phase != SAM_PHASE_STEP;
    if (causality == SAM_CAUSALITY_FIXED_PARAMETER && !initializing) {
        snprintf(text, size, "value reference %u is a fixed parameter: it can only be set "
                 "before ExitInitializationMode", vr);
        return 1;
    }
    if (causality != SAM_CAUSALITY_INPUT && causality != SAM_CAUSALITY_PARAMETER &&
        causality != SAM_CAUSALITY_FIXED_PARAMETER) {
        snprintf(text, size, "value reference %u is not an input or a parameter: it cannot "
                 "be set", vr);
        return 1;
    }
#ifdef SAM_MODEL_CHECKS_VALUES
    if (sam_model_set_value(state->values, vr, value, initializing, text, size)) return 1;
#else
    (void)initializing;
    if (!isfinite(value)) {
        snprintf(text, size, "value reference %u: non-finite value", vr);
        return 1;
    }
    state->values[vr] = value;
#endif
    state->outputs_valid = 0;
    return 0;
}

#endif /* SAM_WRAPPER_H */
