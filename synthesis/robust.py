r"""Robust design: one (Kv, Kw) with a guaranteed cost over the chain length and the payload.

Plants. Drake's planar linearisation at every (l1, m2) of a set of design points: l1 on a
grid over 4..10 m (default 4, 5, ..., 10) and m2 without and with a payload (55 and 65 kg by
default). The controller knows l1 (the winch reports it) but not the payload, so at every
point its velocity estimate uses that l1 (C_i) and its cut-off is SPEC's model rule at that
l1 with the nominal platform mass.

Guaranteed cost with a common certificate. For K fixed, every P with

    (A_i - B_i K C_i)'P + P(A_i - B_i K C_i) + Q + C_i'K'RKC_i <= 0   for all i          (R_i)

bounds the cost of each plant: J_i(K) = trace(P_i(K)) <= trace(P). The design minimises the
bound trace(P) over (K, P) jointly; by the completing of the square and the tangent bound of
`synthesis.ilmi`, (R_i) is implied by the LMIs, one per plant with the same P and K,

    [[A_i'P + P A_i + Q + H_i(P; Xi),  (R^1/2 G_i)'],
     [R^1/2 G_i,                        -I         ]] <= 0,
    H_i = -Xi B_si B_si'P - P B_si B_si'Xi + Xi B_si B_si'Xi,  B_si = B_i R^-1/2,
    R^1/2 G_i = R^1/2 K C_i - B_si'P,

and the iteration sets Xi to the last P (which satisfies all (R_i) for the last K, so the
bound decreases monotonically). At the end the bound of the final K is re-solved as an SDP
in P alone (exact for fixed K) and the certificate P is re-checked at every plant.

The plant set is not a polytope in matrix space (A depends on 1/l1 and on m2 jointly, and tau
on l1), so the certificate is proven at the design points and verified a posteriori on a
denser grid (`verify_certificate`): the largest eigenvalue of the left side of (R_i) there is
reported, and the bound holds wherever it is <= 0.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from diagrams.linearization import LinearModel, linearize_planar
from drake_systems.parameters import SamParameters, model_cutoff_hz
from drake_systems.validation import check_nonnegative
from synthesis.ilmi import SOLVER, NotConvergedError, SolverFailure, _sqrtm_psd
from synthesis.lyapunov import SynthesisError, lyapunov_cost
from synthesis.planar import design_planar, planar_weights

DEFAULT_PAYLOAD = 10.0  # [kg] payload carried by the arm


@dataclass
class PlantPoint:
    l1: float  # [m]
    m2: float  # [kg]
    model: LinearModel
    cutoff_hz: float  # [Hz] the controller's cut-off at this point


def plant_points(l1_values, payload_kg: float = DEFAULT_PAYLOAD,
                 params: SamParameters | None = None) -> list[PlantPoint]:
    """Linearisations at every (l1, m2 in {m2, m2 + payload}) (module docstring)."""
    params = (params or SamParameters()).validate()
    check_nonnegative("payload_kg", payload_kg)
    masses = [params.m2] if payload_kg == 0 else [params.m2, params.m2 + payload_kg]
    points = []
    for l1 in l1_values:
        cutoff_hz = model_cutoff_hz(dataclasses.replace(params, l1=float(l1)))
        for m2 in masses:
            at = dataclasses.replace(params, l1=float(l1), m2=float(m2)).validate()
            points.append(PlantPoint(float(l1), float(m2), linearize_planar(at, cutoff_hz),
                                     cutoff_hz))
    return points


COST_SCALE_FACTOR = 30.0  # s = this x the largest true cost; found by trial, see _cost_scale


def _cost_scale(points: list[PlantPoint], Q, R, K) -> float:
    """s for solving the SDPs with Q/s, R/s (the same K, P/s).

    The common certificate's trace is ~10x the true costs; unscaled, Clarabel stalls with a
    dual residual of ~1e-7 ('optimal_inaccurate'). s = 30 x the largest true cost of K over
    the points keeps every number of the SDPs O(1) or below.
    """
    costs = [lyapunov_cost(p.model.A, p.model.B, p.model.C, Q, R, K)[0] for p in points]
    worst = max(costs)
    if not np.isfinite(worst):
        raise SynthesisError(f"K = {np.diag(K)} does not stabilise every plant of the set")
    return float(worst) * COST_SCALE_FACTOR


def guaranteed_cost(points: list[PlantPoint], Q: np.ndarray, R: np.ndarray,
                    K: np.ndarray) -> tuple[float, np.ndarray]:
    """min trace(P) subject to (R_i) at every point, for fixed K: (bound, P)."""
    scale = _cost_scale(points, Q, R, K)
    n = Q.shape[0]
    P = cp.Variable((n, n), symmetric=True)
    constraints = [P >> 0]
    for point in points:
        A, B, C = point.model.A, point.model.B, point.model.C
        A_K = A - B @ K @ C
        KC = K @ C
        lhs = A_K.T @ P + P @ A_K + (Q + KC.T @ R @ KC) / scale
        constraints.append(0.5 * (lhs + lhs.T) << 0)
    problem = cp.Problem(cp.Minimize(cp.trace(P)), constraints)
    problem.solve(solver=SOLVER)
    if problem.status != cp.OPTIMAL:
        raise SolverFailure(f"guaranteed-cost SDP for K = {np.diag(K)}: status {problem.status!r}"
                            " (no common Lyapunov certificate?)")
    return float(problem.value) * scale, 0.5 * (P.value + P.value.T) * scale


def certificate_violation(point: PlantPoint, Q, R, K, P) -> float:
    """Largest eigenvalue of the left side of (R_i) at a point (<= 0: P certifies it)."""
    A, B, C = point.model.A, point.model.B, point.model.C
    A_K = A - B @ K @ C
    KC = K @ C
    lhs = A_K.T @ P + P @ A_K + Q + KC.T @ R @ KC
    return float(np.max(np.linalg.eigvalsh(0.5 * (lhs + lhs.T))))


@dataclass
class RobustResult:
    K: np.ndarray
    P: np.ndarray  # common certificate
    bound: float  # guaranteed cost trace(P) at the design points
    iterations: int
    solve_seconds: float  # [s]
    points: list[PlantPoint]

    @property
    def Kv(self) -> float:
        return float(self.K[0, 0])

    @property
    def Kw(self) -> float:
        return float(self.K[1, 1])


def robust_design(sigma: float, points: list[PlantPoint], K0: np.ndarray, *,
                  rtol: float = 1e-7, max_iterations: int = 300) -> RobustResult:
    """Minimise the common-P guaranteed cost over diagonal K (module docstring)."""
    started = time.perf_counter()
    Q, R = planar_weights(sigma)
    n, m = points[0].model.B.shape
    bound, Xi = guaranteed_cost(points, Q, R, K0)
    # The ILMI SDP is solved for Q/s, R/s (same K, P/s; see _cost_scale).
    cost_scale = _cost_scale(points, Q, R, K0)
    Q_s, R_s = Q / cost_scale, R / cost_scale
    R_half, R_minus_half = _sqrtm_psd(R_s, 0.5), _sqrtm_psd(R_s, -0.5)
    scales = 1.0 / np.sqrt(np.diag(R_s))
    P = cp.Variable((n, n), symmetric=True)
    z = cp.Variable(m)
    W = [cp.Parameter((n, n)) for _ in points]
    V = [cp.Parameter((n, n)) for _ in points]
    constraints = [P >> 0]
    Bs = []
    for i, point in enumerate(points):
        A, B, C = point.model.A, point.model.B, point.model.C
        B_s = B @ R_minus_half
        Bs.append(B_s)
        top = A.T @ P + P @ A + Q_s - W[i] @ P - P @ W[i].T + V[i]
        scaled_G = -B_s.T @ P
        for j in range(m):
            unit = np.zeros((m, m))
            unit[j, j] = scales[j]
            scaled_G = scaled_G + z[j] * (R_half @ unit @ C)
        M = cp.bmat([[top, scaled_G.T], [scaled_G, -np.eye(m)]])
        constraints.append(0.5 * (M + M.T) << 0)
    problem = cp.Problem(cp.Minimize(cp.trace(P)), constraints)
    K = np.asarray(K0, dtype=float)
    converged = False
    iteration = 0
    for iteration in range(1, max_iterations + 1):
        for i, B_s in enumerate(Bs):
            BBT = B_s @ B_s.T
            Xi_s = Xi / cost_scale
            W[i].value = Xi_s @ BBT
            V[i].value = 0.5 * (Xi_s @ BBT @ Xi_s + (Xi_s @ BBT @ Xi_s).T)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # see the status check below
            problem.solve(solver=SOLVER)
        # This SDP only proposes a direction: every accepted gain is certified by the exact
        # guaranteed-cost SDP, which must be 'optimal'. So an inaccurate direction is allowed.
        if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise SolverFailure(f"robust ILMI iteration {iteration}: status {problem.status!r}")
        # Judge the step by the exact bound of the new gain (an SDP in P alone), and take
        # that bound's P as the next Xi; extrapolate the step while the bound falls.
        direction = np.diag(scales * z.value) - K
        best = None
        step = 1.0
        while step <= 64.0:
            trial_K = K + step * direction
            try:
                trial_bound, trial_P = guaranteed_cost(points, Q, R, trial_K)
            except SynthesisError:  # unstable at some point, or no certificate
                break
            if best is not None and not trial_bound < best[0]:
                break
            best = (trial_bound, trial_K, trial_P)
            step *= 2.0
        if best is None or not best[0] < bound:
            converged = True  # no decrease left at the solver's precision
            break
        decrease = (bound - best[0]) / best[0]
        bound, K, Xi = best
        if decrease <= rtol:
            converged = True
            break
    if not converged:
        raise NotConvergedError(f"robust ILMI did not converge in {max_iterations} iterations")
    bound, P_final = guaranteed_cost(points, Q, R, K)
    worst = max(certificate_violation(point, Q, R, K, P_final) for point in points)
    if worst > 1e-6 * max(np.trace(P_final), 1.0):
        raise SynthesisError(f"common certificate fails at a design point (eigenvalue {worst:g})")
    return RobustResult(K=K, P=P_final, bound=bound, iterations=iteration,
                        solve_seconds=time.perf_counter() - started, points=points)


def robust_comparison(sigma: float, *, design_l1=(4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0),
                      check_l1=None, payload_kg: float = DEFAULT_PAYLOAD,
                      params: SamParameters | None = None) -> dict:
    """Robust design vs the l1 = 6 m design vs the schedule, over a dense (l1, m2) grid.

    Returns the gains, the guaranteed bound of the robust and nominal gains at the design
    points, the worst-case and per-point true costs of the three gain choices on the check
    grid (default l1 every 0.25 m), and the largest certificate violation on that grid.
    """
    from synthesis.schedule import design_schedule

    params = (params or SamParameters()).validate()
    check_l1 = np.arange(4.0, 10.0 + 1e-9, 0.25) if check_l1 is None else check_l1
    Q, R = planar_weights(sigma)
    nominal = design_planar(sigma, dataclasses.replace(params, l1=6.0))
    points = plant_points(design_l1, payload_kg, params)
    robust = robust_design(sigma, points, nominal.result.K)
    nominal_bound, _ = guaranteed_cost(points, Q, R, nominal.result.K)
    schedule, _ = design_schedule(sigma, np.asarray(design_l1), params)
    dense = plant_points(check_l1, payload_kg, params)
    rows = []
    for point in dense:
        Kv_s, Kw_s, _ = schedule.gains_at(point.l1)
        row = {"l1": point.l1, "m2": point.m2}
        for name, K in (("robust", robust.K), ("nominal", nominal.result.K),
                        ("schedule", np.diag([Kv_s, Kw_s]))):
            row[name] = lyapunov_cost(point.model.A, point.model.B, point.model.C, Q, R, K)[0]
        row["certificate_violation"] = certificate_violation(point, Q, R, robust.K, robust.P)
        rows.append(row)
    worst = {name: max(row[name] for row in rows) for name in ("robust", "nominal", "schedule")}
    return {
        "sigma": sigma, "payload_kg": payload_kg, "design_l1": list(design_l1),
        "robust": {"Kv": robust.Kv, "Kw": robust.Kw, "bound": robust.bound,
                   "iterations": robust.iterations, "seconds": robust.solve_seconds},
        "nominal": {"Kv": nominal.Kv, "Kw": nominal.Kw, "bound": nominal_bound},
        "worst_case_cost": worst,
        "max_certificate_violation": max(row["certificate_violation"] for row in rows),
        "points": rows,
    }
