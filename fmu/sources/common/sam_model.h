/* The interface between a SAM co-simulation model and its FMI 2.0 / 3.0 wrappers.
 *
 * A model has only Float64 variables, addressed by dense value references
 * 0 .. SAM_MODEL_VARIABLE_COUNT - 1 (0 is the independent variable "time"). The generated
 * header sam_model_config.h (written by fmu/project_fmus.py from the same table as the
 * modelDescription.xml) defines:
 *
 *   SAM_MODEL_VARIABLE_COUNT         number of variables
 *   SAM_MODEL_START_VALUES           { start value of each variable }
 *   SAM_MODEL_CAUSALITIES            { SAM_CAUSALITY_* of each variable }
 *   SAM_MODEL_INSTANTIATION_TOKEN    the GUID / instantiation token string
 *   SAM_MODEL_NAME                   the model name (for log messages)
 *   SAM_VR_<name>                    the value reference of each variable
 *
 * The model's outputs are explicit functions of the time, the parameters and the inputs:
 * the wrappers call sam_model_outputs() whenever an output is read after the time or an
 * input or parameter changed, so outputs at a communication point t are the model's values
 * at t with the inputs set at t.
 */
#ifndef SAM_MODEL_H
#define SAM_MODEL_H

#define SAM_CAUSALITY_INDEPENDENT 0
#define SAM_CAUSALITY_PARAMETER 1
#define SAM_CAUSALITY_INPUT 2
#define SAM_CAUSALITY_OUTPUT 3

#include "sam_model_config.h"

/* Compute every output into values[] from values[] (time in values[0]). Return 0 on success;
 * otherwise a nonzero code and a message in *message (a static string). */
int sam_model_outputs(double values[], const char **message);

/* Called by doStep before the outputs at the end of the step are computed: 0 accepts the
 * step, 1 discards it, 2 is an error (*message says why). Models without events return 0. */
int sam_model_step(double values[], double current_time, double step_size,
                   const char **message);

/* Check the parameters on leaving initialization: 0 when valid, else nonzero and *message. */
int sam_model_check_parameters(const double values[], const char **message);

/* What both wrappers share: one instance's data (copied whole by get/set FMU state). */
typedef struct {
    double values[SAM_MODEL_VARIABLE_COUNT];
    int outputs_valid; /* values[] outputs agree with the time, parameters and inputs */
    int phase;         /* SAM_PHASE_* */
} SamModelState;

#define SAM_PHASE_INSTANTIATED 0
#define SAM_PHASE_INITIALIZATION 1
#define SAM_PHASE_STEP 2
#define SAM_PHASE_TERMINATED 3
#define SAM_PHASE_ERROR 4

#endif /* SAM_MODEL_H */
