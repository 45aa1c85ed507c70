"""The 7-DoF arm on the platform as a disturbance: joint trajectories and reaction wrench.

The arm (a serial chain of seven revolute joints, axes z, y, z, y, z, y, z of their link
frames, a KUKA-iiwa-like layout) hangs below the platform: its base frame A0 sits at
p_BoA0_B = ARM_BASE_POSITION with z_A0 = -z_B. Link i is a solid cylinder of mass m_i,
length d_i and radius ARM_LINK_RADIUS from joint i along z_i to joint i+1; a point payload
sits at the flange (the end of link 7).

Trajectory ("jerky point-to-point moves"): from `jerk_start` on, moves of `move_duration`
alternate between q_home and q_home + amplitude, each followed by a rest of `dwell`; a move
starts at jerk_start + k (move_duration + dwell) for every k with that time before
`moves_end`. A move follows the cubic s(tau) = 3 tau^2 - 2 tau^3 (tau = elapsed /
move_duration): rest to rest in position and speed, with an acceleration that jumps to
+-6 amplitude / move_duration^2 at both ends (infinite jerk: the "jerky" motion).

Reaction wrench on the platform, in B at Bo, from the arm's inverse dynamics with the
platform as a fixed base (the platform's own acceleration, small next to the arm's, is left
out), forward recursion over the links (omega_i, alpha_i, a_ci all in B):

    F = -sum_i m_i a_ci
    T =  sum_i m_i (c_i - c_i,home) x g_B - sum_i (m_i c_i x a_ci + I_i alpha_i
                                                    + omega_i x I_i omega_i)

with g_B = R_WB^T [0, 0, -g] from the platform orientation input q_WB. The plant's platform
(mass m2, CoM Bo) already holds the arm in its home pose, so its weight there is not in the
wrench: an arm resting at home gives zero. The arm's mass and CoM are outputs too.

The same equations are the C core of the arm FMU (fmu/sources/arm/sam_arm.c); `Arm` is their
native Drake twin with the ports of the arm interface contract (docs/fmu-interfaces.md).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_systems.validation import check_finite, check_nonnegative, check_positive

# Geometry and masses: structure of the arm (constants of the FMU, not parameters).
ARM_JOINT_AXES = (2, 1, 2, 1, 2, 1, 2)  # 0: x, 1: y, 2: z of the link frame
ARM_LINK_LENGTHS = (0.20, 0.20, 0.20, 0.20, 0.20, 0.10, 0.08)  # [m]
ARM_LINK_MASSES = (3.0, 3.0, 2.5, 2.5, 1.5, 1.0, 0.5)  # [kg]
ARM_LINK_RADIUS = 0.06  # [m]
ARM_BASE_POSITION = (0.35, 0.0, -0.25)  # [m] p_BoA0_B; R_BA0 = diag(1, -1, -1)
ARM_JOINTS = 7


@dataclass
class ArmParameters:
    """Tunable parameters of the arm's trajectory (the arm FMU's parameters)."""

    jerk_start: float = 10.0  # [s] start of the first move
    move_duration: float = 0.5  # [s] duration of one point-to-point move
    dwell: float = 1.5  # [s] rest after each move
    moves_end: float = 16.0  # [s] no move starts at or after this time
    payload_mass: float = 2.0  # [kg] point mass at the flange
    g: float = 9.81  # [m/s2]
    q_home_1: float = 0.0  # [rad]
    q_home_2: float = 0.6  # [rad]
    q_home_3: float = 0.0  # [rad]
    q_home_4: float = -1.2  # [rad]
    q_home_5: float = 0.0  # [rad]
    q_home_6: float = 0.8  # [rad]
    q_home_7: float = 0.0  # [rad]
    amplitude_1: float = 1.0  # [rad] joint displacement of a move away from home
    amplitude_2: float = 0.5  # [rad]
    amplitude_3: float = 0.0  # [rad]
    amplitude_4: float = 0.8  # [rad]
    amplitude_5: float = 0.0  # [rad]
    amplitude_6: float = -0.6  # [rad]
    amplitude_7: float = 0.5  # [rad]

    def validate(self, prefix: str = "arm.parameters") -> ArmParameters:
        for f in fields(self):
            check_finite(f"{prefix}.{f.name}", getattr(self, f.name))
        check_positive(f"{prefix}.move_duration", self.move_duration)
        check_nonnegative(f"{prefix}.dwell", self.dwell)
        check_nonnegative(f"{prefix}.jerk_start", self.jerk_start)
        check_nonnegative(f"{prefix}.payload_mass", self.payload_mass)
        check_nonnegative(f"{prefix}.g", self.g)
        return self

    def vector(self) -> np.ndarray:
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=float)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @property
    def q_home(self) -> list[float]:
        return [getattr(self, f"q_home_{i}") for i in range(1, 8)]

    @property
    def amplitude(self) -> list[float]:
        return [getattr(self, f"amplitude_{i}") for i in range(1, 8)]


ARM_PARAMETER_UNITS = {name: ("s" if name in ("jerk_start", "move_duration", "dwell",
                                               "moves_end")
                              else "kg" if name == "payload_mass"
                              else "m/s2" if name == "g" else "rad")
                       for name in ArmParameters.names()}

# Outputs of `arm_outputs`, in order.
ARM_OUTPUT_NAMES = ("F_B_x", "F_B_y", "F_B_z", "T_B_x", "T_B_y", "T_B_z", "arm_mass",
                    "p_BoAcm_B_x", "p_BoAcm_B_y", "p_BoAcm_B_z")


def arm_joint_trajectory(t: float, p: ArmParameters):
    """(q [rad], qd [rad/s], qdd [rad/s2]) of the seven joints at time t (module docstring)."""
    home, amplitude = p.q_home, p.amplitude
    cycle = p.move_duration + p.dwell
    elapsed = t - p.jerk_start
    moves = math.ceil((p.moves_end - p.jerk_start) / cycle) if p.moves_end > p.jerk_start else 0
    if elapsed < 0.0 or moves == 0:
        return home, [0.0] * 7, [0.0] * 7
    k = math.floor(elapsed / cycle)
    if k >= moves:
        away = moves % 2 == 1
        return ([h + a for h, a in zip(home, amplitude, strict=True)] if away else home,
                [0.0] * 7, [0.0] * 7)
    tau = (elapsed - k * cycle) / p.move_duration
    start_away = k % 2 == 1
    sign = -1.0 if start_away else 1.0
    if tau >= 1.0:
        s, ds, dds = 1.0, 0.0, 0.0
    else:
        s = tau * tau * (3.0 - 2.0 * tau)
        ds = 6.0 * tau * (1.0 - tau) / p.move_duration
        dds = (6.0 - 12.0 * tau) / (p.move_duration * p.move_duration)
    q = [h + (a if start_away else 0.0) + sign * a * s
         for h, a in zip(home, amplitude, strict=True)]
    qd = [sign * a * ds for a in amplitude]
    qdd = [sign * a * dds for a in amplitude]
    return q, qd, qdd


# Small 3-vector and 3x3 helpers on plain floats (the same operations as the C core).
def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _matvec(R, v):
    return [R[0][0] * v[0] + R[0][1] * v[1] + R[0][2] * v[2],
            R[1][0] * v[0] + R[1][1] * v[1] + R[1][2] * v[2],
            R[2][0] * v[0] + R[2][1] * v[1] + R[2][2] * v[2]]


def _mattvec(R, v):
    return [R[0][0] * v[0] + R[1][0] * v[1] + R[2][0] * v[2],
            R[0][1] * v[0] + R[1][1] * v[1] + R[2][1] * v[2],
            R[0][2] * v[0] + R[1][2] * v[1] + R[2][2] * v[2]]


def _rotate_about(R, axis: int, angle: float):
    """R * Rot(axis, angle): the columns of R turned about R's own axis."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = {0: (1, 2), 1: (2, 0), 2: (0, 1)}[axis]
    out = [row[:] for row in R]
    for r in range(3):
        out[r][i] = c * R[r][i] + s * R[r][j]
        out[r][j] = -s * R[r][i] + c * R[r][j]
    return out


