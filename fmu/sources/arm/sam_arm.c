/* Arm model: a 7-DoF arm on the platform following jerky point-to-point joint moves; its
 * reaction wrench on the platform from fixed-base inverse dynamics (drake_systems/arm.py gives
 * the equations and is this file's native twin; the geometry constants are the same). */
#include <math.h>

#include "sam_model.h"

#define V(name) values[SAM_VR_##name]
#define JOINTS 7

static const int joint_axes[JOINTS] = {2, 1, 2, 1, 2, 1, 2};
static const double link_lengths[JOINTS] = {0.20, 0.20, 0.20, 0.20, 0.20, 0.10, 0.08};
static const double link_masses[JOINTS] = {3.0, 3.0, 2.5, 2.5, 1.5, 1.0, 0.5};
static const double link_radius = 0.06;
static const double base_position[3] = {0.35, 0.0, -0.25};

typedef struct {
    double c[3], a_c[3], w[3], alpha[3], R[3][3];
} Body;

static void cross(const double a[3], const double b[3], double out[3]) {
    double x = a[1] * b[2] - a[2] * b[1];
    double y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x; out[1] = y; out[2] = z;
}

static void matvec(const double R[3][3], const double v[3], double out[3]) {
    int r;
    for (r = 0; r < 3; r++) out[r] = R[r][0] * v[0] + R[r][1] * v[1] + R[r][2] * v[2];
}

static void mattvec(const double R[3][3], const double v[3], double out[3]) {
    int r;
    for (r = 0; r < 3; r++) out[r] = R[0][r] * v[0] + R[1][r] * v[1] + R[2][r] * v[2];
}

/* R <- R * Rot(axis, angle). */
static void rotate_about(double R[3][3], int axis, double angle) {
    static const int first[3] = {1, 2, 0}, second[3] = {2, 0, 1};
    int i = first[axis], j = second[axis], r;
    double c = cos(angle), s = sin(angle);
    for (r = 0; r < 3; r++) {
        double ri = R[r][i], rj = R[r][j];
        R[r][i] = c * ri + s * rj;
        R[r][j] = -s * ri + c * rj;
    }
}

/* Forward recursion: bodies[0..6] the links, bodies[7] the payload at the flange. */
static void forward(const double q[JOINTS], const double qd[JOINTS], const double qdd[JOINTS],
                    Body bodies[JOINTS + 1]) {
    double R[3][3] = {{1.0, 0.0, 0.0}, {0.0, -1.0, 0.0}, {0.0, 0.0, -1.0}};
    double o[3] = {base_position[0], base_position[1], base_position[2]};
    double a_o[3] = {0.0, 0.0, 0.0}, w[3] = {0.0, 0.0, 0.0}, alpha[3] = {0.0, 0.0, 0.0};
    int i, k;
    for (i = 0; i < JOINTS; i++) {
        double axis[3], w_joint[3], wxj[3], z[3], r_c[3], r_e[3], ac[3], tmp[3], wwc[3], ae[3],
            wwe[3], d = link_lengths[i];
        int ax = joint_axes[i];
        rotate_about(R, ax, q[i]);
        for (k = 0; k < 3; k++) {
            axis[k] = R[k][ax];
            w_joint[k] = axis[k] * qd[i];
        }
        cross(w, w_joint, wxj);
        for (k = 0; k < 3; k++) {
            alpha[k] = alpha[k] + axis[k] * qdd[i] + wxj[k];
            w[k] = w[k] + w_joint[k];
        }
        for (k = 0; k < 3; k++) {
            z[k] = R[k][2];
            r_c[k] = 0.5 * d * z[k];
            r_e[k] = d * z[k];
        }
        cross(alpha, r_c, ac);
        cross(w, r_c, tmp);
        cross(w, tmp, wwc);
        for (k = 0; k < 3; k++) {
            bodies[i].a_c[k] = a_o[k] + ac[k] + wwc[k];
            bodies[i].c[k] = o[k] + r_c[k];
            bodies[i].w[k] = w[k];
            bodies[i].alpha[k] = alpha[k];
        }
        for (k = 0; k < 9; k++) bodies[i].R[k / 3][k % 3] = R[k / 3][k % 3];
        cross(alpha, r_e, ae);
        cross(w, r_e, tmp);
        cross(w, tmp, wwe);
        for (k = 0; k < 3; k++) {
            a_o[k] = a_o[k] + ae[k] + wwe[k];
            o[k] = o[k] + r_e[k];
        }
    }
    for (k = 0; k < 3; k++) {
        bodies[JOINTS].c[k] = o[k];
        bodies[JOINTS].a_c[k] = a_o[k];
        bodies[JOINTS].w[k] = w[k];
        bodies[JOINTS].alpha[k] = alpha[k];
    }
    for (k = 0; k < 9; k++) bodies[JOINTS].R[k / 3][k % 3] = R[k / 3][k % 3];
}

