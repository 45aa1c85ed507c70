"""Python reference of the exported damping-controller FMU (numpy; no Drake, no FMI).

The same equations, in the same order of floating-point operations and with the same libm
functions (``math.atan2``, ``math.exp``, ...), as ``fmu/sources/controller/sam_controller.c``,
so a compiled FMU can be compared with it to the last bit. At sample k (t_k = t_0 + k h),
from the inputs w[k] = w_WB_B [rad/s], q[k] = q_WB = (qw, qx, qy, qz) and the filter state
x[k] = w_lp [rad/s]:

    yaw  = atan2(2 (qw qz + qx qy), 1 - 2 (qy^2 + qz^2))
    F    = [+Kv (l2 w_y + l1 x_y),  -Kv (l2 w_x + l1 x_x),  0]                 [N]
    T    = [-Kw w_x,  -Kw w_y,  -k_yaw wrap(yaw - yaw_ref) - d_yaw w_z]        [N m]
    F <- F max_force / |F|  if |F| > max_force;   T likewise with max_torque
    x[k+1] = a x[k] + (1 - a) w[k],   a = exp(-h / tau),   tau = 1 / (2 pi cutoff_hz)

with wrap(e) = atan2(sin e, cos e). The output u[k] over [t_k, t_k+1) uses x[k], before the
filter update (see docs/fmu-controller.md for when an FMU importer sees which value).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from drake_systems.controllers import DEFAULT_KV, DEFAULT_KW

__all__ = [
    "ControllerParameters",
    "ReferenceRun",
    "controller_output",
    "example_inputs",
    "filter_coefficient",
    "simulate",
    "wrap_angle",
    "yaw_from_quaternion",
]


def _default_cutoff_hz() -> float:
    from drake_systems.parameters import SamParameters, model_cutoff_hz

    return model_cutoff_hz(SamParameters())


@dataclass
class ControllerParameters:
    """Parameters of the exported controller (FMU start values), SI units."""

    Kv: float = DEFAULT_KV  # [N s/m] velocity-damping gain (the native controller's default)
    Kw: float = DEFAULT_KW  # [N m s/rad] angular-rate damping gain
    l1: float = 6.0  # [m] crane chain length, suspension point to hook
    l2: float = 2.2  # [m] hook to platform centre of mass
    cutoff_hz: float = _default_cutoff_hz()  # [Hz] low-pass cut-off, SPEC rule (0.4706)
    k_yaw: float = 100.0  # [N m/rad] yaw hold stiffness
    d_yaw: float = 60.0  # [N m s/rad] yaw hold damping
    yaw_ref: float = 0.0  # [rad] yaw set point
    max_force: float = math.inf  # [N] saturation of |F| (inf: none)
    max_torque: float = math.inf  # [N m] saturation of |T| (inf: none)
    w_lp_start_x: float = 0.0  # [rad/s] initial filter state
    w_lp_start_y: float = 0.0  # [rad/s]
    w_lp_start_z: float = 0.0  # [rad/s]

    def validate(self, sample_period: float) -> ControllerParameters:
        """Raise ValueError naming the field, value and allowed range (the FMU's own rules)."""
        if not (math.isfinite(sample_period) and sample_period > 0):
            raise ValueError(f"sample_period = {sample_period!r} is not allowed: it must be > 0")
        for name in ("Kv", "Kw", "l1", "l2", "k_yaw", "d_yaw"):
            value = getattr(self, name)
            if not (_is_real(value) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r} is not allowed: it must be a finite "
                                 "number >= 0")
        nyquist_hz = 0.5 / sample_period
        if not (_is_real(self.cutoff_hz) and 0 < self.cutoff_hz <= nyquist_hz):
            raise ValueError(f"cutoff_hz = {self.cutoff_hz!r} is not allowed: it must be > 0 and "
                             f"at most the Nyquist frequency 1/(2h) = {nyquist_hz!r} Hz")
        for name in ("max_force", "max_torque"):
            value = getattr(self, name)
            if not (_is_real(value) and value > 0):
                raise ValueError(f"{name} = {value!r} is not allowed: it must be > 0 "
                                 "(inf: no limit)")
        for name in ("yaw_ref", "w_lp_start_x", "w_lp_start_y", "w_lp_start_z"):
            value = getattr(self, name)
            if not (_is_real(value) and math.isfinite(value)):
                raise ValueError(f"{name} = {value!r} is not allowed: it must be finite")
        return self

    def as_dict(self) -> dict[str, float]:
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


