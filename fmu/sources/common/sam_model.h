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
 *
 * Optional parts, switched on by the config header (the controller uses them; a model that
 * defines none of them behaves as described above):
 *
 *   SAM_MODEL_CHECKS_VALUES   the model defines sam_model_set_value(): it checks and stores
 *                             every value set through the FMI interface (instead of the
 *                             wrappers' own "finite" check)
 *   SAM_MODEL_OWNS_TIME       the model defines sam_model_start() and sam_model_advance():
 *                             it checks the communication point and step size of doStep,
 *                             runs the step (e.g. n sub-steps of a sample period) and sets
 *                             values[0] itself (instead of the wrappers' checks,
 *                             sam_model_step() and values[0] = t + step size)
 *
 * Value references need not be dense: a causality table entry SAM_CAUSALITY_NONE is no
 * variable (it may be a slot of the model's own state, e.g. a sample counter, which is then
 * copied with the FMU state like every value).
 */
#ifndef SAM_MODEL_H
#define SAM_MODEL_H

#define SAM_CAUSALITY_INDEPENDENT 0
#define SAM_CAUSALITY_PARAMETER 1
#define SAM_CAUSALITY_INPUT 2
#define SAM_CAUSALITY_OUTPUT 3
#define SAM_CAUSALITY_FIXED_PARAMETER 4 /* settable only before ExitInitializationMode */
#define SAM_CAUSALITY_LOCAL 5           /* read only (calculated or state) */
#define SAM_CAUSALITY_CONSTANT 6        /* read only */
#define SAM_CAUSALITY_NONE 7            /* no variable: neither readable nor settable */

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

#include <stddef.h>

#ifdef SAM_MODEL_CHECKS_VALUES
/* Check `value` for values[vr] and store it: 0 when stored; else 1, the reason in `message`
 * and nothing changed. The wrappers have checked that vr may be set now; `initializing` is
 * nonzero before ExitInitializationMode. */
int sam_model_set_value(double values[], unsigned int vr, double value, int initializing,
                        char *message, size_t message_size);
#endif

#ifdef SAM_MODEL_OWNS_TIME
/* The experiment starts at start_time (finite): set values[0] and the model's time state. */
void sam_model_start(double values[], double start_time);

/* doStep from current_time over step_size: 0 when done (values[0] is the new time); else 1,
 * the reason in `message` and nothing changed (an error status, the FMU stays usable). */
int sam_model_advance(double values[], double current_time, double step_size, char *message,
                      size_t message_size);
#endif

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
