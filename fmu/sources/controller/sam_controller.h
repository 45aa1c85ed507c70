/*
 * SAM oscillation-damping controller: the discrete IMU-only damping law with its low-pass
 * filter and the yaw hold, independent of any FMI version (sam_controller_fmi2.c and
 * sam_controller_fmi3.c wrap it). The equations are in sam_controller.c.
 *
 * Value references are fixed here; they are the same in the FMI 2.0 and FMI 3.0 FMUs
 * (FMI 3.0 adds the independent variable `time` with value reference 0).
 */
#ifndef SAM_CONTROLLER_H
#define SAM_CONTROLLER_H

#include <stddef.h>
#include <stdint.h>

#include "sam_controller_config.h"

enum SamControllerValueReference {
    SAM_VR_TIME = 0,          /* FMI 3 independent variable [s] */
    /* inputs: platform angular velocity w_WB_B [rad/s] and orientation q_WB (w, x, y, z) */
    SAM_VR_W_X = 1,
    SAM_VR_W_Y = 2,
    SAM_VR_W_Z = 3,
    SAM_VR_Q_W = 4,
    SAM_VR_Q_X = 5,
    SAM_VR_Q_Y = 6,
    SAM_VR_Q_Z = 7,
    /* outputs: wrench at the platform, frame B: F [N], T [N m] */
    SAM_VR_F_X = 11,
    SAM_VR_F_Y = 12,
    SAM_VR_F_Z = 13,
    SAM_VR_T_X = 14,
    SAM_VR_T_Y = 15,
    SAM_VR_T_Z = 16,
    /* tunable parameters */
    SAM_VR_KV = 21,           /* [N s/m] */
    SAM_VR_KW = 22,           /* [N m s/rad] */
    SAM_VR_L1 = 23,           /* [m] */
    SAM_VR_L2 = 24,           /* [m] */
    SAM_VR_CUTOFF_HZ = 25,    /* [Hz] */
    SAM_VR_K_YAW = 26,        /* [N m/rad] */
    SAM_VR_D_YAW = 27,        /* [N m s/rad] */
    SAM_VR_YAW_REF = 28,      /* [rad] */
    SAM_VR_MAX_FORCE = 29,    /* [N] */
    SAM_VR_MAX_TORQUE = 30,   /* [N m] */
    /* fixed parameters: initial filter state [rad/s] */
    SAM_VR_W_LP_START_X = 31,
    SAM_VR_W_LP_START_Y = 32,
    SAM_VR_W_LP_START_Z = 33,
    /* locals (read only): filter state w_lp [rad/s], measured yaw [rad] */
    SAM_VR_W_LP_X = 41,
    SAM_VR_W_LP_Y = 42,
    SAM_VR_W_LP_Z = 43,
    SAM_VR_YAW = 44,
    /* constant: the sample period h [s] */
    SAM_VR_SAMPLE_PERIOD = 50
};

/* What a value reference is, for the FMI wrappers' checks of when it may be set. */
typedef enum {
    SAM_KIND_UNKNOWN = 0,
    SAM_KIND_TIME,
    SAM_KIND_INPUT,
    SAM_KIND_OUTPUT,
    SAM_KIND_TUNABLE_PARAMETER,
    SAM_KIND_FIXED_PARAMETER,
    SAM_KIND_LOCAL,
    SAM_KIND_CONSTANT
} SamVariableKind;

typedef struct {
    double Kv, Kw, l1, l2, cutoff_hz, k_yaw, d_yaw, yaw_ref, max_force, max_torque;
    double w_lp_start[3];
} SamControllerParameters;

/*
 * Everything that determines the controller's future: a plain struct with no pointers, so
 * that an FMU state is a copy of it and its serialisation is its bytes.
 */
typedef struct {
    uint32_t magic;             /* SAM_CONTROLLER_MAGIC, checked when deserialising */
    uint32_t size;              /* sizeof(SamControllerState), checked when deserialising */
    SamControllerParameters p;
    double a;                   /* filter coefficient exp(-h / tau), from p.cutoff_hz */
    double w[3];                /* input w_WB_B [rad/s] */
    double q[4];                /* input q_WB = (w, x, y, z) */
    double x[3];                /* filter state w_lp [rad/s] */
    double start_time;          /* [s] */
    int64_t samples;            /* samples executed since start_time */
} SamControllerState;

#define SAM_CONTROLLER_MAGIC 0x53414d43u /* "SAMC" */

/* State after instantiation: start values of every variable, filter state w_lp_start. */
void sam_controller_init(SamControllerState *s);

/* Kind of a value reference (SAM_KIND_UNKNOWN if it is none of this FMU's). */
SamVariableKind sam_controller_kind(unsigned int vr, int fmi_version);

/* Value of any variable. Returns 0, or 1 (message written) for an unknown reference. */
int sam_controller_get(const SamControllerState *s, unsigned int vr, double *value,
                       char *message, size_t message_size);

/*
 * Values of n variables, the outputs evaluated at most once. Returns 0, or 1 with the first
 * value reference that is not a variable of this FMU (for `fmi_version`) in *bad_vr.
 */
int sam_controller_get_values(const SamControllerState *s, const unsigned int vr[], size_t n,
                              double values[], int fmi_version, unsigned int *bad_vr);

/*
 * Set an input or a parameter after checking its value. Returns 0, or 1 with the reason in
 * `message`; then nothing changed. `initializing` != 0 lets w_lp_start_* also set the filter
 * state (before the first step); the wrapper decides which kinds may be set when.
 */
int sam_controller_set(SamControllerState *s, unsigned int vr, double value, int initializing,
                       char *message, size_t message_size);

/* The wrench u = [F_x, F_y, F_z, T_x, T_y, T_z] from the current inputs and filter state. */
void sam_controller_outputs(const SamControllerState *s, double u[6]);

/* Current time start_time + samples * h [s]. */
double sam_controller_time(const SamControllerState *s);

/*
 * Communication step from `current_time` over `step_size` = n h: n filter updates with the
 * inputs held. Returns 0, or 1 with the reason in `message` (then nothing changed).
 */
int sam_controller_do_step(SamControllerState *s, double current_time, double step_size,
                           char *message, size_t message_size);

/* Check a serialised state (size, magic). Returns 0, or 1 with the reason in `message`. */
int sam_controller_check_serialized(const void *bytes, size_t size, char *message,
                                    size_t message_size);

#endif /* SAM_CONTROLLER_H */
