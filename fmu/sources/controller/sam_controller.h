/*
 * SAM oscillation-damping controller: the discrete IMU-only damping law with its low-pass
 * filter and the yaw hold, a model core (sam_model.h) under the project's common FMI 2.0 and
 * FMI 3.0 wrappers (fmu/sources/common). The equations are in sam_controller.c.
 *
 * Value references are fixed here; they are the same in the FMI 2.0 and FMI 3.0 FMUs
 * (FMI 3.0 adds the independent variable `time` with value reference 0). Every variable and
 * the controller's own state (filter state, start time, sample count) live in the
 * instance's values[] (the slots after the last variable are no variables), so an FMU state,
 * a copy of the values, holds everything that determines the controller's future.
 */
#ifndef SAM_CONTROLLER_H
#define SAM_CONTROLLER_H

#include "sam_controller_config.h"
#include "sam_model.h"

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
    SAM_VR_SAMPLE_PERIOD = 50,
    /* slots of the controller's state that are no variables */
    SAM_VR_START_TIME = 51,   /* the experiment's start time [s] */
    SAM_VR_SAMPLES = 52,      /* samples executed since the start time (an integer) */
    SAM_CONTROLLER_SLOT_COUNT = 53
};

#endif /* SAM_CONTROLLER_H */
