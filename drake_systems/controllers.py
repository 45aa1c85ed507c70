"""Damping controllers of the SAM (SPEC section 4): IMU-only, ideal, yaw hold, passive.

IMU-only damping law, planar (SPEC section 4):

    F = -Kv (l1 w_lp + l2 w_b)        T = -Kw w_b        w_lp = 1/(tau s + 1) w_b

3-D: the same law on the two horizontal axes of the platform frame B. A rotation w of link 2
about the hook moves the platform CoM, which lies at r = -l2 Bz from the hook, with
v = w x r = l2 [-w_y, w_x, 0] in B; the slow mode (link 1, about the suspension point, at
-l1 along the chain, nearly parallel to Bz for small q2) adds l1 [-w_lp_y, w_lp_x, 0], with
the filtered rate w_lp standing for the chain's rate. Opposing this estimated velocity:

    F_x = +Kv (l2 w_y + l1 w_lp_y)     F_y = -Kv (l2 w_x + l1 w_lp_x)     F_z = 0
    T_x = -Kw w_x                      T_y = -Kw w_y

and the yaw hold on the measured yaw psi (z-y-x Euler angle of R_WB):

    T_z = -k_yaw wrap(psi - psi_ref) - d_yaw w_z            (wrap to (-pi, pi])

Optional saturation scales F (and T) to norm max_force (max_torque), keeping the direction.
Vertical force is not used for damping. The tests prove these signs (energy falls, pushes in
x, y and at 45 deg are damped).

The ideal law (for comparison only) is given the true platform velocity v_WBo_B:

    F_x = -Kv v_x      F_y = -Kv v_y      T_x,y = -Kw w_x,y      (+ the same yaw hold)

ImuDampingController and IdealDampingController are memoryless LeafSystems with direct
feedthrough; fed by the continuous IMU and low-pass filter they form the continuous controller
used for linearisation. DiscreteImuDampingController is the controller as it runs on the
platform, and as the exported FMU runs it: one sampled system at the IMU rate holding its
filter state and its output wrench. At each sample t_k it reads the held IMU sample w
(with the orientation), and in this order

    u      = damping_wrench(w, x, yaw)          (held until the next sample)
    x     <- a x + (1 - a) w,   a = exp(-h / tau)

Because the IMU samples at the same instants and Drake shows simultaneous updates their
values from before the instant, the sample the controller reads at t_k is the IMU's sample of
t_{k-1}: one period of latency from sensor to propellers, as on the real platform.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import atan2, cos, sin, sqrt
from pydrake.systems.framework import BasicVector, BasicVector_, LeafSystem, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from drake_systems.imu import yaw_from_quaternion
from drake_systems.validation import check_nonnegative, check_positive

# Saturation branches on values, so no symbolic form: double and AutoDiffXd only.
_SCALARS = (float, AutoDiffXd)

# Output-feedback LQR optimum of SPEC section 5 at sigma = 5e-6 for the nominal point-mass
# planar model with the model-rule cut-off (reproduced by `sam-damping synth --sigma 5e-6`).
DEFAULT_KV = 54.0  # [N s/m]
DEFAULT_KW = 73.0  # [N m s/rad]


@dataclass
class DampingGains:
    """Gains and geometry of the damping law."""

    Kv: float = DEFAULT_KV  # [N s/m]
    Kw: float = DEFAULT_KW  # [N m s/rad]
    l1: float = 6.0  # [m]
    l2: float = 2.2  # [m]
    k_yaw: float = 100.0  # [N m/rad] yaw hold stiffness
    d_yaw: float = 60.0  # [N m s/rad] yaw hold damping
    yaw_ref: float = 0.0  # [rad]
    max_force: float = math.inf  # [N] saturation of |F|
    max_torque: float = math.inf  # [N m] saturation of |T|

    def validate(self, prefix: str = "controller") -> DampingGains:
        for name in ("Kv", "Kw", "k_yaw", "d_yaw"):
            check_nonnegative(f"{prefix}.{name}", getattr(self, name))
        for name in ("l1", "l2"):
            check_positive(f"{prefix}.{name}", getattr(self, name))
        for name in ("max_force", "max_torque"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and value > 0):
                raise ValueError(f"{prefix}.{name} = {value!r} is not allowed: it must be > 0 "
                                 "(inf for no limit)")
        if not math.isfinite(self.yaw_ref):
            raise ValueError(f"{prefix}.yaw_ref = {self.yaw_ref!r} must be finite [rad]")
        return self

    def vector(self) -> np.ndarray:
        return np.array([self.Kv, self.Kw, self.l1, self.l2, self.k_yaw, self.d_yaw,
                         self.yaw_ref, self.max_force, self.max_torque])


def wrap_angle(angle):
    """Angle wrapped to (-pi, pi] [rad] (works for floats and AutoDiffXd)."""
    return atan2(sin(angle), cos(angle))


def _saturate(vector, limit):
    if math.isinf(float(_value(limit))):
        return vector
    norm = sqrt(sum(component * component for component in vector))
    if _value(norm) > _value(limit):
        return [component * (limit / norm) for component in vector]
    return vector


def _value(x) -> float:
    return x.value() if hasattr(x, "value") else float(x)


def damping_wrench(w_B, w_lp_B, yaw, p):
    """The IMU-only wrench [F (N, 3); T (N m, 3)] in B (module docstring); p = gains vector."""
    Kv, Kw, l1, l2, k_yaw, d_yaw, yaw_ref, max_force, max_torque = (p[i] for i in range(9))
    force = [Kv * (l2 * w_B[1] + l1 * w_lp_B[1]), -Kv * (l2 * w_B[0] + l1 * w_lp_B[0]),
             0.0 * Kv]
    torque = [-Kw * w_B[0], -Kw * w_B[1],
              -k_yaw * wrap_angle(yaw - yaw_ref) - d_yaw * w_B[2]]
    return np.array(_saturate(force, max_force) + _saturate(torque, max_torque))


def _damping_wrench_float(w_B, w_lp_B, yaw, p) -> np.ndarray:
    """damping_wrench for floats only, without the generic-scalar overhead (same equations)."""
    Kv, Kw, l1, l2, k_yaw, d_yaw, yaw_ref, max_force, max_torque = p.tolist()
    wx, wy, wz = w_B.tolist() if isinstance(w_B, np.ndarray) else w_B
    lx, ly = w_lp_B[0], w_lp_B[1]
    error = yaw - yaw_ref
    error = math.atan2(math.sin(error), math.cos(error))
    u = np.array([Kv * (l2 * wy + l1 * ly), -Kv * (l2 * wx + l1 * lx), 0.0,
                  -Kw * wx, -Kw * wy, -k_yaw * error - d_yaw * wz])
    for start, limit in ((0, max_force), (3, max_torque)):
        if limit < math.inf:
            norm = math.sqrt(u[start] ** 2 + u[start + 1] ** 2 + u[start + 2] ** 2)
            if norm > limit:
                u[start:start + 3] *= limit / norm
    return u


def ideal_wrench(w_B, v_B, yaw, p):
    """The ideal wrench that knows the platform velocity v_WBo_B (module docstring)."""
    Kv, Kw, l1, l2, k_yaw, d_yaw, yaw_ref, max_force, max_torque = (p[i] for i in range(9))
    force = [-Kv * v_B[0], -Kv * v_B[1], 0.0 * Kv]
    torque = [-Kw * w_B[0], -Kw * w_B[1],
              -k_yaw * wrap_angle(yaw - yaw_ref) - d_yaw * w_B[2]]
    return np.array(_saturate(force, max_force) + _saturate(torque, max_torque))


def _memoryless_law(name: str, velocity_port: str, law, doc: str):
    """A scalar-convertible LeafSystem computing `law(w, second input, yaw, gains)`.

    Input ports: ``w_WB_B`` [rad/s] (3), `velocity_port` (3), ``q_WB`` quaternion (4).
    Output port: ``propeller_wrench_B`` [F (N, 3); T (N m, 3)] in B.
    Numeric parameter: DampingGains.vector().
    """

    @TemplateSystem.define(name, T_list=_SCALARS)
    def Template(T):

        class Impl(LeafSystem_[T]):
            __doc__ = doc

            def _construct(self, gains: DampingGains | None = None, converter=None):
                LeafSystem_[T].__init__(self, converter)
                self._gains = (gains or DampingGains()).validate()
                self.DeclareNumericParameter(BasicVector_[T](self._gains.vector()))
                self.w_input = self.DeclareVectorInputPort("w_WB_B", 3)
                self.velocity_input = self.DeclareVectorInputPort(velocity_port, 3)
                self.q_input = self.DeclareVectorInputPort("q_WB", 4)
                self.wrench_output = self.DeclareVectorOutputPort(
                    "propeller_wrench_B", 6, self._calc_wrench,
                    prerequisites_of_calc={self.all_input_ports_ticket(),
                                           self.all_parameters_ticket()})

            def _construct_copy(self, other, converter=None):
                Impl._construct(self, other._gains, converter=converter)

            def _calc_wrench(self, context, output):
                p = context.get_numeric_parameter(0).CopyToVector()
                q = self.q_input.Eval(context)
                yaw = yaw_from_quaternion(q[0], q[1], q[2], q[3])
                output.SetFromVector(law(self.w_input.Eval(context),
                                         self.velocity_input.Eval(context), yaw, p))

        return Impl

    return Template


ImuDampingController_ = _memoryless_law("ImuDampingController_", "w_lp_B", damping_wrench, """\
IMU-only damping law with yaw hold (module docstring), memoryless.