static void joint_trajectory(const double values[], double t, double q[JOINTS],
                             double qd[JOINTS], double qdd[JOINTS]) {
    const double home[JOINTS] = {V(q_home_1), V(q_home_2), V(q_home_3), V(q_home_4),
                                 V(q_home_5), V(q_home_6), V(q_home_7)};
    const double amplitude[JOINTS] = {V(amplitude_1), V(amplitude_2), V(amplitude_3),
                                      V(amplitude_4), V(amplitude_5), V(amplitude_6),
                                      V(amplitude_7)};
    double T = V(move_duration), cycle = V(move_duration) + V(dwell);
    double elapsed = t - V(jerk_start), tau, s, ds, dds, sign;
    double moves = V(moves_end) > V(jerk_start) ? ceil((V(moves_end) - V(jerk_start)) / cycle)
                                                : 0.0;
    double k;
    int i, start_away;
    for (i = 0; i < JOINTS; i++) { q[i] = home[i]; qd[i] = 0.0; qdd[i] = 0.0; }
    if (elapsed < 0.0 || moves == 0.0) return;
    k = floor(elapsed / cycle);
    if (k >= moves) {
        if (fmod(moves, 2.0) == 1.0)
            for (i = 0; i < JOINTS; i++) q[i] = home[i] + amplitude[i];
        return;
    }
    tau = (elapsed - k * cycle) / T;
    start_away = fmod(k, 2.0) == 1.0;
    sign = start_away ? -1.0 : 1.0;
    if (tau >= 1.0) {
        s = 1.0; ds = 0.0; dds = 0.0;
    } else {
        s = tau * tau * (3.0 - 2.0 * tau);
        ds = 6.0 * tau * (1.0 - tau) / T;
        dds = (6.0 - 12.0 * tau) / (T * T);
    }
    for (i = 0; i < JOINTS; i++) {
        q[i] = home[i] + (start_away ? amplitude[i] : 0.0) + sign * amplitude[i] * s;
        qd[i] = sign * amplitude[i] * ds;
        qdd[i] = sign * amplitude[i] * dds;
    }
}

int sam_model_check_parameters(const double values[], const char **message) {
    if (!(V(move_duration) > 0.0)) { *message = "move_duration must be > 0"; return 1; }
    if (!(V(dwell) >= 0.0)) { *message = "dwell must be >= 0"; return 1; }
    if (!(V(jerk_start) >= 0.0)) { *message = "jerk_start must be >= 0"; return 1; }
    if (!(V(payload_mass) >= 0.0)) { *message = "payload_mass must be >= 0"; return 1; }
    if (!(V(g) >= 0.0)) { *message = "g must be >= 0"; return 1; }
    return 0;
}

int sam_model_step(double values[], double current_time, double step_size,
                   const char **message) {
    (void)values; (void)current_time; (void)step_size; (void)message;
    return 0;
}

int sam_model_outputs(double values[], const char **message) {
    double q[JOINTS], qd[JOINTS], qdd[JOINTS], zero[JOINTS] = {0.0};
    const double home_q[JOINTS] = {V(q_home_1), V(q_home_2), V(q_home_3), V(q_home_4),
                                   V(q_home_5), V(q_home_6), V(q_home_7)};
    Body bodies[JOINTS + 1], home[JOINTS + 1];
    double masses[JOINTS + 1];
    double qw = V(q_WB_w), qx = V(q_WB_x), qy = V(q_WB_y), qz = V(q_WB_z), g = V(g);
    double g_B[3], force[3] = {0.0, 0.0, 0.0}, torque[3] = {0.0, 0.0, 0.0};
    double moment[3] = {0.0, 0.0, 0.0}, total = 0.0, r2 = link_radius * link_radius;
    int i, k;
    (void)message;
    g_B[0] = -g * 2.0 * (qx * qz - qw * qy);
    g_B[1] = -g * 2.0 * (qy * qz + qw * qx);
    g_B[2] = -g * (1.0 - 2.0 * (qx * qx + qy * qy));
    joint_trajectory(values, values[0], q, qd, qdd);
    forward(home_q, zero, zero, home);
    forward(q, qd, qdd, bodies);
    for (i = 0; i < JOINTS; i++) masses[i] = link_masses[i];
    masses[JOINTS] = V(payload_mass);
    for (i = 0; i <= JOINTS; i++) {
        const Body *b = &bodies[i];
        double m = masses[i], dc[3], gravity[3], inertial[3];
        for (k = 0; k < 3; k++) dc[k] = b->c[k] - home[i].c[k];
        cross(dc, g_B, gravity);
        cross(b->c, b->a_c, inertial);
        for (k = 0; k < 3; k++) {
            force[k] -= m * b->a_c[k];
            torque[k] += m * (gravity[k] - inertial[k]);
            moment[k] += m * b->c[k];
        }
        total += m;
        if (i < JOINTS) {
            double d = link_lengths[i];
            double transverse = m * (3.0 * r2 + d * d) / 12.0, axial = 0.5 * m * r2;
            double w_L[3], alpha_L[3], Iw_L[3], Ia_L[3], Iw[3], Ia[3], gyro[3];
            mattvec(b->R, b->w, w_L);
            mattvec(b->R, b->alpha, alpha_L);
            Iw_L[0] = transverse * w_L[0]; Iw_L[1] = transverse * w_L[1]; Iw_L[2] = axial * w_L[2];
            Ia_L[0] = transverse * alpha_L[0]; Ia_L[1] = transverse * alpha_L[1];
            Ia_L[2] = axial * alpha_L[2];
            matvec(b->R, Iw_L, Iw);
            matvec(b->R, Ia_L, Ia);
            cross(b->w, Iw, gyro);
            for (k = 0; k < 3; k++) torque[k] -= Ia[k] + gyro[k];
        }
    }
    V(F_B_x) = force[0]; V(F_B_y) = force[1]; V(F_B_z) = force[2];
    V(T_B_x) = torque[0]; V(T_B_y) = torque[1]; V(T_B_z) = torque[2];
    V(arm_mass) = total;
    V(p_BoAcm_B_x) = total > 0.0 ? moment[0] / total : 0.0;
    V(p_BoAcm_B_y) = total > 0.0 ? moment[1] / total : 0.0;
    V(p_BoAcm_B_z) = total > 0.0 ? moment[2] / total : 0.0;
    return 0;
}