def _link_masses(p: ArmParameters) -> list[float]:
    return list(ARM_LINK_MASSES) + [p.payload_mass]


def _forward(q, qd, qdd):
    """Per body (7 links and the payload): CoM c, a_c, omega, alpha, R, all in B."""
    R = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]
    o = list(ARM_BASE_POSITION)
    a_o = [0.0, 0.0, 0.0]
    w = [0.0, 0.0, 0.0]
    alpha = [0.0, 0.0, 0.0]
    bodies = []
    for i in range(ARM_JOINTS):
        R = _rotate_about(R, ARM_JOINT_AXES[i], q[i])
        axis = [R[0][ARM_JOINT_AXES[i]], R[1][ARM_JOINT_AXES[i]], R[2][ARM_JOINT_AXES[i]]]
        w_joint = [axis[k] * qd[i] for k in range(3)]
        wxj = _cross(w, w_joint)
        alpha = [alpha[k] + axis[k] * qdd[i] + wxj[k] for k in range(3)]
        w = [w[k] + w_joint[k] for k in range(3)]
        d = ARM_LINK_LENGTHS[i]
        z = [R[0][2], R[1][2], R[2][2]]
        r_c = [0.5 * d * z[k] for k in range(3)]
        r_e = [d * z[k] for k in range(3)]
        ac = _cross(alpha, r_c)
        wwc = _cross(w, _cross(w, r_c))
        a_c = [a_o[k] + ac[k] + wwc[k] for k in range(3)]
        bodies.append(([o[k] + r_c[k] for k in range(3)], a_c, w, alpha, R, i))
        ae = _cross(alpha, r_e)
        wwe = _cross(w, _cross(w, r_e))
        a_o = [a_o[k] + ae[k] + wwe[k] for k in range(3)]
        o = [o[k] + r_e[k] for k in range(3)]
    bodies.append((o, a_o, w, alpha, R, None))  # the payload, a point mass at the flange
    return bodies


