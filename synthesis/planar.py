"""The SAM gain design of SPEC section 5 on Drake's planar linearisation.

X = [q1, dq1, theta, dtheta, dtheta_lp] [rad, rad/s, rad, rad/s, rad/s], U = [F (N), T (N m)],
Y = [l2 w + l1 w_lp (m/s), w (rad/s)], U = -diag(Kv, Kw) Y, and the weights

    Q = diag(0, 10, 0, 1, 0),   R = sigma diag(1, 10),   E[x0 x0'] = I,  J = trace(P).

(A, B, C) come from `diagrams.linearization.linearize_planar` (Drake's Linearize of the
planar plant with the low-pass filter); the hand-typed matrices of SPEC section 5 are only
the oracle of the tests. Without a cut-off the filter follows SPEC's rule (half-way between
the model's two mode frequencies).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from diagrams.linearization import LinearModel, linearize_planar
from drake_systems.parameters import SamParameters, model_cutoff_hz
from drake_systems.validation import check_positive
from synthesis.ilmi import OutputFeedbackResult, ilmi_output_feedback

STATE_WEIGHTS = (0.0, 10.0, 0.0, 1.0, 0.0)  # diagonal of Q: only the rates, dq1 the hardest
INPUT_WEIGHTS = (1.0, 10.0)  # diagonal of R / sigma: [1/N^2, 1/(N m)^2]
SIGMA_RANGE = (1e-6, 8e-5)  # SPEC's sweep range of sigma


def planar_weights(sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """(Q, R) of SPEC section 5 for the trade-off sigma > 0."""
    check_positive("sigma", sigma)
    return np.diag(STATE_WEIGHTS), sigma * np.diag(INPUT_WEIGHTS)


def sam_parameters(**overrides: float) -> SamParameters:
    """Nominal SamParameters with some fields replaced (None values are ignored)."""
    values = {name: value for name, value in overrides.items() if value is not None}
    return dataclasses.replace(SamParameters(), **values).validate()


@dataclass
class PlanarDesign:
    """Kv, Kw for one (sigma, plant, cut-off), with the model it was designed on."""

    sigma: float
    cutoff_hz: float  # [Hz] filter cut-off the gains were designed with
    params: SamParameters
    model: LinearModel
    result: OutputFeedbackResult

    @property
    def Kv(self) -> float:
        """Velocity gain [N s/m]."""
        return self.result.Kv

    @property
    def Kw(self) -> float:
        """Rate gain [N m s/rad]."""
        return self.result.Kw

    @property
    def cost(self) -> float:
        return self.result.cost

    def to_dict(self) -> dict:
        """The JSON record of `synthesis.results` (one design)."""
        result = self.result
        return {
            "Kv": self.Kv,
            "Kw": self.Kw,
            "cutoff_hz": self.cutoff_hz,
            "sigma": self.sigma,
            "cost": result.cost,
            "direct_check_cost": result.direct_cost,
            "iterations": result.iterations,
            "seconds": result.solve_seconds,
            "solver": result.solver,
            "solver_status": result.solver_status,
            "start": result.start,
            "closed_loop_poles": [[float(p.real), float(p.imag)]
                                  for p in result.closed_loop_poles],
            "damping_ratios": [float(z) for z in result.damping_ratios],
            "plant": {name: getattr(self.params, name)
                      for name in ("m1", "m2", "l1", "l2", "g", "joint1_damping",
                                   "joint2_damping")},
        }


def planar_model(params: SamParameters | None = None,
                 cutoff_hz: float | None = None) -> tuple[LinearModel, float]:
    """Drake's planar linearisation and the cut-off [Hz] used (SPEC's rule if None)."""
    params = (params or SamParameters()).validate()
    if cutoff_hz is None:
        cutoff_hz = model_cutoff_hz(params)
    check_positive("cutoff_hz", cutoff_hz)
    return linearize_planar(params, cutoff_hz), float(cutoff_hz)


def design_planar(sigma: float, params: SamParameters | None = None,
                  cutoff_hz: float | None = None, *, structure="diagonal",
                  K0: np.ndarray | None = None, check: bool = True,
                  model: LinearModel | None = None) -> PlanarDesign:
    """ILMI design of (Kv, Kw) for the SAM at one sigma (see the module docstring).

    params: plant (nominal SAM if None); cutoff_hz: filter cut-off [Hz] (SPEC's rule if
    None); K0: start gain (e.g. the neighbour's in a sweep); check: run the direct check;
    model: a linearisation already computed for these params and cut-off (skips Drake).
    """
    Q, R = planar_weights(sigma)
    params = (params or SamParameters()).validate()
    if model is None:
        model, cutoff_hz = planar_model(params, cutoff_hz)
    elif cutoff_hz is None:
        cutoff_hz = 1.0 / (2.0 * np.pi * model.tau)
    result = ilmi_output_feedback(model.A, model.B, model.C, Q, R, structure, K0=K0,
                                  check=check)
    return PlanarDesign(sigma=float(sigma), cutoff_hz=float(cutoff_hz), params=params,
                        model=model, result=result)