Input ports: ``w_WB_B`` measured angular velocity in B [rad/s] (3); ``w_lp_B`` its low-pass
filtered value [rad/s] (3); ``q_WB`` measured orientation quaternion [qw, qx, qy, qz] (4).
Output port: ``propeller_wrench_B`` [F (N, 3); T (N m, 3)] in B.
Numeric parameter: DampingGains.vector() = [Kv, Kw, l1, l2, k_yaw, d_yaw, yaw_ref,
max_force, max_torque].
""")
ImuDampingController = ImuDampingController_[None]


class DiscreteImuDampingController(LeafSystem):
    """The IMU-only damping law with its filter as one sampled system (module docstring).

    Input ports: ``w_WB_B`` sampled angular velocity in B [rad/s] (3); ``q_WB`` sampled
    orientation quaternion [qw, qx, qy, qz] (4); with l1_input, ``l1`` the current chain
    length [m] (1), e.g. the crane's winch reading.
    Output ports: ``propeller_wrench_B`` [F (N, 3); T (N m, 3)] in B, held (6); ``w_lp_B``
    the filter state after the last update [rad/s] (3).
    Numeric parameters: DampingGains.vector(), then [tau] [s]. The period [s] is structure.

    With l1_input the law uses the l1 read at each sample instead of the gains' l1. With a
    schedule (a table {l1, Kv, Kw, cutoff_hz}, drake_systems.scheduled_gains) Kv, Kw and
    the filter's cut-off also follow it, interpolated at that l1 (tau is then not used).
    """

    def __init__(self, gains: DampingGains | None = None, tau: float = 0.338,
                 period: float = 1.0 / 400.0, *, l1_input: bool = False,
                 schedule: dict | None = None):
        super().__init__()
        self._gains = (gains or DampingGains()).validate()
        check_positive("tau", tau)
        check_positive("period", period)
        self.period = float(period)
        self._schedule = None
        if schedule is not None:
            from drake_systems.scheduled_gains import check_schedule_table, gains_at

            self._schedule = check_schedule_table(schedule)
            self._gains_at = gains_at  # bound here, not imported on every sample
            l1_input = True
        self.DeclareNumericParameter(BasicVector(self._gains.vector()))
        self.DeclareNumericParameter(BasicVector([float(tau)]))
        self.w_input = self.DeclareVectorInputPort("w_WB_B", 3)
        self.q_input = self.DeclareVectorInputPort("q_WB", 4)
        self.l1_input = self.DeclareVectorInputPort("l1", 1) if l1_input else None
        filter_index = self.DeclareDiscreteState(3)
        wrench_index = self.DeclareDiscreteState(6)
        self.wrench_output = self.DeclareStateOutputPort("propeller_wrench_B", wrench_index)
        self.w_lp_output = self.DeclareStateOutputPort("w_lp_B", filter_index)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)

    def _update(self, context, discrete_state):
        p = context.get_numeric_parameter(0).value()
        tau = context.get_numeric_parameter(1).GetAtIndex(0)
        if self.l1_input is not None:
            p = p.copy()
            p[2] = self.l1_input.Eval(context)[0]
            if self._schedule is not None:
                p[0], p[1], cutoff_hz = self._gains_at(self._schedule, p[2])
                tau = 1.0 / (2.0 * math.pi * cutoff_hz)
        a = math.exp(-self.period / tau)
        w = self.w_input.Eval(context)
        qw, qx, qy, qz = self.q_input.Eval(context)
        x = context.get_discrete_state(0).value()
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        u = _damping_wrench_float(w, x, yaw, p)
        if not math.isfinite(u.sum()):
            names = ("F_x", "F_y", "F_z", "T_x", "T_y", "T_z")
            bad = ", ".join(n for n, value in zip(names, u, strict=True)
                            if not math.isfinite(value))
            raise RuntimeError(
                f"{self.get_name()}: non-finite wrench {bad} at t = {context.get_time():.6g} s "
                f"from the IMU sample w_WB_B = {list(w)} rad/s and filter state {list(x)}")
        discrete_state.set_value(1, u)
        discrete_state.set_value(0, a * x + (1.0 - a) * w)


IdealDampingController_ = _memoryless_law("IdealDampingController_", "v_WBo_B", ideal_wrench, """\
Ideal damping law given the true platform velocity (comparison only).

