"""Gain schedule over the chain length l1 (the crane winch changes it during work).

The SAM design of `synthesis.planar` is repeated on a grid of l1 values (4..10 m by default),
each on Drake's linearisation at that l1 with SPEC's model-rule cut-off at that l1, and the
table (l1, Kv, Kw, cutoff_hz) is interpolated piecewise linearly in l1:

    Kv(l1), Kw(l1), cutoff_hz(l1) = linear interpolation of the table, clamped at its ends.

Controller convention (the same as `drake_systems.controllers`): the damping law always uses
the current l1 in its velocity estimate l1 w_lp + l2 w and the model-rule cut-off of the
current l1; "fixed gains" keep (Kv, Kw) of one design (l1 = 6 m), "scheduled gains" follow
the table. Only (Kv, Kw) differ between the two.

`linear_settling_time` measures, on the linearised closed loop, how long a swing takes to
decay below a fraction of its initial size; `compare_fixed_and_scheduled` reports it for both
gain choices at given chain lengths.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from drake_systems.parameters import SamParameters
from drake_systems.scheduled_gains import check_schedule_table, gains_at
from drake_systems.validation import ConfigError, check_positive
from synthesis.lyapunov import lyapunov_cost
from synthesis.planar import PlanarDesign, design_planar, planar_model, planar_weights

L1_RANGE = (4.0, 10.0)  # [m] chain lengths of SPEC section 1


@dataclass
class GainSchedule:
    """A table of designs over l1 and its interpolation."""

    sigma: float
    l1: np.ndarray  # [m] strictly increasing grid
    Kv: np.ndarray  # [N s/m]
    Kw: np.ndarray  # [N m s/rad]
    cutoff_hz: np.ndarray  # [Hz]
    cost: np.ndarray  # trace(P) of each design

    def gains_at(self, l1: float) -> tuple[float, float, float]:
        """(Kv, Kw, cutoff_hz) at chain length l1 [m] (see `interpolate_gains`)."""
        return interpolate_gains(self.table(), l1)

    def table(self) -> dict[str, list[float]]:
        """The schedule table of the gains file schema (`synthesis.results`)."""
        return {"l1": self.l1.tolist(), "Kv": self.Kv.tolist(), "Kw": self.Kw.tolist(),
                "cutoff_hz": self.cutoff_hz.tolist()}


def interpolate_gains(table: dict, l1: float) -> tuple[float, float, float]:
    """(Kv, Kw, cutoff_hz) linearly interpolated in l1 [m] from a schedule table.

    Outside the table's l1 range the end values are held (a winch reading slightly out of
    range must not extrapolate the gains).
    """
    return gains_at(check_schedule_table(table), l1)


def l1_grid(low: float = L1_RANGE[0], high: float = L1_RANGE[1], step: float = 0.5) -> np.ndarray:
    check_positive("l1 low", low)
    check_positive("l1 step", step)
    if high <= low:
        raise ConfigError(f"l1 range [{low!r}, {high!r}] is empty: high must exceed low")
    count = int(round((high - low) / step)) + 1
    return np.linspace(low, high, max(count, 2))


def design_schedule(sigma: float, l1_values=None, params: SamParameters | None = None, *,
                    check: bool = True) -> tuple[GainSchedule, list[PlanarDesign]]:
    """Designs on the l1 grid (default 4..10 m by 0.5 m), warm started along the grid."""
    params = params or SamParameters()
    l1_values = l1_grid() if l1_values is None else np.asarray(l1_values, dtype=float)
    if l1_values.ndim != 1 or l1_values.size < 2 or np.any(np.diff(l1_values) <= 0):
        raise ConfigError(f"l1 grid {l1_values} must be strictly increasing with >= 2 points")
    designs = []
    K0 = None
    for l1 in l1_values:
        at_l1 = _with_l1(params, l1)
        design = design_planar(sigma, at_l1, None, K0=K0, check=check)
        K0 = design.result.K
        designs.append(design)
    schedule = GainSchedule(
        sigma=float(sigma), l1=l1_values.copy(),
        Kv=np.array([d.Kv for d in designs]), Kw=np.array([d.Kw for d in designs]),
        cutoff_hz=np.array([d.cutoff_hz for d in designs]),
        cost=np.array([d.cost for d in designs]))
    return schedule, designs


def _with_l1(params: SamParameters, l1: float) -> SamParameters:
    import dataclasses

    return dataclasses.replace(params, l1=float(l1)).validate()


def linear_settling_time(A_closed: np.ndarray, x0: np.ndarray, *, fraction: float = 0.05,
                         angle_indices=(0, 2), horizon: float = 120.0,
                         step: float = 0.01) -> float:
    """Time [s] after which the swing angles stay below `fraction` of their initial size.

    The swing size is the Euclidean norm of the angle states (q1, theta for the SAM) of the
    linear closed loop dX = A_closed X from x0, sampled every `step` seconds; inf if it has
    not settled within `horizon`.
    """
    indices = list(angle_indices)
    size0 = np.linalg.norm(x0[indices])
    if size0 == 0:
        raise ConfigError("x0 has zero swing angles: nothing to settle")
    transition = scipy.linalg.expm(A_closed * step)
    x = np.array(x0, dtype=float)
    last_above = 0.0
    for k in range(1, int(horizon / step) + 1):
        x = transition @ x
        if np.linalg.norm(x[indices]) > fraction * size0:
            last_above = k * step
    if last_above >= horizon - step:
        return float("inf")
    return last_above + step


def compare_fixed_and_scheduled(schedule: GainSchedule, fixed_gains: tuple[float, float],
                                l1_values=(4.0, 10.0), params: SamParameters | None = None,
                                x0=None) -> list[dict]:
    """Cost and linear settling time of fixed vs scheduled gains at the given l1 [m].

    x0 defaults to a 5 deg swing of the chain with the platform hanging along it
    (q1 = theta = 5 deg, rates zero, filter at rest). Returns one dict per l1.
    """
    params = params or SamParameters()
    x0 = np.radians([5.0, 0.0, 5.0, 0.0, 0.0]) if x0 is None else np.asarray(x0, dtype=float)
    Q, R = planar_weights(schedule.sigma)
    rows = []
    for l1 in l1_values:
        model, cutoff_hz = planar_model(_with_l1(params, l1))
        row = {"l1": float(l1), "cutoff_hz": cutoff_hz}
        Kv_s, Kw_s, _ = schedule.gains_at(l1)
        for name, (Kv, Kw) in (("fixed", fixed_gains), ("scheduled", (Kv_s, Kw_s))):
            K = np.diag([Kv, Kw])
            cost, _ = lyapunov_cost(model.A, model.B, model.C, Q, R, K)
            A_closed = model.A - model.B @ K @ model.C
            row[f"{name}_Kv"] = float(Kv)
            row[f"{name}_Kw"] = float(Kw)
            row[f"{name}_cost"] = cost
            row[f"{name}_settling_s"] = linear_settling_time(A_closed, x0)
        rows.append(row)
    return rows
