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
 */
#include "sam_controller.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define SAM_PI 3.14159265358979323846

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

void sam_controller_init(SamControllerState *s) {
    memset(s, 0, sizeof(*s));
    s->magic = SAM_CONTROLLER_MAGIC;
    s->size = (uint32_t)sizeof(*s);
    s->p.Kv = SAM_CONTROLLER_DEFAULT_KV;
    s->p.Kw = SAM_CONTROLLER_DEFAULT_KW;
    s->p.l1 = SAM_CONTROLLER_DEFAULT_L1;
    s->p.l2 = SAM_CONTROLLER_DEFAULT_L2;
    s->p.cutoff_hz = SAM_CONTROLLER_DEFAULT_CUTOFF_HZ;
    s->p.k_yaw = SAM_CONTROLLER_DEFAULT_K_YAW;
    s->p.d_yaw = SAM_CONTROLLER_DEFAULT_D_YAW;
    s->p.yaw_ref = SAM_CONTROLLER_DEFAULT_YAW_REF;
    s->p.max_force = SAM_CONTROLLER_DEFAULT_MAX_FORCE;
    s->p.max_torque = SAM_CONTROLLER_DEFAULT_MAX_TORQUE;
    s->p.w_lp_start[0] = SAM_CONTROLLER_DEFAULT_W_LP_START_X;
    s->p.w_lp_start[1] = SAM_CONTROLLER_DEFAULT_W_LP_START_Y;
    s->p.w_lp_start[2] = SAM_CONTROLLER_DEFAULT_W_LP_START_Z;
    s->a = filter_coefficient(s->p.cutoff_hz);
    s->q[0] = 1.0; /* identity orientation */
    s->x[0] = s->p.w_lp_start[0];
    s->x[1] = s->p.w_lp_start[1];
    s->x[2] = s->p.w_lp_start[2];
    s->start_time = 0.0;
    s->samples = 0;
}

SamVariableKind sam_controller_kind(unsigned int vr, int fmi_version) {
    if (vr == SAM_VR_TIME) return fmi_version >= 3 ? SAM_KIND_TIME : SAM_KIND_UNKNOWN;
    if (vr >= SAM_VR_W_X && vr <= SAM_VR_Q_Z) return SAM_KIND_INPUT;
    if (vr >= SAM_VR_F_X && vr <= SAM_VR_T_Z) return SAM_KIND_OUTPUT;
    if (vr >= SAM_VR_KV && vr <= SAM_VR_MAX_TORQUE) return SAM_KIND_TUNABLE_PARAMETER;
    if (vr >= SAM_VR_W_LP_START_X && vr <= SAM_VR_W_LP_START_Z) return SAM_KIND_FIXED_PARAMETER;
    if (vr >= SAM_VR_W_LP_X && vr <= SAM_VR_YAW) return SAM_KIND_LOCAL;
    if (vr == SAM_VR_SAMPLE_PERIOD) return SAM_KIND_CONSTANT;
    return SAM_KIND_UNKNOWN;
}

void sam_controller_outputs(const SamControllerState *s, double u[6]) {
    const SamControllerParameters *p = &s->p;
    const double *w = s->w, *x = s->x;
    double force[3], torque[3];
    force[0] = p->Kv * (p->l2 * w[1] + p->l1 * x[1]);
    force[1] = -(p->Kv * (p->l2 * w[0] + p->l1 * x[0]));
    force[2] = 0.0;
    torque[0] = -(p->Kw * w[0]);
    torque[1] = -(p->Kw * w[1]);
    torque[2] = -(p->k_yaw * wrap_angle(yaw_of(s->q) - p->yaw_ref)) - p->d_yaw * w[2];
    saturate(force, p->max_force);
    saturate(torque, p->max_torque);
    memcpy(u, force, sizeof(force));
    memcpy(u + 3, torque, sizeof(torque));
}

double sam_controller_time(const SamControllerState *s) {
    return s->start_time + (double)s->samples * SAM_CONTROLLER_SAMPLE_PERIOD;
}

