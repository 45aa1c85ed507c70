"""Batch engine: the SAM closed loop of `diagrams.closed_loop` for many cases, compiled.

The same equations as the Drake diagram, written out for this one joint chain and compiled
with numba, so that a stability sweep runs a case in milliseconds instead of seconds. The
Drake diagram stays the reference: tests/test_sweep_engine.py checks the mass matrix, the bias
terms and the state derivatives against MultibodyPlant at random states (to 1e-10), and whole
closed-loop runs against the diagram.

Plant (drake_systems/sam_plant.py). Generalised positions q = [a, b, s, r, p, y] (joint1 about
Wx then about the rotated y, hook spin about the chain axis, joint2 roll-pitch-yaw), velocities
v = [da, db, ds, w_KJ_K] (joint2's velocity is the angular velocity of the platform's joint
frame J in the hook frame K, expressed in K, as Drake's BallRpyJoint has it). Kinematics:

    R_WC = Rx(a) Ry(b)             p_WH = -l1 z_C                  (chain C, hook point H)
    R_WK = R_WC Rz(s)                                              (hook K, mass m1 at H)
    R_WB = R_WK Rz(y) Ry(p) Rx(r)  p_WBo = p_WH - l2 z_B           (platform B, mass m2 at Bo)
    w_C = da Wx + db (Rx(a) y)     w_K = w_C + ds z_C              w_B = w_K + R_WK w_KJ_K

Equations of motion (Kane's form: each body's momentum rate projected on its velocity
Jacobians Jv (CoM, world) and Jw (angular, world)):

    M(q) dv/dt + C(q, v) = sum_b Jv_b' m_b g_W + Jv_B' R_WB F + Jw_B' R_WB T - D v
    M = sum_b m_b Jv_b' Jv_b + Jw_b' I_b Jw_b
    C = sum_b m_b Jv_b' a_b + Jw_b' (I_b alpha_b + w_b x I_b w_b)    (a_b, alpha_b at dv = 0)

with D = diag(joint1, joint1, hook_spin, joint2, joint2, joint2 damping), and
dq/dt = [da, db, ds, N(r, p, y) w_KJ_K] (N the roll-pitch-yaw rate map in the parent frame).

Closed loop, per period h = 1/rate_hz, at t_k = k h (the Drake diagram's event order:
simultaneous discrete updates see the values from before the instant):

    imu[k]   = (R_WB' w_B + bias + n[k],  yaw(R_WB))  at t_k      (n[k] = GyroNoise(seed, k))
    u        = damping_wrench(imu[k-1], x)                         (imu[-1] = 0, yaw 0)
    x       <- a x + (1 - a) w_imu[k-1],   a = exp(-h / tau)
    state    : one RK3 step of h with u held (Drake's RungeKutta3Integrator tableau:
               c = [0, 1/2, 1], a21 = 1/2, a31 = -1, a32 = 2, b = [1/6, 2/3, 1/6])

Per-case verdict, from the swing angle sampled at t_k (k = 0..N): the larger of the chain's
and the platform's tilt from the vertical [deg].
  - settling time: the first t_k after which the swing stays below `threshold_deg` [s];
  - converged: the swing stays below the threshold over the final `final_window` [s];
  - not settled: stable so far, but the swing is above the threshold in the final window;
  - diverged: a non-finite state or a swing beyond TURNED_OVER_DEG (the platform turned over);
  - chart limit: a joint angle beyond CHART_LIMIT_DEG where the plant's coordinates turn
    singular: joint2's pitch (Drake's BallRpyJoint, roll-pitch-yaw), or joint1's second angle
    (at 90 deg the chain lies horizontal along Wx, the hook-spin axis coincides with joint1's
    first axis, and with the massless chain the mass matrix turns singular). The model (the
    Drake plant as much as this engine) cannot go on; it says nothing about the physical
    system. Such a run stops there and records the time, as a diverged one;
  - peak |F| [N], peak |T| [N m], control energy sum h |F|^2 [N^2 s] and sum h |T|^2
    [N^2 m^2 s] (exact for the held wrench), final swing amplitude [deg].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drake_systems._batch_lanes import (
    LANES,
    N_ROWS,
    ROW_AUX,
    ROW_PP,
    ROW_T,
    ROW_U,
    ROW_XD,
    derivative_lanes,
    trig_lanes,
)
from drake_systems.controllers import DampingGains
from drake_systems.imu import _NOISE_BLOCK, gyro_noise_sigma
from drake_systems.parameters import SamParameters

# Layout of one case's parameter vector.
PARAMETER_NAMES = (
    "m1", "m2", "l1", "l2", "g", "joint1_damping", "joint2_damping", "hook_spin_damping",
    "hook_axial_inertia", "Ixx", "Iyy", "Izz",
    "Kv", "Kw", "controller_l1", "controller_l2", "k_yaw", "d_yaw", "yaw_ref", "max_force",
    "max_torque", "filter_a", "period", "bias_x", "bias_y", "bias_z",
)
N_PARAMETERS = len(PARAMETER_NAMES)
_P = {name: i for i, name in enumerate(PARAMETER_NAMES)}

# Layout of one case's result vector.
RESULT_NAMES = (
    "status",  # index into STATUS_NAMES
    "settling_time_s", "final_swing_deg", "max_swing_deg", "peak_force_N", "peak_torque_Nm",
    "force_energy_N2s", "torque_energy_N2m2s", "end_time_s",
)
N_RESULTS = len(RESULT_NAMES)
CONVERGED, NOT_SETTLED, DIVERGED, CHART_LIMIT = 0, 1, 2, 3
STATUS_NAMES = ("converged", "not_settled", "diverged", "chart_limit")
TURNED_OVER_DEG = 170.0  # a swing beyond this counts as diverged (the platform turned over)
CHART_LIMIT_DEG = 85.0  # |joint1 y| or |joint2 pitch| beyond this: the coordinates' singular zone


def parameter_vector(plant: SamParameters, gains: DampingGains, tau: float, rate_hz: float,
                     bias=(0.0, 0.0, 0.0)) -> np.ndarray:
    """One case's parameter vector (layout PARAMETER_NAMES) from the diagram's inputs."""
    period = 1.0 / rate_hz
    values = {
        "m1": plant.m1, "m2": plant.m2, "l1": plant.l1, "l2": plant.l2, "g": plant.g,
        "joint1_damping": plant.joint1_damping, "joint2_damping": plant.joint2_damping,
        "hook_spin_damping": plant.hook_spin_damping,
        "hook_axial_inertia": plant.hook_axial_inertia,
        "Ixx": plant.platform_inertia_xx, "Iyy": plant.platform_inertia_yy,
        "Izz": plant.platform_inertia_zz,
        "Kv": gains.Kv, "Kw": gains.Kw, "controller_l1": gains.l1, "controller_l2": gains.l2,
        "k_yaw": gains.k_yaw, "d_yaw": gains.d_yaw, "yaw_ref": gains.yaw_ref,
        "max_force": gains.max_force, "max_torque": gains.max_torque,
        "filter_a": math.exp(-period / tau), "period": period,
        "bias_x": bias[0], "bias_y": bias[1], "bias_z": bias[2],
    }
    return np.array([float(values[name]) for name in PARAMETER_NAMES])


def gyro_noise(seed: int, n_samples: int, noise_density: float, rate_hz: float) -> np.ndarray:
    """The first n_samples of drake_systems.imu.GyroNoise(sigma, seed), shape (n, 3): the same
    draws (PCG64 seeded with [seed, block], blocks of 4096 samples), so verdicts match."""
    sigma = gyro_noise_sigma(noise_density, rate_hz)
    n_blocks = -(-n_samples // _NOISE_BLOCK)
    out = np.empty((n_blocks * _NOISE_BLOCK, 3))
    for block in range(n_blocks):
        generator = np.random.Generator(np.random.PCG64([int(seed), block]))
        out[block * _NOISE_BLOCK:(block + 1) * _NOISE_BLOCK] = (
            sigma * generator.standard_normal((_NOISE_BLOCK, 3)))
    return out[:n_samples]


# ----------------------------------------------------------------------------------------
# Dynamics. Work arrays are passed in so that nothing is allocated per evaluation.

@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def _kinematics(q, P, kin):
    """Rotation matrices and positions into kin (see _K_* offsets)."""
    l1 = P[2]
    l2 = P[3]
    sa = math.sin(q[0])
    ca = math.cos(q[0])
    sb = math.sin(q[1])
    cb = math.cos(q[1])
    ss = math.sin(q[2])
    cs = math.cos(q[2])
    sr = math.sin(q[3])
    cr = math.cos(q[3])
    sp = math.sin(q[4])
    cp = math.cos(q[4])
    sy = math.sin(q[5])
    cy = math.cos(q[5])
    # R_WC columns x_C, y_C, z_C
    xc0, xc1, xc2 = cb, sa * sb, -ca * sb
    yc0, yc1, yc2 = 0.0, ca, sa
    zc0, zc1, zc2 = sb, -sa * cb, ca * cb
    # R_WK = R_WC Rz(s): columns x_K, y_K, z_K = z_C
    xk0 = cs * xc0 + ss * yc0
    xk1 = cs * xc1 + ss * yc1
    xk2 = cs * xc2 + ss * yc2
    yk0 = -ss * xc0 + cs * yc0
    yk1 = -ss * xc1 + cs * yc1
    yk2 = -ss * xc2 + cs * yc2
    # R_KJ = Rz(y) Ry(p) Rx(r)
    k00 = cy * cp
    k01 = cy * sp * sr - sy * cr
    k02 = cy * sp * cr + sy * sr
    k10 = sy * cp
    k11 = sy * sp * sr + cy * cr
    k12 = sy * sp * cr - cy * sr
    k20 = -sp
    k21 = cp * sr
    k22 = cp * cr
    # store R_WK (row-major, kin[0:9]) and R_KJ (kin[9:18])
    kin[0] = xk0
    kin[1] = yk0
    kin[2] = zc0
    kin[3] = xk1
    kin[4] = yk1
    kin[5] = zc1
    kin[6] = xk2
    kin[7] = yk2
    kin[8] = zc2
    kin[9] = k00
    kin[10] = k01
    kin[11] = k02
    kin[12] = k10
    kin[13] = k11
    kin[14] = k12
    kin[15] = k20
    kin[16] = k21
    kin[17] = k22
    # R_WB = R_WK R_KJ (kin[18:27])
    for i in range(3):
        for j in range(3):
            kin[18 + 3 * i + j] = (kin[3 * i] * kin[9 + j] + kin[3 * i + 1] * kin[12 + j]
                                   + kin[3 * i + 2] * kin[15 + j])
    # p_WH = -l1 z_C (kin[27:30]); r_B = -l2 z_B (kin[30:33])
    kin[27] = -l1 * zc0
    kin[28] = -l1 * zc1
    kin[29] = -l1 * zc2
    kin[30] = -l2 * kin[20]
    kin[31] = -l2 * kin[23]
    kin[32] = -l2 * kin[26]
    # joint1's second axis Rx(a) y = y_C (kin[33:36]); rpy trig (kin[36:40])
    kin[33] = yc0
    kin[34] = yc1
    kin[35] = yc2
    kin[36] = sp
    kin[37] = cp
    kin[38] = sy
    kin[39] = cy


@njit(cache=True)
def _dynamics(q, v, u, P, kin, Jw, Jv, JB, M, rhs, qdot, w_B_B):
    """M(q) (lower triangle) and rhs = applied - bias generalised forces at (q, v) under the
    platform wrench u = [F_B; T_B], and qdot. Also leaves w_WB_B in w_B_B and R_WB in
    kin[18:27]. Jw, Jv, JB: (6, 3) work arrays (row j = Jacobian column j; JB is the
    platform's angular Jacobian in B), M: (6, 6), rhs: (6,). dv/dt = M^-1 rhs."""
    m1 = P[0]
    m2 = P[1]
    g = P[4]
    A = P[8]
    Ixx = P[9]
    Iyy = P[10]
    Izz = P[11]
    _kinematics(q, P, kin)
    pH0, pH1, pH2 = kin[27], kin[28], kin[29]
    rB0, rB1, rB2 = kin[30], kin[31], kin[32]
    pB0, pB1, pB2 = pH0 + rB0, pH1 + rB1, pH2 + rB2
    # Angular Jacobian of the platform (world), rows = generalised velocities.
    Jw[0, 0] = 1.0
    Jw[0, 1] = 0.0
    Jw[0, 2] = 0.0
    Jw[1, 0] = kin[33]
    Jw[1, 1] = kin[34]
    Jw[1, 2] = kin[35]
    Jw[2, 0] = kin[2]
    Jw[2, 1] = kin[5]
    Jw[2, 2] = kin[8]
    for j in range(3):
        Jw[3 + j, 0] = kin[j]
        Jw[3 + j, 1] = kin[3 + j]
        Jw[3 + j, 2] = kin[6 + j]
    # Linear Jacobian of Bo: joint1 axes through the origin, the others through H.
    for j in range(2):
        Jv[j, 0], Jv[j, 1], Jv[j, 2] = _cross(Jw[j, 0], Jw[j, 1], Jw[j, 2], pB0, pB1, pB2)
    for j in range(2, 6):
        Jv[j, 0], Jv[j, 1], Jv[j, 2] = _cross(Jw[j, 0], Jw[j, 1], Jw[j, 2], rB0, rB1, rB2)
    # Hook point H: only joint1 moves it.
    hv00, hv01, hv02 = _cross(Jw[0, 0], Jw[0, 1], Jw[0, 2], pH0, pH1, pH2)
    hv10, hv11, hv12 = _cross(Jw[1, 0], Jw[1, 1], Jw[1, 2], pH0, pH1, pH2)
    # Velocities.
    wc0 = v[0] + v[1] * kin[33]
    wc1 = v[1] * kin[34]
    wc2 = v[1] * kin[35]
    zc0, zc1, zc2 = kin[2], kin[5], kin[8]
    wk0 = wc0 + v[2] * zc0
    wk1 = wc1 + v[2] * zc1
    wk2 = wc2 + v[2] * zc2
    wr0 = kin[0] * v[3] + kin[1] * v[4] + kin[2] * v[5]
    wr1 = kin[3] * v[3] + kin[4] * v[4] + kin[5] * v[5]
    wr2 = kin[6] * v[3] + kin[7] * v[4] + kin[8] * v[5]
    wb0 = wk0 + wr0
    wb1 = wk1 + wr1
    wb2 = wk2 + wr2
    # Bias accelerations (dv = 0).
    sa = kin[35]
    ca = kin[34]
    ac0 = 0.0
    ac1 = -v[0] * v[1] * sa
    ac2 = v[0] * v[1] * ca
    t0, t1, t2 = _cross(wc0, wc1, wc2, v[2] * zc0, v[2] * zc1, v[2] * zc2)
    ak0 = ac0 + t0
    ak1 = ac1 + t1
    ak2 = ac2 + t2
    t0, t1, t2 = _cross(wk0, wk1, wk2, wr0, wr1, wr2)
    ab0 = ak0 + t0
    ab1 = ak1 + t1
    ab2 = ak2 + t2
    t0, t1, t2 = _cross(ac0, ac1, ac2, pH0, pH1, pH2)
    vh0, vh1, vh2 = _cross(wc0, wc1, wc2, pH0, pH1, pH2)
    s0, s1, s2 = _cross(wc0, wc1, wc2, vh0, vh1, vh2)
    aH0 = t0 + s0
    aH1 = t1 + s1
    aH2 = t2 + s2
    t0, t1, t2 = _cross(ab0, ab1, ab2, rB0, rB1, rB2)
    vr0, vr1, vr2 = _cross(wb0, wb1, wb2, rB0, rB1, rB2)
    s0, s1, s2 = _cross(wb0, wb1, wb2, vr0, vr1, vr2)
    aB0 = aH0 + t0 + s0
    aB1 = aH1 + t1 + s1
    aB2 = aH2 + t2 + s2
    # Platform quantities in B: angular rate, bias acceleration, Jacobian.
    R = kin[18:27]
    wB0 = R[0] * wb0 + R[3] * wb1 + R[6] * wb2
    wB1 = R[1] * wb0 + R[4] * wb1 + R[7] * wb2
    wB2 = R[2] * wb0 + R[5] * wb1 + R[8] * wb2
    w_B_B[0] = wB0
    w_B_B[1] = wB1
    w_B_B[2] = wB2
    aBB0 = R[0] * ab0 + R[3] * ab1 + R[6] * ab2
    aBB1 = R[1] * ab0 + R[4] * ab1 + R[7] * ab2
    aBB2 = R[2] * ab0 + R[5] * ab1 + R[8] * ab2
    # Platform momentum rate (in B) at dv = 0 minus the applied torque: h_B.
    gy0, gy1, gy2 = _cross(wB0, wB1, wB2, Ixx * wB0, Iyy * wB1, Izz * wB2)
    hB0 = Ixx * aBB0 + gy0 - u[3]
    hB1 = Iyy * aBB1 + gy1 - u[4]
    hB2 = Izz * aBB2 + gy2 - u[5]
    # ...and its force (world): m2 (a_Bo - g_W) - R_WB F.
    fB0 = m2 * aB0 - (R[0] * u[0] + R[1] * u[1] + R[2] * u[2])
    fB1 = m2 * aB1 - (R[3] * u[0] + R[4] * u[1] + R[5] * u[2])
    fB2 = m2 * (aB2 + g) - (R[6] * u[0] + R[7] * u[1] + R[8] * u[2])
    # Hook: mass m1 at H, inertia 0.5 A (I + z z') in world.
    fH0 = m1 * aH0
    fH1 = m1 * aH1
    fH2 = m1 * (aH2 + g)
    # I_K (alpha_K) + w_K x I_K w_K
    zw = zc0 * wk0 + zc1 * wk1 + zc2 * wk2
    za = zc0 * ak0 + zc1 * ak1 + zc2 * ak2
    Ia0 = 0.5 * A * (ak0 + zc0 * za)
    Ia1 = 0.5 * A * (ak1 + zc1 * za)
    Ia2 = 0.5 * A * (ak2 + zc2 * za)
    Iw0 = 0.5 * A * (wk0 + zc0 * zw)
    Iw1 = 0.5 * A * (wk1 + zc1 * zw)
    Iw2 = 0.5 * A * (wk2 + zc2 * zw)
    t0, t1, t2 = _cross(wk0, wk1, wk2, Iw0, Iw1, Iw2)
    hK0 = Ia0 + t0
    hK1 = Ia1 + t1
    hK2 = Ia2 + t2
    # Generalised forces: -(momentum rates at dv = 0) + applied forces, projected.
    for j in range(6):
        jb0 = R[0] * Jw[j, 0] + R[3] * Jw[j, 1] + R[6] * Jw[j, 2]
        jb1 = R[1] * Jw[j, 0] + R[4] * Jw[j, 1] + R[7] * Jw[j, 2]
        jb2 = R[2] * Jw[j, 0] + R[5] * Jw[j, 1] + R[8] * Jw[j, 2]
        JB[j, 0] = jb0
        JB[j, 1] = jb1
        JB[j, 2] = jb2
        value = -(jb0 * hB0 + jb1 * hB1 + jb2 * hB2)
        value -= Jv[j, 0] * fB0 + Jv[j, 1] * fB1 + Jv[j, 2] * fB2
        if j < 3:
            value -= Jw[j, 0] * hK0 + Jw[j, 1] * hK1 + Jw[j, 2] * hK2
        if j == 0:
            value -= hv00 * fH0 + hv01 * fH1 + hv02 * fH2
        elif j == 1:
            value -= hv10 * fH0 + hv11 * fH1 + hv12 * fH2
        rhs[j] = value
    rhs[0] -= P[5] * v[0]
    rhs[1] -= P[5] * v[1]
    rhs[2] -= P[7] * v[2]
    rhs[3] -= P[6] * v[3]
    rhs[4] -= P[6] * v[4]
    rhs[5] -= P[6] * v[5]
    _mass_matrix(Jw, Jv, JB, M, m1, m2, A, Ixx, Iyy, Izz, hv00, hv01, hv02, hv10, hv11, hv12)
    # dq/dt
    qdot[0] = v[0]
    qdot[1] = v[1]
    qdot[2] = v[2]
    sp = kin[36]
    cp = kin[37]
    sy = kin[38]
    cy = kin[39]
    c = (cy * v[3] + sy * v[4]) / cp
    qdot[3] = c
    qdot[4] = -sy * v[3] + cy * v[4]
    qdot[5] = v[5] + sp * c


@njit(cache=True)
def _mass_matrix(Jw, Jv, JB, M, m1, m2, A, Ixx, Iyy, Izz, hv00, hv01, hv02, hv10, hv11, hv12):
    """The lower triangle of M (the upper one is not written)."""
    for i in range(6):
        for j in range(i + 1):
            value = (Ixx * JB[i, 0] * JB[j, 0] + Iyy * JB[i, 1] * JB[j, 1]
                     + Izz * JB[i, 2] * JB[j, 2])
            value += m2 * (Jv[i, 0] * Jv[j, 0] + Jv[i, 1] * Jv[j, 1] + Jv[i, 2] * Jv[j, 2])
            M[i, j] = value
    # hook: translation (rows 0, 1) and rotation (rows 0..2) with I_K = 0.5 A (I + z z')
    M[0, 0] += m1 * (hv00 * hv00 + hv01 * hv01 + hv02 * hv02)
    M[1, 0] += m1 * (hv10 * hv00 + hv11 * hv01 + hv12 * hv02)
    M[1, 1] += m1 * (hv10 * hv10 + hv11 * hv11 + hv12 * hv12)
    zc0, zc1, zc2 = Jw[2, 0], Jw[2, 1], Jw[2, 2]
    for i in range(3):
        zi = zc0 * Jw[i, 0] + zc1 * Jw[i, 1] + zc2 * Jw[i, 2]
        for j in range(i + 1):
            zj = zc0 * Jw[j, 0] + zc1 * Jw[j, 1] + zc2 * Jw[j, 2]
            M[i, j] += 0.5 * A * (Jw[i, 0] * Jw[j, 0] + Jw[i, 1] * Jw[j, 1]
                                  + Jw[i, 2] * Jw[j, 2] + zi * zj)


@njit(cache=True)
def _cholesky_solve(M, rhs, x):
    """Solve M x = rhs with M's lower triangle (overwritten by its Cholesky factor)."""
    for j in range(6):
        s = M[j, j]
        for k in range(j):
            s -= M[j, k] * M[j, k]
        d = math.sqrt(s)
        M[j, j] = d
        for i in range(j + 1, 6):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / d
    for i in range(6):
        s = rhs[i]
        for k in range(i):
            s -= M[i, k] * x[k]
        x[i] = s / M[i, i]
    for i in range(5, -1, -1):
        s = x[i]
        for k in range(i + 1, 6):
            s -= M[k, i] * x[k]
        x[i] = s / M[i, i]


@njit(cache=True)
def _plant_terms(q, v, u, P, M_out, rhs_out, qdot, vdot, w_B_B):
    kin = np.empty(40)
    Jw = np.empty((6, 3))
    Jv = np.empty((6, 3))
    JB = np.empty((6, 3))
    M = np.zeros((6, 6))
    _dynamics(q, v, u, P, kin, Jw, Jv, JB, M, rhs_out, qdot, w_B_B)
    for i in range(6):
        for j in range(i + 1):
            M_out[i, j] = M[i, j]
            M_out[j, i] = M[i, j]
    _cholesky_solve(M, rhs_out, vdot)


def plant_terms(q, v, u, P) -> dict:
    """The batch engine's plant at one state, for checks against MultibodyPlant: the mass
    matrix M, rhs = tau_gravity + tau_wrench - C(q, v) v - D v, qdot, vdot and w_WB_B."""
    M = np.empty((6, 6))
    rhs = np.empty(6)
    qdot = np.empty(6)
    vdot = np.empty(6)
    w = np.empty(3)
    _plant_terms(np.asarray(q, float), np.asarray(v, float), np.asarray(u, float),
                 np.asarray(P, float), M, rhs, qdot, vdot, w)
    return {"M": M, "rhs": rhs, "qdot": qdot, "vdot": vdot, "w_WB_B": w}


# ----------------------------------------------------------------------------------------
# Closed loop.

@njit(cache=True)
def _wrench(w0, w1, w2, x0, x1, x2, yaw, P, u):
    """controllers._damping_wrench_float: the IMU-only law with yaw hold and saturation."""
    Kv = P[12]
    Kw = P[13]
    l1 = P[14]
    l2 = P[15]
    error = yaw - P[18]
    if not -math.pi < error <= math.pi:  # wrap as atan2(sin, cos) does (a no-op inside)
        error = math.atan2(math.sin(error), math.cos(error))
    u[0] = Kv * (l2 * w1 + l1 * x1)
    u[1] = -Kv * (l2 * w0 + l1 * x0)
    u[2] = 0.0
    u[3] = -Kw * w0
    u[4] = -Kw * w1
    u[5] = -P[16] * error - P[17] * w2
    for start in (0, 3):
        limit = P[19 + start // 3]
        if limit < math.inf:
            norm = math.sqrt(u[start] ** 2 + u[start + 1] ** 2 + u[start + 2] ** 2)
            if norm > limit:
                scale = limit / norm
                u[start] *= scale
                u[start + 1] *= scale
                u[start + 2] *= scale


@njit(cache=True)
def _derivative(x, u, P, kin, Jw, Jv, JB, M, rhs, xdot, w_B_B):
    _dynamics(x[:6], x[6:], u, P, kin, Jw, Jv, JB, M, rhs, xdot[:6], w_B_B)
    _cholesky_solve(M, rhs, xdot[6:])


# Columns of the optional per-sample log (row k: t_k, after the updates at t_k).
LOG_NAMES = (tuple(f"state.{i}" for i in range(12)) + ("imu_w.wx", "imu_w.wy", "imu_w.wz")
             + ("filter.wx", "filter.wy", "filter.wz") + tuple(f"wrench.{i}" for i in range(6)))


@njit(cache=True)
def simulate_case(P, x_initial, noise, n_steps, threshold_deg, final_window, result, log,
                  write_log):
    """One closed-loop run of n_steps IMU periods (module docstring); result[:] gets the
    verdict (layout RESULT_NAMES); log (n_steps + 1, len(LOG_NAMES)) is filled if write_log:
    row k is the state at t_k and the IMU sample, filter state and wrench right after the
    discrete updates at t_k (the Drake diagram's discrete state at t_k+)."""
    h = P[22]
    a = P[21]
    kin = np.empty(40)
    Jw = np.empty((6, 3))
    Jv = np.empty((6, 3))
    JB = np.empty((6, 3))
    M = np.empty((6, 6))
    rhs = np.empty(6)
    w_B_B = np.empty(3)
    x = x_initial.copy()
    stage = np.empty(12)
    k1 = np.empty(12)
    k2 = np.empty(12)
    k3 = np.empty(12)
    u = np.zeros(6)
    held0 = 0.0
    held1 = 0.0
    held2 = 0.0
    held_yaw = 0.0
    f0 = 0.0
    f1 = 0.0
    f2 = 0.0
    cos_threshold = math.cos(math.radians(threshold_deg))
    cos_singular = math.cos(math.radians(CHART_LIMIT_DEG))
    cos_over = math.cos(math.radians(TURNED_OVER_DEG))
    first_final = n_steps - int(round(final_window / h))
    if first_final < 0:
        first_final = 0
    last_above = -1
    min_cos = 1.0
    min_cos_final = 1.0
    peak_force2 = 0.0
    peak_torque2 = 0.0
    energy_force = 0.0
    energy_torque = 0.0
    status = CONVERGED
    end_step = n_steps
    for k in range(n_steps + 1):
        # Discrete updates at t_k (all see the values from before t_k).
        _wrench(held0, held1, held2, f0, f1, f2, held_yaw, P, u)
        f0 = a * f0 + (1.0 - a) * held0
        f1 = a * f1 + (1.0 - a) * held1
        f2 = a * f2 + (1.0 - a) * held2
        # Stage 1 of the step from t_k (also the kinematics of the IMU sample at t_k).
        _derivative(x, u, P, kin, Jw, Jv, JB, M, rhs, k1, w_B_B)
        held0 = w_B_B[0] + P[23] + noise[k, 0]
        held1 = w_B_B[1] + P[24] + noise[k, 1]
        held2 = w_B_B[2] + P[25] + noise[k, 2]
        held_yaw = math.atan2(kin[21], kin[18])
        # Swing at t_k: the larger tilt of chain (z_C) and platform (z_B) from the vertical.
        c = min(kin[8], kin[26])
        finite = True
        for i in range(12):
            if not math.isfinite(x[i]):
                finite = False
        if not finite or c < cos_over:
            status = DIVERGED
        elif kin[37] < cos_singular or math.cos(x[1]) < cos_singular:
            status = CHART_LIMIT
        if status >= DIVERGED:
            end_step = k
            break
        if c < min_cos:
            min_cos = c
        if c < cos_threshold:
            last_above = k
        if k >= first_final and c < min_cos_final:
            min_cos_final = c
        if write_log:
            for i in range(12):
                log[k, i] = x[i]
            log[k, 12] = held0
            log[k, 13] = held1
            log[k, 14] = held2
            log[k, 15] = f0
            log[k, 16] = f1
            log[k, 17] = f2
            for i in range(6):
                log[k, 18 + i] = u[i]
        if k == n_steps:
            break
        force2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
        torque2 = u[3] * u[3] + u[4] * u[4] + u[5] * u[5]
        peak_force2 = max(peak_force2, force2)
        peak_torque2 = max(peak_torque2, torque2)
        energy_force += h * force2
        energy_torque += h * torque2
        # RK3 (Drake's RungeKutta3Integrator tableau) with u held.
        for i in range(12):
            stage[i] = x[i] + 0.5 * h * k1[i]
        _derivative(stage, u, P, kin, Jw, Jv, JB, M, rhs, k2, w_B_B)
        for i in range(12):
            stage[i] = x[i] + h * (2.0 * k2[i] - k1[i])
        _derivative(stage, u, P, kin, Jw, Jv, JB, M, rhs, k3, w_B_B)
        for i in range(12):
            x[i] = x[i] + h * (k1[i] / 6.0 + 2.0 * k2[i] / 3.0 + k3[i] / 6.0)
    if status < DIVERGED:
        status = CONVERGED if min_cos_final >= cos_threshold else NOT_SETTLED
    result[0] = status
    if status >= DIVERGED:
        result[1] = math.nan
    elif last_above < 0:
        result[1] = 0.0
    elif last_above >= n_steps:
        result[1] = math.nan
    else:
        result[1] = (last_above + 1) * h
    result[2] = math.degrees(math.acos(min(1.0, min_cos_final)))
    result[3] = math.degrees(math.acos(min(1.0, min_cos)))
    result[4] = math.sqrt(peak_force2)
    result[5] = math.sqrt(peak_torque2)
    result[6] = energy_force
    result[7] = energy_torque
    result[8] = end_step * h


# ----------------------------------------------------------------------------------------
# The fast path: LANES cases in lockstep on the generated straight-line plant.

@njit(cache=True, error_model="numpy")
def simulate_lanes(P, x_initial, noise, n_steps, threshold_deg, final_window, result):
    """simulate_case for up to LANES cases at once (the same closed loop and verdicts).

    P (n, N_PARAMETERS), x_initial (n, 12), noise (n, >= n_steps + 1, 3), result
    (n, N_RESULTS), n <= LANES; every case takes n_steps steps of its own period P[:, 22].
    """
    n = P.shape[0]
    B = np.zeros(N_ROWS * LANES)
    x = np.zeros((12, LANES))
    k1 = np.zeros((12, LANES))
    k2 = np.zeros((12, LANES))
    held = np.zeros((4, LANES))  # held IMU sample: w (3), yaw
    filt = np.zeros((3, LANES))
    u = np.zeros(6)
    h = np.empty(LANES)
    a = np.empty(LANES)
    bias = np.zeros((3, LANES))
    for lane in range(LANES):
        case = lane if lane < n else 0  # unused lanes repeat case 0 and are ignored
        for i in range(12):
            B[(ROW_PP + i) * LANES + lane] = P[case, i]
            x[i, lane] = x_initial[case, i]
        h[lane] = P[case, 22]
        a[lane] = P[case, 21]
        for i in range(3):
            bias[i, lane] = P[case, 23 + i]
    cos_threshold = math.cos(math.radians(threshold_deg))
    cos_singular = math.cos(math.radians(CHART_LIMIT_DEG))
    cos_over = math.cos(math.radians(TURNED_OVER_DEG))
    first_final = np.empty(LANES, dtype=np.int64)
    stopped = np.zeros(LANES, dtype=np.int64)
    last_above = np.full(LANES, -1, dtype=np.int64)
    min_cos = np.ones(LANES)
    min_cos_final = np.ones(LANES)
    peak_force2 = np.zeros(LANES)
    peak_torque2 = np.zeros(LANES)
    energy_force = np.zeros(LANES)
    energy_torque = np.zeros(LANES)
    end_step = np.full(LANES, n_steps, dtype=np.int64)
    alive = np.zeros(LANES, dtype=np.bool_)
    for lane in range(n):
        alive[lane] = True
        first_final[lane] = max(0, n_steps - int(round(final_window / h[lane])))
    n_alive = n
    for k in range(n_steps + 1):
        # Discrete updates at t_k: wrench from the held sample, then the filter.
        for lane in range(LANES):
            case = lane if lane < n else 0
            _wrench(held[0, lane], held[1, lane], held[2, lane], filt[0, lane],
                    filt[1, lane], filt[2, lane], held[3, lane], P[case], u)
            for i in range(6):
                B[(ROW_U + i) * LANES + lane] = u[i]
            for i in range(3):
                filt[i, lane] = a[lane] * filt[i, lane] + (1.0 - a[lane]) * held[i, lane]
            if alive[lane] and k < n_steps:
                force2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
                torque2 = u[3] * u[3] + u[4] * u[4] + u[5] * u[5]
                peak_force2[lane] = max(peak_force2[lane], force2)
                peak_torque2[lane] = max(peak_torque2[lane], torque2)
                energy_force[lane] += h[lane] * force2
                energy_torque[lane] += h[lane] * torque2
        # Stage 1 at x(t_k); its kinematics give the IMU sample of t_k and the swing.
        for i in range(12):
            for lane in range(LANES):
                B[i * LANES + lane] = x[i, lane]
        trig_lanes(B)
        derivative_lanes(B)
        for lane in range(LANES):
            held[0, lane] = B[ROW_AUX * LANES + lane] + bias[0, lane]
            held[1, lane] = B[(ROW_AUX + 1) * LANES + lane] + bias[1, lane]
            held[2, lane] = B[(ROW_AUX + 2) * LANES + lane] + bias[2, lane]
            if lane < n and k < noise.shape[1]:
                held[0, lane] += noise[lane, k, 0]
                held[1, lane] += noise[lane, k, 1]
                held[2, lane] += noise[lane, k, 2]
            held[3, lane] = math.atan2(B[(ROW_AUX + 3) * LANES + lane],
                                       B[(ROW_AUX + 4) * LANES + lane])
            if not alive[lane]:
                continue
            c = min(B[(ROW_AUX + 5) * LANES + lane], B[(ROW_AUX + 6) * LANES + lane])
            finite = True
            for i in range(12):
                if not math.isfinite(x[i, lane]):
                    finite = False
            if not finite or c < cos_over:
                stopped[lane] = DIVERGED
            elif (B[(ROW_AUX + 7) * LANES + lane] < cos_singular
                  or B[(ROW_T + 3) * LANES + lane] < cos_singular):  # cos(joint1 y)
                stopped[lane] = CHART_LIMIT
            if stopped[lane] != 0:
                alive[lane] = False
                end_step[lane] = k
                n_alive -= 1
                continue
            if c < min_cos[lane]:
                min_cos[lane] = c
            if c < cos_threshold:
                last_above[lane] = k
            if k >= first_final[lane] and c < min_cos_final[lane]:
                min_cos_final[lane] = c
        if k == n_steps or n_alive == 0:
            break
        for i in range(12):
            for lane in range(LANES):
                k1[i, lane] = B[(ROW_XD + i) * LANES + lane]
                B[i * LANES + lane] = x[i, lane] + 0.5 * h[lane] * k1[i, lane]
        trig_lanes(B)
        derivative_lanes(B)
        for i in range(12):
            for lane in range(LANES):
                k2[i, lane] = B[(ROW_XD + i) * LANES + lane]
                B[i * LANES + lane] = x[i, lane] + h[lane] * (2.0 * k2[i, lane] - k1[i, lane])
        trig_lanes(B)
        derivative_lanes(B)
        for i in range(12):
            for lane in range(LANES):
                if alive[lane]:
                    x[i, lane] = x[i, lane] + h[lane] * (
                        k1[i, lane] / 6.0 + 2.0 * k2[i, lane] / 3.0
                        + B[(ROW_XD + i) * LANES + lane] / 6.0)
                else:  # a diverged lane rests at zero so that it stays finite
                    x[i, lane] = 0.0
    for lane in range(n):
        if alive[lane]:
            status = CONVERGED if min_cos_final[lane] >= cos_threshold else NOT_SETTLED
        else:
            status = stopped[lane]
        result[lane, 0] = status
        if status >= DIVERGED or last_above[lane] >= n_steps:
            result[lane, 1] = math.nan
        elif last_above[lane] < 0:
            result[lane, 1] = 0.0
        else:
            result[lane, 1] = (last_above[lane] + 1) * h[lane]
        result[lane, 2] = math.degrees(math.acos(min(1.0, min_cos_final[lane])))
        result[lane, 3] = math.degrees(math.acos(min(1.0, min_cos[lane])))
        result[lane, 4] = math.sqrt(peak_force2[lane])
        result[lane, 5] = math.sqrt(peak_torque2[lane])
        result[lane, 6] = energy_force[lane]
        result[lane, 7] = energy_torque[lane]
        result[lane, 8] = end_step[lane] * h[lane]