@functools.lru_cache(maxsize=16)
def _home_centres(q_home: tuple[float, ...]) -> tuple:
    """The body centres c_i,home [m] in B of the home pose (cached: it rarely changes)."""
    return tuple(tuple(body[0]) for body in _forward(list(q_home), [0.0] * 7, [0.0] * 7))


def arm_outputs(t: float, q_WB, p: ArmParameters) -> np.ndarray:
    """[F_B (N, 3); T_B (N m, 3); arm mass (kg); p_BoAcm_B (m, 3)] at time t (docstring)."""
    q, qd, qdd = arm_joint_trajectory(t, p)
    qw, qx, qy, qz = (float(x) for x in q_WB)
    g_B = [-p.g * 2.0 * (qx * qz - qw * qy), -p.g * 2.0 * (qy * qz + qw * qx),
           -p.g * (1.0 - 2.0 * (qx * qx + qy * qy))]
    home = _home_centres(tuple(p.q_home))
    bodies = _forward(q, qd, qdd)
    masses = _link_masses(p)
    force = [0.0, 0.0, 0.0]
    torque = [0.0, 0.0, 0.0]
    total = 0.0
    moment = [0.0, 0.0, 0.0]
    r2 = ARM_LINK_RADIUS * ARM_LINK_RADIUS
    for (c, a_c, w, alpha, R, link), c_home, m in zip(bodies, home, masses, strict=True):
        gravity = _cross([c[k] - c_home[k] for k in range(3)], g_B)
        inertial = _cross(c, a_c)
        for k in range(3):
            force[k] -= m * a_c[k]
            torque[k] += m * (gravity[k] - inertial[k])
            moment[k] += m * c[k]
        total += m
        if link is not None:
            d = ARM_LINK_LENGTHS[link]
            transverse = m * (3.0 * r2 + d * d) / 12.0
            axial = 0.5 * m * r2
            w_L = _mattvec(R, w)
            alpha_L = _mattvec(R, alpha)
            Iw = _matvec(R, [transverse * w_L[0], transverse * w_L[1], axial * w_L[2]])
            Ia = _matvec(R, [transverse * alpha_L[0], transverse * alpha_L[1], axial * alpha_L[2]])
            gyro = _cross(w, Iw)
            for k in range(3):
                torque[k] -= Ia[k] + gyro[k]
    com = [moment[k] / total for k in range(3)] if total > 0.0 else [0.0, 0.0, 0.0]
    return np.array(force + torque + [total] + com)


class Arm(LeafSystem):
    """Native twin of the arm FMU: the trajectory and reaction wrench of the module docstring.

    Sampled like the FMU block it replaces: every `period` seconds the outputs become the
    arm's values at the update time with the input at that time, held until the next update
    (no direct feedthrough).

    Input port: ``q_WB`` platform orientation [qw, qx, qy, qz] (4), for the direction of
    gravity in B.
    Output ports:
      - ``arm_wrench_B`` reaction wrench of the arm on the platform, in B at Bo, in excess
        of the arm's weight in its home pose: [F (N, 3); T (N m, 3)] (6)
      - ``arm_mass`` [kg] (1)
      - ``p_BoAcm_B`` arm centre of mass from Bo, in B [m] (3)
    Numeric parameter: ArmParameters.vector(). The period [s] is structure.
    """

    def __init__(self, parameters: ArmParameters | None = None, period: float = 1.0 / 400.0):
        super().__init__()
        self.parameters = (parameters or ArmParameters()).validate()
        self.period = check_positive("arm period", period)
        self.DeclareNumericParameter(BasicVector(self.parameters.vector()))
        self.q_input = self.DeclareVectorInputPort("q_WB", 4)
        initial = arm_outputs(0.0, [1.0, 0.0, 0.0, 0.0], self.parameters)
        self._slices = ((0, 6), (6, 7), (7, 10))
        groups = [self.DeclareDiscreteState(initial[a:b]) for a, b in self._slices]
        self.wrench_output = self.DeclareStateOutputPort("arm_wrench_B", groups[0])
        self.mass_output = self.DeclareStateOutputPort("arm_mass", groups[1])
        self.com_output = self.DeclareStateOutputPort("p_BoAcm_B", groups[2])
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        self._cache_key = None
        self._cache_parameters = None

    def _parameters(self, context) -> ArmParameters:
        vector = context.get_numeric_parameter(0).value()
        key = vector.tobytes()
        if key != self._cache_key:
            self._cache_key = key
            self._cache_parameters = ArmParameters(*vector)
        return self._cache_parameters

    def _update(self, context, discrete_state):
        values = arm_outputs(context.get_time(), self.q_input.Eval(context),
                             self._parameters(context))
        for group, (a, b) in enumerate(self._slices):
            discrete_state.get_mutable_vector(group).set_value(values[a:b])
