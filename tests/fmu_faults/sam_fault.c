/* A crane-contract test FMU with deliberate faults (tests/fmu_fixtures.py builds it).
 * Outputs: the suspension point accelerates along x at `accel` from t = 0, the chain length
 * stays `l1_start`. From t >= fault_time: fault_kind 1 makes doStep return an error,
 * 2 makes a_WS_W_x NaN, 3 makes doStep return discard. Variables a table lacks are skipped. */
#include <math.h>

#include "sam_model.h"

#define V(name) values[SAM_VR_##name]

int sam_model_check_parameters(const double values[], const char **message) {
    (void)values; (void)message;
    return 0;
}

int sam_model_step(double values[], double current_time, double step_size,
                   const char **message) {
    (void)step_size;
    if (current_time + 1e-12 >= V(fault_time)) {
        if (V(fault_kind) == 1.0) { *message = "deliberate doStep error"; return 2; }
        if (V(fault_kind) == 3.0) { *message = "deliberate doStep discard"; return 1; }
    }
    return 0;
}

int sam_model_outputs(double values[], const char **message) {
    double t = values[0];
    (void)message;
    V(p_WS_W_x) = 0.5 * V(accel) * t * t;
    V(p_WS_W_y) = 0.0;
    V(p_WS_W_z) = 0.0;
    V(v_WS_W_x) = V(accel) * t;
    V(v_WS_W_y) = 0.0;
    V(v_WS_W_z) = 0.0;
    V(a_WS_W_x) = (V(fault_kind) == 2.0 && t + 1e-12 >= V(fault_time)) ? NAN : V(accel);
    V(a_WS_W_y) = 0.0;
    V(a_WS_W_z) = 0.0;
    V(l1) = V(l1_start);
#ifdef SAM_VR_l1_dot
    V(l1_dot) = 0.0;
#endif
    return 0;
}
