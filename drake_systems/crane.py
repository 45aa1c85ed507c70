"""The overhead crane as seen by the SAM: the suspension point's motion and the winch.

Travel (trolley and bridge together): one rest-to-rest straight-line move of the suspension
point S by (travel_x, travel_y) from p_start, starting at travel_start, with a trapezoidal
speed profile limited by travel_max_speed and travel_max_acceleration (bang-coast-bang
acceleration; a triangular profile when the distance is too short to reach the top speed).
For a move of length D with limits v, a, and t_a = v/a:

    D >= v t_a:  accelerate a for t_a, coast at v for (D - v t_a)/v, brake -a for t_a
    D <  v t_a:  accelerate a for sqrt(D/a), brake -a for sqrt(D/a)

Winch: the chain length l1(t) = l1_start + s_1(t) + s_2(t), two rest-to-rest moves with the
same trapezoidal rule (limits winch_max_speed, winch_max_acceleration): the first from
l1_start to l1_target_1 starting at winch_start_1, the second from l1_target_1 to
l1_target_2 starting at winch_start_2 (a target equal to the length before it: no move).

The same equations are the C core of the crane FMU (fmu/sources/crane/sam_crane.c); `Crane`
is their native Drake twin with the ports of the crane interface contract
(docs/fmu-interfaces.md, fmu/contracts/crane.json).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_systems.validation import check_finite, check_nonnegative, check_positive


@dataclass
class CraneProfile:
    """Parameters of the crane's travel and winch profiles (the crane FMU's parameters)."""

    p_start_x: float = 0.0  # [m] suspension point at t = 0, world frame
    p_start_y: float = 0.0  # [m]
    p_start_z: float = 0.0  # [m]
    travel_start: float = 5.0  # [s] start of the travel move
    travel_x: float = 0.0  # [m] travel distance along Wx
    travel_y: float = 0.0  # [m] travel distance along Wy
    travel_max_speed: float = 0.5  # [m/s]
    travel_max_acceleration: float = 0.25  # [m/s2]
    l1_start: float = 6.0  # [m] chain length at t = 0
    winch_start_1: float = 10.0  # [s] start of the first winch move
    l1_target_1: float = 6.0  # [m] chain length after the first winch move
    winch_start_2: float = 40.0  # [s] start of the second winch move
    l1_target_2: float = 6.0  # [m] chain length after the second winch move
    winch_max_speed: float = 0.2  # [m/s]
    winch_max_acceleration: float = 0.1  # [m/s2]

    def validate(self, prefix: str = "crane.parameters") -> CraneProfile:
        for f in fields(self):
            check_finite(f"{prefix}.{f.name}", getattr(self, f.name))
        for name in ("travel_max_speed", "travel_max_acceleration", "l1_start", "l1_target_1",
                     "l1_target_2", "winch_max_speed", "winch_max_acceleration"):
            check_positive(f"{prefix}.{name}", getattr(self, name))
        for name in ("travel_start", "winch_start_1", "winch_start_2"):
            check_nonnegative(f"{prefix}.{name}", getattr(self, name))
        return self

    def vector(self) -> np.ndarray:
        return np.array([getattr(self, f.name) for f in fields(self)], dtype=float)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


# Units of the CraneProfile fields (FMI unit names), in field order.
CRANE_PARAMETER_UNITS = {
    "p_start_x": "m", "p_start_y": "m", "p_start_z": "m", "travel_start": "s",
    "travel_x": "m", "travel_y": "m", "travel_max_speed": "m/s",
    "travel_max_acceleration": "m/s2", "l1_start": "m", "winch_start_1": "s",
    "l1_target_1": "m", "winch_start_2": "s", "l1_target_2": "m", "winch_max_speed": "m/s",
    "winch_max_acceleration": "m/s2",
}


def trapezoid_move(t: float, distance: float, max_speed: float,
                   max_acceleration: float) -> tuple[float, float, float]:
    """(s, ds/dt, d2s/dt2) at time t after the start of a rest-to-rest move of `distance`.

    Acceleration switches take the new value from the switching time on (t < t_a: +a).
    """
    if t <= 0.0 or distance == 0.0:
        return 0.0, 0.0, 0.0
    sign = 1.0 if distance > 0.0 else -1.0
    d = abs(distance)
    a = max_acceleration
    t_a = max_speed / a
    if d >= max_speed * t_a:
        v_top = max_speed
        t_c = (d - max_speed * t_a) / max_speed
    else:
        t_a = math.sqrt(d / a)
        v_top = a * t_a
        t_c = 0.0
    t_end = 2.0 * t_a + t_c
    if t < t_a:
        s, v, acc = 0.5 * a * t * t, a * t, a
    elif t < t_a + t_c:
        s, v, acc = 0.5 * a * t_a * t_a + v_top * (t - t_a), v_top, 0.0
    elif t < t_end:
        r = t_end - t
        s, v, acc = d - 0.5 * a * r * r, a * r, -a
    else:
        s, v, acc = d, 0.0, 0.0
    return sign * s, sign * v, sign * acc


# Order of the crane outputs in `crane_motion`.
CRANE_OUTPUT_NAMES = ("p_WS_W_x", "p_WS_W_y", "p_WS_W_z", "v_WS_W_x", "v_WS_W_y", "v_WS_W_z",
                      "a_WS_W_x", "a_WS_W_y", "a_WS_W_z", "l1", "l1_dot")


def crane_motion(t: float, p: CraneProfile) -> np.ndarray:
    """[p_WS_W (m, 3); v_WS_W (m/s, 3); a_WS_W (m/s2, 3); l1 (m); l1_dot (m/s)] at time t."""
    out = np.zeros(11)
    out[0:3] = (p.p_start_x, p.p_start_y, p.p_start_z)
    length = math.hypot(p.travel_x, p.travel_y)
    if length > 0.0:
        ux, uy = p.travel_x / length, p.travel_y / length
        s, v, a = trapezoid_move(t - p.travel_start, length, p.travel_max_speed,
                                 p.travel_max_acceleration)
        out[0] += s * ux
        out[1] += s * uy
        out[3], out[4] = v * ux, v * uy
        out[6], out[7] = a * ux, a * uy
    s1, v1, _ = trapezoid_move(t - p.winch_start_1, p.l1_target_1 - p.l1_start,
                               p.winch_max_speed, p.winch_max_acceleration)
    s2, v2, _ = trapezoid_move(t - p.winch_start_2, p.l1_target_2 - p.l1_target_1,
                               p.winch_max_speed, p.winch_max_acceleration)
    out[9] = p.l1_start + s1 + s2
    out[10] = v1 + v2
    return out


class Crane(LeafSystem):
    """Native twin of the crane FMU: the profiles of the module docstring, sampled.

    Like the FMU block it replaces, the outputs are discrete state updated every `period`
    seconds with the values at the update time (outputs at t_k are the crane's at t_k, held
    until t_k+1), so a native and an FMU crane give the plant the same signals.

    Output ports (world frame W, z up):
      - ``p_WS_W`` suspension point position [m] (3)
      - ``v_WS_W`` its velocity [m/s] (3)
      - ``a_WS_W`` its acceleration [m/s2] (3)
      - ``winch`` [l1 (m); l1_dot (m/s)] chain length and its rate (2)
    Numeric parameter: CraneProfile.vector() (so a scenario can change the profile per
    context). The period [s] is structure.
    """

    def __init__(self, profile: CraneProfile | None = None, period: float = 1.0 / 400.0):
        super().__init__()
        self.profile = (profile or CraneProfile()).validate()
        self.period = check_positive("crane period", period)
        self.DeclareNumericParameter(BasicVector(self.profile.vector()))
        initial = crane_motion(0.0, self.profile)
        self._slices = ((0, 3), (3, 6), (6, 9), (9, 11))
        groups = [self.DeclareDiscreteState(initial[a:b]) for a, b in self._slices]
        self.p_output = self.DeclareStateOutputPort("p_WS_W", groups[0])
        self.v_output = self.DeclareStateOutputPort("v_WS_W", groups[1])
        self.a_output = self.DeclareStateOutputPort("a_WS_W", groups[2])
        self.winch_output = self.DeclareStateOutputPort("winch", groups[3])
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)

    def _profile(self, context) -> CraneProfile:
        return CraneProfile(*context.get_numeric_parameter(0).value())

    def _update(self, context, discrete_state):
        values = crane_motion(context.get_time(), self._profile(context))
        for group, (a, b) in enumerate(self._slices):
            discrete_state.get_mutable_vector(group).set_value(values[a:b])
