/*
 * SAM oscillation-damping controller, discrete (sample period h, fixed per FMU).
 *
 * The exact law of the project's native discrete controller (drake_systems/controllers.py
 * with the discrete low-pass filter of drake_systems/low_pass_filter.py); the Python twin of
 * this file is fmu/controller_reference.py.
 *
 * At sample k (time t_k = start_time + k h), from the inputs w[k] = w_WB_B [rad/s] and
 * q_WB = (qw, qx, qy, qz), and the filter state x[k] = w_lp [rad/s]:
 *
 *     yaw  = atan2(2 (qw qz + qx qy), 1 - 2 (qy^2 + qz^2))
 *     F_x  = +Kv (l2 w_y + l1 x_y)
 *     F_y  = -Kv (l2 w_x + l1 x_x)
 *     F_z  = 0
 *     T_x  = -Kw w_x
 *     T_y  = -Kw w_y
 *     T_z  = -k_yaw wrap(yaw - yaw_ref) - d_yaw w_z,   wrap(e) = atan2(sin e, cos e)
 *     if |F| > max_force:  F <- F max_force / |F|      (same for T with max_torque)
 *
 * and the filter update, done by the communication step that leaves t_k:
 *
 *     x[k+1] = a x[k] + (1 - a) w[k],   a = exp(-h / tau),   tau = 1 / (2 pi cutoff_hz)
 *
 * OUTPUT TIMING. The outputs are a function of the current inputs and the current filter
 * state, evaluated whenever they are read (direct feedthrough, declared in the model
 * structure: the F outputs depend on w_x, w_y; the T outputs on w and q; F_z on nothing):
 *
 *   - at t_k, after the importer has set the inputs w[k], q[k], the outputs are
 *     u[k] = f(w[k], q[k], x[k]): exactly what the native discrete controller outputs over
 *     [t_k, t_k+1). An importer that reads the outputs at t as "the FMU's values at t, read
 *     before the step that leaves t" (the project's import block) sets the inputs of t,
 *     reads u[k] and then calls doStep(t_k, h), so it reproduces the native controller;
 *   - doStep(t_k, n h) executes n samples with the inputs held, x <- a x + (1 - a) w, n
 *     times. After it, before new inputs are set, the outputs are f(w[k], q[k], x[k+n]);
 *     they become u[k+n] as soon as the inputs of t_k+n are set;
 *   - at initialisation (Instantiated, Initialization Mode, after ExitInitializationMode) the
 *     outputs are f(inputs, x[0]) with x[0] = w_lp_start: valid values, initial unknowns.
 *
 * The communication step must be a positive whole multiple n of h (relative tolerance 1e-4
 * of h, for importers that count time in integer nanoseconds) and start at the FMU's own
 * time (tolerance h/2); anything else is an error.
 *
 * Bad values (Kv, Kw, l1, l2, k_yaw, d_yaw < 0; cutoff_hz <= 0 or above the Nyquist
 * frequency 1/(2h); max_force, max_torque <= 0; anything not finite except +inf limits; NaN
 * or infinite inputs) are rejected: the setter returns an error with a message and the
 * variable keeps its previous value, so the controller never computes with them.
 *
 * All arithmetic is plain IEEE double in the order written here (no fused multiply-add: the
 * FMU is compiled as ISO C99, which turns contraction off in gcc), so that the Python
 * reference with the same libm reproduces it to the last bit.
 *
 * The functions below are the model core of sam_model.h (with SAM_MODEL_CHECKS_VALUES and
 * SAM_MODEL_OWNS_TIME): every variable and the controller's state are slots of values[],
 * indexed by value reference (sam_controller.h). The time is start_time + samples h, values[0].
 */
#include "sam_controller.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define SAM_PI 3.14159265358979323846
#define V(vr) values[SAM_VR_##vr]

/* The config header's table and this file's value references must be the same. */
typedef char sam_controller_slot_count_check
    [SAM_MODEL_VARIABLE_COUNT == SAM_CONTROLLER_SLOT_COUNT ? 1 : -1];

