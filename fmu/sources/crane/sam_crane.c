/* Crane model: suspension point travel and winch profiles (drake_systems/crane.py gives the
 * equations and is this file's native twin). */
#include <math.h>

#include "sam_model.h"

#define V(name) values[SAM_VR_##name]

/* (s, ds/dt, d2s/dt2) at time t after the start of a rest-to-rest trapezoidal move. */
static void trapezoid_move(double t, double distance, double max_speed,
                           double max_acceleration, double out[3]) {
    double sign, d, a, t_a, v_top, t_c, t_end, s, v, acc, r;
    out[0] = out[1] = out[2] = 0.0;
    if (t <= 0.0 || distance == 0.0) return;
    sign = distance > 0.0 ? 1.0 : -1.0;
    d = fabs(distance);
    a = max_acceleration;
    t_a = max_speed / a;
    if (d >= max_speed * t_a) {
        v_top = max_speed;
        t_c = (d - max_speed * t_a) / max_speed;
    } else {
        t_a = sqrt(d / a);
        v_top = a * t_a;
        t_c = 0.0;
    }
    t_end = 2.0 * t_a + t_c;
    if (t < t_a) {
        s = 0.5 * a * t * t; v = a * t; acc = a;
    } else if (t < t_a + t_c) {
        s = 0.5 * a * t_a * t_a + v_top * (t - t_a); v = v_top; acc = 0.0;
    } else if (t < t_end) {
        r = t_end - t;
        s = d - 0.5 * a * r * r; v = a * r; acc = -a;
    } else {
        s = d; v = 0.0; acc = 0.0;
    }
    out[0] = sign * s;
    out[1] = sign * v;
    out[2] = sign * acc;
}

int sam_model_check_parameters(const double values[], const char **message) {
    if (!(V(travel_max_speed) > 0.0)) { *message = "travel_max_speed must be > 0"; return 1; }
    if (!(V(travel_max_acceleration) > 0.0)) {
        *message = "travel_max_acceleration must be > 0";
        return 1;
    }
    if (!(V(winch_max_speed) > 0.0)) { *message = "winch_max_speed must be > 0"; return 1; }
    if (!(V(winch_max_acceleration) > 0.0)) {
        *message = "winch_max_acceleration must be > 0";
        return 1;
    }
    if (!(V(l1_start) > 0.0) || !(V(l1_target_1) > 0.0) || !(V(l1_target_2) > 0.0)) {
        *message = "chain lengths l1_start, l1_target_1, l1_target_2 must be > 0";
        return 1;
    }
    return 0;
}

int sam_model_step(double values[], double current_time, double step_size,
                   const char **message) {
    (void)values; (void)current_time; (void)step_size; (void)message;
    return 0;
}

int sam_model_outputs(double values[], const char **message) {
    double t = values[0];
    double length = hypot(V(travel_x), V(travel_y));
    double move[3], s1[3], s2[3];
    (void)message;
    V(p_WS_W_x) = V(p_start_x);
    V(p_WS_W_y) = V(p_start_y);
    V(p_WS_W_z) = V(p_start_z);
    V(v_WS_W_x) = V(v_WS_W_y) = V(v_WS_W_z) = 0.0;
    V(a_WS_W_x) = V(a_WS_W_y) = V(a_WS_W_z) = 0.0;
    if (length > 0.0) {
        double ux = V(travel_x) / length, uy = V(travel_y) / length;
        trapezoid_move(t - V(travel_start), length, V(travel_max_speed),
                       V(travel_max_acceleration), move);
        V(p_WS_W_x) += move[0] * ux;
        V(p_WS_W_y) += move[0] * uy;
        V(v_WS_W_x) = move[1] * ux;
        V(v_WS_W_y) = move[1] * uy;
        V(a_WS_W_x) = move[2] * ux;
        V(a_WS_W_y) = move[2] * uy;
    }
    trapezoid_move(t - V(winch_start_1), V(l1_target_1) - V(l1_start), V(winch_max_speed),
                   V(winch_max_acceleration), s1);
    trapezoid_move(t - V(winch_start_2), V(l1_target_2) - V(l1_target_1), V(winch_max_speed),
                   V(winch_max_acceleration), s2);
    V(l1) = V(l1_start) + s1[0] + s2[0];
    V(l1_dot) = s1[1] + s2[1];
    return 0;
}