def _is_real(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and value == value


def filter_coefficient(cutoff_hz: float, sample_period: float) -> float:
    """a = exp(-h / tau), tau = 1 / (2 pi cutoff_hz) (dimensionless)."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return math.exp(-sample_period / tau)


def wrap_angle(angle: float) -> float:
    """Angle wrapped to (-pi, pi] as atan2(sin, cos) [rad] (the native controller's wrap)."""
    return math.atan2(math.sin(angle), math.cos(angle))


def yaw_from_quaternion(qw: float, qx: float, qy: float, qz: float) -> float:
    """Yaw [rad] of R_WB (z-y-x Euler angles) from the quaternion q_WB."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def _saturate(v: list[float], limit: float) -> list[float]:
    norm = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if norm > limit:
        scale = limit / norm
        return [v[0] * scale, v[1] * scale, v[2] * scale]
    return v


def controller_output(p: ControllerParameters, w, q, x) -> np.ndarray:
    """The wrench u = [F_x, F_y, F_z, T_x, T_y, T_z] [N, N m] in frame B from w, q and x."""
    w0, w1, w2 = (float(value) for value in w)
    x0, x1 = float(x[0]), float(x[1])
    force = [p.Kv * (p.l2 * w1 + p.l1 * x1), -(p.Kv * (p.l2 * w0 + p.l1 * x0)), 0.0]
    yaw = yaw_from_quaternion(*(float(value) for value in q))
    torque = [-(p.Kw * w0), -(p.Kw * w1),
              -(p.k_yaw * wrap_angle(yaw - p.yaw_ref)) - p.d_yaw * w2]
    return np.array(_saturate(force, p.max_force) + _saturate(torque, p.max_torque))


@dataclass
class ReferenceRun:
    """A run of the reference controller over n samples.

    u[k]: output at t_k once the inputs of t_k are set, f(w[k], q[k], x[k]) (n x 6);
    u_after_step[k]: output after the step t_k -> t_k+1 with the inputs of t_k still held,
    f(w[k], q[k], x[k+1]) (n x 6); x: filter states x[0..n] (n+1 x 3) [rad/s].
    """

    u: np.ndarray
    u_after_step: np.ndarray
    x: np.ndarray


def simulate(p: ControllerParameters, sample_period: float, w: np.ndarray, q: np.ndarray,
             x0=None) -> ReferenceRun:
    """Step the controller over recorded inputs w (n x 3) [rad/s] and q (n x 4), one sample each."""
    w = np.asarray(w, dtype=float)
    q = np.asarray(q, dtype=float)
    if w.ndim != 2 or w.shape[1] != 3 or q.shape != (w.shape[0], 4):
        raise ValueError(f"w must be n x 3 and q n x 4, got {w.shape} and {q.shape}")
    a = filter_coefficient(p.cutoff_hz, sample_period)
    n = w.shape[0]
    x = np.empty((n + 1, 3))
    x[0] = [p.w_lp_start_x, p.w_lp_start_y, p.w_lp_start_z] if x0 is None else x0
    u = np.empty((n, 6))
    u_after = np.empty((n, 6))
    for k in range(n):
        u[k] = controller_output(p, w[k], q[k], x[k])
        x[k + 1] = [a * x[k, j] + (1.0 - a) * w[k, j] for j in range(3)]
        u_after[k] = controller_output(p, w[k], q[k], x[k + 1])
    return ReferenceRun(u=u, u_after_step=u_after, x=x)


def example_inputs(n: int, sample_period: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A recorded-like IMU sequence (w n x 3 [rad/s], q n x 4), random but seeded.

    Swinging rates (two modes plus noise) and a yaw that turns through more than a full
    revolution, so the yaw error crosses +-pi (the wrap) several times.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) * sample_period
    w = np.empty((n, 3))
    w[:, 0] = 0.3 * np.sin(2 * np.pi * 0.33 * t + rng.uniform(0, 6)) \
        + 0.1 * np.sin(2 * np.pi * 0.7 * t) + 0.02 * rng.standard_normal(n)
    w[:, 1] = 0.4 * np.cos(2 * np.pi * 0.29 * t + rng.uniform(0, 6)) \
        + 0.15 * np.sin(2 * np.pi * 0.65 * t) + 0.02 * rng.standard_normal(n)
    w[:, 2] = 0.05 * rng.standard_normal(n)
    yaw = -2.0 + 9.0 * t / max(t[-1], sample_period) + 0.05 * rng.standard_normal(n)
    tilt = 0.1 * rng.standard_normal((n, 2))
    half = 0.5 * yaw
    # yaw about z composed with a small tilt about x and y (not unit-exact on purpose: the
    # controller uses the formula as given)
    q = np.column_stack([np.cos(half), tilt[:, 0] * 0.01, tilt[:, 1] * 0.01, np.sin(half)])
    return w, q