static double filter_coefficient(double cutoff_hz) {
    const double tau = 1.0 / (2.0 * SAM_PI * cutoff_hz);
    return exp(-SAM_CONTROLLER_SAMPLE_PERIOD / tau);
}

static double wrap_angle(double angle) {
    return atan2(sin(angle), cos(angle));
}

static double yaw_of(const double q[4]) {
    const double qw = q[0], qx = q[1], qy = q[2], qz = q[3];
    return atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
}

static void saturate(double v[3], double limit) {
    const double norm = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (norm > limit) {
        const double scale = limit / norm;
        v[0] = v[0] * scale;
        v[1] = v[1] * scale;
        v[2] = v[2] * scale;
    }
}

/* The wrench u = [F_x, F_y, F_z, T_x, T_y, T_z] and the yaw from the current inputs and
 * filter state. */
int sam_model_outputs(double values[], const char **message) {
    const double *w = &V(W_X), *x = &V(W_LP_X), *q = &V(Q_W);
    double force[3], torque[3];
    (void)message;
    force[0] = V(KV) * (V(L2) * w[1] + V(L1) * x[1]);
    force[1] = -(V(KV) * (V(L2) * w[0] + V(L1) * x[0]));
    force[2] = 0.0;
    torque[0] = -(V(KW) * w[0]);
    torque[1] = -(V(KW) * w[1]);
    torque[2] = -(V(K_YAW) * wrap_angle(yaw_of(q) - V(YAW_REF))) - V(D_YAW) * w[2];
    saturate(force, V(MAX_FORCE));
    saturate(torque, V(MAX_TORQUE));
    memcpy(&V(F_X), force, sizeof(force));
    memcpy(&V(T_X), torque, sizeof(torque));
    V(YAW) = yaw_of(q);
    return 0;
}

/* Every value is checked when it is set (sam_model_set_value), so nothing is left to check. */
int sam_model_check_parameters(const double values[], const char **message) {
    (void)values;
    (void)message;
    return 0;
}

/* Not called: the controller owns its time (sam_model_advance). */
int sam_model_step(double values[], double current_time, double step_size,
                   const char **message) {
    (void)values; (void)current_time; (void)step_size; (void)message;
    return 0;
}

static int reject(char *message, size_t message_size, const char *name, double value,
                  const char *rule) {
    snprintf(message, message_size, "%s = %.17g is not allowed: %s", name, value, rule);
    return 1;
}

static int check_nonnegative(const char *name, double value, char *message, size_t size) {
    if (!isfinite(value) || value < 0.0)
        return reject(message, size, name, value, "it must be a finite number >= 0");
    return 0;
}

static int check_limit(const char *name, double value, char *message, size_t size) {
    /* > 0; +inf means no limit */
    if (isnan(value) || !(value > 0.0))
        return reject(message, size, name, value, "it must be > 0 (inf or a huge value: no limit)");
    return 0;
}

static int check_finite(const char *name, double value, char *message, size_t size) {
    if (!isfinite(value)) return reject(message, size, name, value, "it must be finite");
    return 0;
}