int sam_controller_get(const SamControllerState *s, unsigned int vr, double *value,
                       char *message, size_t message_size) {
    double u[6];
    switch (vr) {
        case SAM_VR_TIME: *value = sam_controller_time(s); return 0;
        case SAM_VR_W_X: case SAM_VR_W_Y: case SAM_VR_W_Z:
            *value = s->w[vr - SAM_VR_W_X]; return 0;
        case SAM_VR_Q_W: case SAM_VR_Q_X: case SAM_VR_Q_Y: case SAM_VR_Q_Z:
            *value = s->q[vr - SAM_VR_Q_W]; return 0;
        case SAM_VR_F_X: case SAM_VR_F_Y: case SAM_VR_F_Z:
        case SAM_VR_T_X: case SAM_VR_T_Y: case SAM_VR_T_Z:
            sam_controller_outputs(s, u);
            *value = u[vr - SAM_VR_F_X]; return 0;
        case SAM_VR_KV: *value = s->p.Kv; return 0;
        case SAM_VR_KW: *value = s->p.Kw; return 0;
        case SAM_VR_L1: *value = s->p.l1; return 0;
        case SAM_VR_L2: *value = s->p.l2; return 0;
        case SAM_VR_CUTOFF_HZ: *value = s->p.cutoff_hz; return 0;
        case SAM_VR_K_YAW: *value = s->p.k_yaw; return 0;
        case SAM_VR_D_YAW: *value = s->p.d_yaw; return 0;
        case SAM_VR_YAW_REF: *value = s->p.yaw_ref; return 0;
        case SAM_VR_MAX_FORCE: *value = s->p.max_force; return 0;
        case SAM_VR_MAX_TORQUE: *value = s->p.max_torque; return 0;
        case SAM_VR_W_LP_START_X: case SAM_VR_W_LP_START_Y: case SAM_VR_W_LP_START_Z:
            *value = s->p.w_lp_start[vr - SAM_VR_W_LP_START_X]; return 0;
        case SAM_VR_W_LP_X: case SAM_VR_W_LP_Y: case SAM_VR_W_LP_Z:
            *value = s->x[vr - SAM_VR_W_LP_X]; return 0;
        case SAM_VR_YAW: *value = yaw_of(s->q); return 0;
        case SAM_VR_SAMPLE_PERIOD: *value = SAM_CONTROLLER_SAMPLE_PERIOD; return 0;
        default:
            snprintf(message, message_size, "unknown value reference %u", vr);
            return 1;
    }
}

