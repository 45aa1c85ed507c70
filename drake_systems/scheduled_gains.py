"""Gain scheduling over the chain length: the damping gains as a function of an l1 input.

The crane winch changes the chain length l1 during work, and the optimal (Kv, Kw) change with
it (`sam-damping synth schedule`). A schedule table {l1 [m], Kv [N s/m], Kw [N m s/rad],
cutoff_hz [Hz]} (the "schedule" of a gains file, `synthesis.results`) is interpolated
piecewise linearly in l1, holding the end values outside the table:

    Kv(l1), Kw(l1), cutoff_hz(l1) = interp(l1; table)

Two systems:

- ScheduledGains: input ``l1`` [m] (1); output ``gains`` [Kv, Kw, cutoff_hz] (3).
- ScheduledImuDampingController: the IMU-only law of `drake_systems.controllers`
  (`damping_wrench`, with its yaw hold and saturation) whose Kv, Kw and l1 follow the
  ``l1`` input port. Input ports ``w_WB_B`` [rad/s] (3), ``w_lp_B`` [rad/s] (3),
  ``q_WB`` [qw, qx, qy, qz] (4), ``l1`` [m] (1); output ``propeller_wrench_B``
  [F (N, 3); T (N m, 3)] in B. The filter cut-off is the low-pass filter's business; its
  scheduled value is on ScheduledGains' output for a filter that can follow it.

Both are double-only LeafSystems (the interpolation is not differentiable at the table's
nodes); for a linearisation at one l1 use ImuDampingController with `gains_at(l1)`.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_systems.controllers import DampingGains, damping_wrench
from drake_systems.imu import yaw_from_quaternion
from drake_systems.validation import ConfigError, check_positive

_TABLE_KEYS = ("l1", "Kv", "Kw", "cutoff_hz")


def check_schedule_table(table: dict) -> dict[str, np.ndarray]:
    """The table as arrays, checked: equal lengths >= 2, l1 strictly increasing, all > 0."""
    arrays = {}
    for key in _TABLE_KEYS:
        if key not in table:
            raise ConfigError(f"schedule table has no {key!r} (needs {', '.join(_TABLE_KEYS)})")
        values = np.asarray(table[key], dtype=float)
        if values.ndim != 1 or values.size < 2:
            raise ConfigError(f"schedule.{key} must be a list of >= 2 numbers")
        if not np.all(np.isfinite(values)) or np.any(values <= 0):
            raise ConfigError(f"schedule.{key} = {values.tolist()} must be finite and > 0")
        arrays[key] = values
    if len({values.size for values in arrays.values()}) != 1:
        raise ConfigError("schedule lists have different lengths")
    if np.any(np.diff(arrays["l1"]) <= 0):
        raise ConfigError(f"schedule.l1 = {arrays['l1'].tolist()} must be strictly increasing")
    return arrays


def gains_at(table: dict[str, np.ndarray], l1: float) -> tuple[float, float, float]:
    """(Kv, Kw, cutoff_hz) at chain length l1 [m] from a checked table."""
    check_positive("l1", float(l1))
    return tuple(float(np.interp(l1, table["l1"], table[key])) for key in _TABLE_KEYS[1:])


class ScheduledGains(LeafSystem):
    """(Kv, Kw, cutoff_hz) interpolated from a schedule table at the ``l1`` input (module doc)."""

    def __init__(self, table: dict):
        super().__init__()
        self._table = check_schedule_table(table)
        self.l1_input = self.DeclareVectorInputPort("l1", 1)
        self.gains_output = self.DeclareVectorOutputPort(
            "gains", 3, self._calc_gains, prerequisites_of_calc={self.all_input_ports_ticket()})

    def _calc_gains(self, context, output):
        output.SetFromVector(gains_at(self._table, self.l1_input.Eval(context)[0]))


class ScheduledImuDampingController(LeafSystem):
    """IMU-only damping law with Kv, Kw and l1 following the ``l1`` input (module docstring).

    base: the law's other settings (l2, yaw hold, saturation); its Kv, Kw and l1 are replaced
    by the schedule at the current l1. With table None the gains stay base's and only l1
    follows the input (a fixed-gain law that knows the current chain length).
    """

    def __init__(self, table: dict | None, base: DampingGains | None = None):
        super().__init__()
        self._table = None if table is None else check_schedule_table(table)
        self._base = (base or DampingGains()).validate()
        self.w_input = self.DeclareVectorInputPort("w_WB_B", 3)
        self.w_lp_input = self.DeclareVectorInputPort("w_lp_B", 3)
        self.q_input = self.DeclareVectorInputPort("q_WB", 4)
        self.l1_input = self.DeclareVectorInputPort("l1", 1)
        # Inputs only (not time): with sampled inputs the wrench is computed once per sample,
        # not at every derivative evaluation.
        self.wrench_output = self.DeclareVectorOutputPort(
            "propeller_wrench_B", 6, self._calc_wrench,
            prerequisites_of_calc={self.all_input_ports_ticket()})

    def gains_vector(self, l1: float) -> np.ndarray:
        """DampingGains.vector() with the scheduled Kv, Kw and the current l1."""
        p = self._base.vector()
        if self._table is not None:
            p[0], p[1], _ = gains_at(self._table, l1)
        p[2] = l1
        return p

    def _calc_wrench(self, context, output):
        l1 = float(self.l1_input.Eval(context)[0])
        q = self.q_input.Eval(context)
        yaw = yaw_from_quaternion(q[0], q[1], q[2], q[3])
        output.SetFromVector(damping_wrench(self.w_input.Eval(context),
                                            self.w_lp_input.Eval(context), yaw,
                                            self.gains_vector(l1)))