static int check_value(unsigned int vr, double value, char *message, size_t message_size) {
    static const char *input_names[] = {"w_WB_B_x", "w_WB_B_y", "w_WB_B_z", "q_WB_w",
                                         "q_WB_x", "q_WB_y", "q_WB_z"};
    static const char *start_names[] = {"w_lp_start_x", "w_lp_start_y", "w_lp_start_z"};
    const double nyquist_hz = 0.5 / SAM_CONTROLLER_SAMPLE_PERIOD;
    char rule[160];
    switch (vr) {
        case SAM_VR_W_X: case SAM_VR_W_Y: case SAM_VR_W_Z:
        case SAM_VR_Q_W: case SAM_VR_Q_X: case SAM_VR_Q_Y: case SAM_VR_Q_Z:
            return check_finite(input_names[vr - SAM_VR_W_X], value, message, message_size);
        case SAM_VR_KV: return check_nonnegative("Kv", value, message, message_size);
        case SAM_VR_KW: return check_nonnegative("Kw", value, message, message_size);
        case SAM_VR_L1: return check_nonnegative("l1", value, message, message_size);
        case SAM_VR_L2: return check_nonnegative("l2", value, message, message_size);
        case SAM_VR_CUTOFF_HZ:
            if (!isfinite(value) || !(value > 0.0) || value > nyquist_hz) {
                snprintf(rule, sizeof(rule),
                         "it must be > 0 and at most the Nyquist frequency 1/(2h) = %.17g Hz "
                         "of the sample period h = %.17g s", nyquist_hz,
                         SAM_CONTROLLER_SAMPLE_PERIOD);
                return reject(message, message_size, "cutoff_hz", value, rule);
            }
            return 0;
        case SAM_VR_K_YAW: return check_nonnegative("k_yaw", value, message, message_size);
        case SAM_VR_D_YAW: return check_nonnegative("d_yaw", value, message, message_size);
        case SAM_VR_YAW_REF: return check_finite("yaw_ref", value, message, message_size);
        case SAM_VR_MAX_FORCE: return check_limit("max_force", value, message, message_size);
        case SAM_VR_MAX_TORQUE: return check_limit("max_torque", value, message, message_size);
        case SAM_VR_W_LP_START_X: case SAM_VR_W_LP_START_Y: case SAM_VR_W_LP_START_Z:
            return check_finite(start_names[vr - SAM_VR_W_LP_START_X], value, message,
                                message_size);
        default:
            snprintf(message, message_size,
                     "value reference %u is not an input or a parameter: it cannot be set", vr);
            return 1;
    }
}

int sam_model_set_value(double values[], unsigned int vr, double value, int initializing,
                        char *message, size_t message_size) {
    if (check_value(vr, value, message, message_size)) return 1;
    values[vr] = value;
    /* before the first step, the start of the filter state is the filter state */
    if (initializing && vr >= SAM_VR_W_LP_START_X && vr <= SAM_VR_W_LP_START_Z)
        values[SAM_VR_W_LP_X + (vr - SAM_VR_W_LP_START_X)] = value;
    return 0;
}

static double current_time_of(const double values[]) {
    return V(START_TIME) + V(SAMPLES) * SAM_CONTROLLER_SAMPLE_PERIOD;
}

void sam_model_start(double values[], double start_time) {
    V(START_TIME) = start_time;
    V(SAMPLES) = 0.0;
    V(TIME) = current_time_of(values);
}

int sam_model_advance(double values[], double current_time, double step_size, char *message,
                      size_t message_size) {
    const double h = SAM_CONTROLLER_SAMPLE_PERIOD;
    const double now = current_time_of(values);
    double ratio, samples, a;
    double *x = &V(W_LP_X);
    const double *w = &V(W_X);
    long long n, i;
    int j;
    if (!isfinite(step_size) || !(step_size > 0.0)) {
        snprintf(message, message_size, "communicationStepSize = %.17g must be > 0", step_size);
        return 1;
    }
    ratio = step_size / h;
    samples = floor(ratio + 0.5);
    if (samples < 1.0 || fabs(ratio - samples) > 1e-4 || samples > 1e12) {
        snprintf(message, message_size,
                 "communicationStepSize = %.17g s is not a whole multiple of the sample "
                 "period h = %.17g s", step_size, h);
        return 1;
    }
    if (!isfinite(current_time) || fabs(current_time - now) > 0.5 * h) {
        snprintf(message, message_size,
                 "currentCommunicationPoint = %.17g s differs from the FMU's time %.17g s",
                 current_time, now);
        return 1;
    }
    /* n samples with the inputs held */
    a = filter_coefficient(V(CUTOFF_HZ));
    n = (long long)samples;
    for (i = 0; i < n; i++) {
        for (j = 0; j < 3; j++) x[j] = a * x[j] + (1.0 - a) * w[j];
    }
    V(SAMPLES) += (double)n;
    V(TIME) = current_time_of(values);
    return 0;
}