Input ports: ``w_WB_B`` [rad/s] (3); ``v_WBo_B`` true platform CoM velocity in B [m/s] (3);
``q_WB`` orientation quaternion (4).
Output port: ``propeller_wrench_B`` [F (N, 3); T (N m, 3)] in B.
Numeric parameter: DampingGains.vector() (l1, l2 unused).
""")
IdealDampingController = IdealDampingController_[None]


@TemplateSystem.define("PlanarDampingController_", T_list=_SCALARS)
def PlanarDampingController_(T):

    class Impl(LeafSystem_[T]):
        """Planar damping law: F = -Kv (l1 w_lp + l2 w) (or -Kv v_b, ideal), T = -Kw w.

        Input ports: ``w_WB`` platform rate [rad/s] (1); ``w_lp`` filtered rate [rad/s] (1)
        for the IMU-only law, or ``v_b`` true velocity [m/s] (1) when ideal=True.
        Output port: ``propeller_wrench`` [F (N), T (N m)] (2).
        Numeric parameter: [Kv, Kw, l1, l2].
        """

        def _construct(self, gains: DampingGains | None = None, ideal: bool = False,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._gains = (gains or DampingGains()).validate()
            self._ideal = bool(ideal)
            g = self._gains
            self.DeclareNumericParameter(BasicVector_[T]([g.Kv, g.Kw, g.l1, g.l2]))
            self.w_input = self.DeclareVectorInputPort("w_WB", 1)
            self.velocity_input = self.DeclareVectorInputPort("v_b" if ideal else "w_lp", 1)
            self.wrench_output = self.DeclareVectorOutputPort(
                "propeller_wrench", 2, self._calc_wrench,
                prerequisites_of_calc={self.all_input_ports_ticket(),
                                       self.all_parameters_ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._gains, other._ideal, converter=converter)

        def _calc_wrench(self, context, output):
            Kv, Kw, l1, l2 = context.get_numeric_parameter(0).CopyToVector()
            w = self.w_input.Eval(context)[0]
            second = self.velocity_input.Eval(context)[0]
            v_estimate = second if self._ideal else l1 * second + l2 * w
            output.SetFromVector(np.array([-Kv * v_estimate, -Kw * w]))

    return Impl


PlanarDampingController = PlanarDampingController_[None]