int sam_controller_get_values(const SamControllerState *s, const unsigned int vr[], size_t n,
                              double values[], int fmi_version, unsigned int *bad_vr) {
    double u[6];
    int have_outputs = 0;
    char unused[8];
    size_t i;
    for (i = 0; i < n; i++) {
        const SamVariableKind kind = sam_controller_kind(vr[i], fmi_version);
        if (kind == SAM_KIND_UNKNOWN) {
            *bad_vr = vr[i];
            return 1;
        }
        if (kind == SAM_KIND_OUTPUT) {
            if (!have_outputs) {
                sam_controller_outputs(s, u);
                have_outputs = 1;
            }
            values[i] = u[vr[i] - SAM_VR_F_X];
        } else if (sam_controller_get(s, vr[i], &values[i], unused, sizeof(unused))) {
            *bad_vr = vr[i];
            return 1;
        }
    }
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

int sam_controller_set(SamControllerState *s, unsigned int vr, double value, int initializing,
                       char *message, size_t message_size) {
    static const char *input_names[] = {"w_WB_B_x", "w_WB_B_y", "w_WB_B_z", "q_WB_w",
                                         "q_WB_x", "q_WB_y", "q_WB_z"};
    static const char *start_names[] = {"w_lp_start_x", "w_lp_start_y", "w_lp_start_z"};
    const double nyquist_hz = 0.5 / SAM_CONTROLLER_SAMPLE_PERIOD;
    char rule[160];
    switch (vr) {
        case SAM_VR_W_X: case SAM_VR_W_Y: case SAM_VR_W_Z:
            if (check_finite(input_names[vr - SAM_VR_W_X], value, message, message_size))
                return 1;
            s->w[vr - SAM_VR_W_X] = value;
            return 0;
        case SAM_VR_Q_W: case SAM_VR_Q_X: case SAM_VR_Q_Y: case SAM_VR_Q_Z:
            if (check_finite(input_names[vr - SAM_VR_W_X], value, message, message_size))
                return 1;
            s->q[vr - SAM_VR_Q_W] = value;
            return 0;
        case SAM_VR_KV:
            if (check_nonnegative("Kv", value, message, message_size)) return 1;
            s->p.Kv = value; return 0;
        case SAM_VR_KW:
            if (check_nonnegative("Kw", value, message, message_size)) return 1;
            s->p.Kw = value; return 0;
        case SAM_VR_L1:
            if (check_nonnegative("l1", value, message, message_size)) return 1;
            s->p.l1 = value; return 0;
        case SAM_VR_L2:
            if (check_nonnegative("l2", value, message, message_size)) return 1;
            s->p.l2 = value; return 0;
        case SAM_VR_CUTOFF_HZ:
            if (!isfinite(value) || !(value > 0.0) || value > nyquist_hz) {
                snprintf(rule, sizeof(rule),
                         "it must be > 0 and at most the Nyquist frequency 1/(2h) = %.17g Hz "
                         "of the sample period h = %.17g s", nyquist_hz,
                         SAM_CONTROLLER_SAMPLE_PERIOD);
                return reject(message, message_size, "cutoff_hz", value, rule);
            }
            s->p.cutoff_hz = value;
            s->a = filter_coefficient(value);
            return 0;
        case SAM_VR_K_YAW:
            if (check_nonnegative("k_yaw", value, message, message_size)) return 1;
            s->p.k_yaw = value; return 0;
        case SAM_VR_D_YAW:
            if (check_nonnegative("d_yaw", value, message, message_size)) return 1;
            s->p.d_yaw = value; return 0;
        case SAM_VR_YAW_REF:
            if (check_finite("yaw_ref", value, message, message_size)) return 1;
            s->p.yaw_ref = value; return 0;
        case SAM_VR_MAX_FORCE:
            if (check_limit("max_force", value, message, message_size)) return 1;
            s->p.max_force = value; return 0;
        case SAM_VR_MAX_TORQUE:
            if (check_limit("max_torque", value, message, message_size)) return 1;
            s->p.max_torque = value; return 0;
        case SAM_VR_W_LP_START_X: case SAM_VR_W_LP_START_Y: case SAM_VR_W_LP_START_Z:
            if (check_finite(start_names[vr - SAM_VR_W_LP_START_X], value, message,
                             message_size))
                return 1;
            s->p.w_lp_start[vr - SAM_VR_W_LP_START_X] = value;
            if (initializing) s->x[vr - SAM_VR_W_LP_START_X] = value;
            return 0;
        default:
            snprintf(message, message_size,
                     "value reference %u is not an input or a parameter: it cannot be set", vr);
            return 1;
    }
}

int sam_controller_do_step(SamControllerState *s, double current_time, double step_size,
                           char *message, size_t message_size) {
    const double h = SAM_CONTROLLER_SAMPLE_PERIOD;
    const double now = sam_controller_time(s);
    double ratio, samples;
    int64_t n, i;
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
    n = (int64_t)samples;
    for (i = 0; i < n; i++) {
        for (j = 0; j < 3; j++) s->x[j] = s->a * s->x[j] + (1.0 - s->a) * s->w[j];
    }
    s->samples += n;
    return 0;
}

int sam_controller_check_serialized(const void *bytes, size_t size, char *message,
                                    size_t message_size) {
    SamControllerState header;
    if (bytes == NULL || size != sizeof(SamControllerState)) {
        snprintf(message, message_size,
                 "serialized state has %lu bytes, expected %lu", (unsigned long)size,
                 (unsigned long)sizeof(SamControllerState));
        return 1;
    }
    memcpy(&header, bytes, sizeof(header));
    if (header.magic != SAM_CONTROLLER_MAGIC || header.size != sizeof(SamControllerState)) {
        snprintf(message, message_size, "serialized state is not a state of this FMU");
        return 1;
    }
    return 0;
}
