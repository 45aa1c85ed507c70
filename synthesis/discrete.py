r"""Discrete-time design: the damping law as it runs, sampled at the IMU rate.

The sampled loop (period h = 1/rate [s]):

- the plant part of Drake's linearisation (states q1, dq1, theta, dtheta) is held by a
  zero-order hold: x_p[k+1] = Ad x_p[k] + Bd u[k], (Ad, Bd) = exact ZOH discretisation;
- the low-pass filter is the discrete one of the controller,
      w_lp[k+1] = a w_lp[k] + (1 - a) w[k],   a = exp(-h / tau);
- u[k] = -K y[k], y = C X (delay_samples = 0), or u[k] = -K y[k-1] (delay_samples = 1: the
  sample of the previous instant, as `drake_systems.controllers.DiscreteImuDampingController`
  sees it); then the state is z = [X; R^1/2 u] and u[0] = 0.

The cost is the continuous one of SPEC section 5, J = E integral (X'QX + U'RU) dt, evaluated
exactly on the sampled-data loop: with the hold, the integral over one period is a quadratic
form [X; u]' W [X; u] of the sample (Van Loan 1978, "Computing integrals involving the matrix
exponential", IEEE TAC 23(3)), so J = trace(X0 P) with

    z[k+1] = Phi(K) z[k],  Phi(K) = F - G K H,   stage cost |E(K) z|^2,  E(K) = Nz - Nu K H,
    P = Phi' P Phi + E'E,  X0 = E[z0 z0'] (I on X, 0 on a delayed u).

Costs are therefore directly comparable with the continuous design's trace(P).

The LMIs. P >= Phi'P Phi + E'E is, by Schur complements,
[[P, Phi', E'], [Phi, P^-1, 0], [E, 0, I]] >= 0. The only non-convex entry, P^-1, is convex
in P, so its tangent at Xi is a lower bound, P^-1 >= 2 Xi^-1 - Xi^-1 P Xi^-1, and after the
congruence diag(I, Xi, I)

    [[P,        Phi(K)'Xi,  E(K)'],
     [Xi Phi(K), 2 Xi - P,  0    ],
     [E(K),      0,         I    ]] >= 0                                           (LMI_d)

is linear in (P, K) and implies the Lyapunov inequality, tight at Xi = P. At the IMU rates
Phi = I + O(h) and (LMI_d) is nearly singular (its slack is O(h)); it is solved in the
equivalent form obtained by the congruence [x; y; w] = [u; -u + sqrt(h) v; sqrt(h) w] and a
division by h, with Gamma(K) = (Phi(K) - I) / h:

    [[-(Gamma'Xi + Xi Gamma),              (P - Xi)/sqrt(h) + sqrt(h) Gamma'Xi,  E'/sqrt(h)],
     [((P - Xi)/sqrt(h) + sqrt(h) Gamma'Xi)', 2 Xi - P,                          0         ],
     [E/sqrt(h),                             0,                                 I         ]]
                                                                                   >= 0,

whose blocks stay O(1) as h -> 0 (E'E / h tends to the continuous weights). Each step
minimises trace(X0 P) under (LMI_d) for the true Lyapunov P(K_k) as Xi, exactly as the
continuous ILMI of `synthesis.ilmi` (the same acceptance on the true cost, extrapolated
steps, stopping rule and direct BFGS check); this is the discrete-time counterpart of the
linearisation idea of Cao, Lam and Sun (1998).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.linalg
import scipy.optimize

from diagrams.linearization import LinearModel
from drake_systems.validation import ConfigError, check_positive
from synthesis.ilmi import SOLVER, NotConvergedError, NotOptimalError, SolverFailure
from synthesis.lyapunov import SynthesisError, structure_mask

FILTER_INDEX = 4  # dtheta_lp in X = [q1, dq1, theta, dtheta, dtheta_lp]


@dataclass
class SampledLoop:
    """z[k+1] = (F - G K H) z[k], stage cost |(Nz - Nu K H) z|^2, J = trace(X0 P)."""

    F: np.ndarray
    G: np.ndarray
    H: np.ndarray
    Nz: np.ndarray
    Nu: np.ndarray
    X0: np.ndarray
    period: float  # [s]
    a: float  # discrete filter pole exp(-h / tau)
    delay_samples: int


def sampled_loop(model: LinearModel, Q: np.ndarray, R: np.ndarray, rate_hz: float, *,
                 delay_samples: int = 0) -> SampledLoop:
    """The sampled-data SAM loop of the module docstring from a continuous LinearModel."""
    check_positive("rate_hz", rate_hz)
    if delay_samples not in (0, 1):
        raise ConfigError(f"delay_samples = {delay_samples!r} is not allowed: it must be 0 or 1")
    A, B, C = model.A, model.B, model.C
    n, m = B.shape
    f = FILTER_INDEX
    plant = [i for i in range(n) if i != f]
    if np.any(A[np.ix_(plant, [f])] != 0) or np.any(B[f] != 0):
        raise ConfigError("the model's filter state must not drive the plant nor see the input")
    tau = model.tau
    filter_row = A[f, plant] * tau  # w = filter_row @ x_p (the filter's input)
    if abs(A[f, f] * tau + 1.0) > 1e-9:
        raise ConfigError(f"the filter row of A is not 1/tau (w - w_lp) with tau = {tau!r}")
    h = 1.0 / rate_hz
    a = math.exp(-h / tau)
    # Van Loan: continuous evolution of [x_p; w_lp; u] between samples (w_lp, u held).
    size = n + m
    F_c = np.zeros((size, size))
    F_c[np.ix_(plant, plant)] = A[np.ix_(plant, plant)]
    F_c[np.ix_(plant, range(n, size))] = B[plant]
    weight = scipy.linalg.block_diag(Q, R)
    van_loan = np.block([[-F_c.T, weight], [np.zeros((size, size)), F_c]]) * h
    E = scipy.linalg.expm(van_loan)
    Phi_c = E[size:, size:]
    W = Phi_c.T @ E[:size, size:]
    W = 0.5 * (W + W.T)
    Ad = Phi_c[:n, :n].copy()
    Bd = Phi_c[:n, n:].copy()
    Ad[f, :] = 0.0
    Ad[f, plant] = (1.0 - a) * filter_row
    Ad[f, f] = a
    Bd[f, :] = 0.0
    values, vectors = np.linalg.eigh(W)
    keep = values > 1e-14 * values.max()
    W_half = (vectors[:, keep] * np.sqrt(values[keep])).T  # W = W_half' W_half
    if delay_samples == 0:
        return SampledLoop(F=Ad, G=Bd, H=C, Nz=W_half[:, :n], Nu=W_half[:, n:], X0=np.eye(n),
                           period=h, a=a, delay_samples=0)
    # z = [X; R^1/2 u]: the held input in units of its cost weight, so that the LMI's blocks
    # on X and on u are of one size (a similarity, K and the cost are unchanged).
    R_half = scipy.linalg.sqrtm(R).real
    R_minus_half = np.linalg.inv(R_half)
    F = np.block([[Ad, Bd @ R_minus_half], [np.zeros((m, n + m))]])
    G = np.vstack([np.zeros((n, m)), R_half])
    H = np.hstack([C, np.zeros((C.shape[0], m))])
    X0 = scipy.linalg.block_diag(np.eye(n), np.zeros((m, m)))
    Nz = W_half @ scipy.linalg.block_diag(np.eye(n), R_minus_half)
    return SampledLoop(F=F, G=G, H=H, Nz=Nz, Nu=np.zeros((W_half.shape[0], m)), X0=X0,
                       period=h, a=a, delay_samples=1)


def discrete_cost(loop: SampledLoop, K: np.ndarray) -> tuple[float, np.ndarray | None]:
    """(trace(X0 P), P) of the sampled loop; (inf, None) if Phi(K) is not Schur stable."""
    Phi = loop.F - loop.G @ K @ loop.H
    if np.max(np.abs(np.linalg.eigvals(Phi))) >= 1.0 - 1e-12:
        return float("inf"), None
    E = loop.Nz - loop.Nu @ K @ loop.H
    P = scipy.linalg.solve_discrete_lyapunov(Phi.T, E.T @ E)
    P = 0.5 * (P + P.T)
    return float(np.trace(loop.X0 @ P)), P


def discrete_cost_gradient(loop: SampledLoop, K: np.ndarray):
    """J and dJ/dK = -2 (G'P Phi + Nu'E) L H' with L = Phi L Phi' + X0."""
    cost, P = discrete_cost(loop, K)
    if P is None:
        return cost, None
    Phi = loop.F - loop.G @ K @ loop.H
    E = loop.Nz - loop.Nu @ K @ loop.H
    L = scipy.linalg.solve_discrete_lyapunov(Phi, loop.X0)
    return cost, -2.0 * (loop.G.T @ P @ Phi + loop.Nu.T @ E) @ L @ loop.H.T


@dataclass
class DiscreteResult:
    K: np.ndarray
    P: np.ndarray
    cost: float
    iterations: int
    solve_seconds: float  # [s]
    solver_status: str
    closed_loop_poles: np.ndarray  # eigenvalues of Phi(K) (z-plane)
    direct_cost: float | None
    rate_hz: float
    delay_samples: int

    @property
    def Kv(self) -> float:
        return float(self.K[0, 0])

    @property
    def Kw(self) -> float:
        return float(self.K[1, 1])


def ilmi_discrete(loop: SampledLoop, K0: np.ndarray, structure="diagonal", *,
                  rtol: float = 1e-8, max_iterations: int = 300, check: bool = True,
                  check_rtol: float = 1e-4) -> DiscreteResult:
    """Minimise trace(X0 P) of the sampled loop over structured K by (LMI_d) iterations.

    K0 must stabilise the sampled loop (the continuous design does at the IMU rates).
    """
    started = time.perf_counter()
    m, p = K0.shape
    mask = structure_mask(structure, m, p)
    K = np.where(mask, np.asarray(K0, dtype=float), 0.0)
    cost, P = discrete_cost(loop, K)
    if P is None:
        raise SynthesisError("the start gain does not stabilise the sampled loop")
    free = [tuple(index) for index in np.argwhere(mask)]
    scales = np.array([max(abs(K[j, k]), 1.0) for j, k in free])
    nz = loop.F.shape[0]
    ne = loop.Nz.shape[0]
    h = loop.period
    root_h = math.sqrt(h)
    Xi = cp.Parameter((nz, nz), symmetric=True)
    Xi_Gamma0 = cp.Parameter((nz, nz))  # Xi (F - I) / h
    Xi_D = [cp.Parameter((nz, nz)) for _ in free]  # Xi G E_j H / h (scaled unit gains)
    Pv = cp.Variable((nz, nz), symmetric=True)
    y = cp.Variable(len(free))
    D = []
    for (j, k), scale in zip(free, scales, strict=True):
        unit = np.zeros((m, p))
        unit[j, k] = scale
        D.append((loop.G @ unit @ loop.H / h, loop.Nu @ unit @ loop.H))
    Xi_Gamma = Xi_Gamma0
    E_K = loop.Nz
    for i, (_, ND) in enumerate(D):
        Xi_Gamma = Xi_Gamma - y[i] * Xi_D[i]
        E_K = E_K - y[i] * ND
    # (LMI_d) after the congruence [x; y; w] = [u; -u + sqrt(h) v; sqrt(h) w'] and division by
    # h, with Gamma = (Phi - I) / h: every block is O(1) as h -> 0 (module docstring).
    cross = (Pv - Xi) / root_h + root_h * Xi_Gamma.T
    M = cp.bmat([[-(Xi_Gamma + Xi_Gamma.T), cross, E_K.T / root_h],
                 [cross.T, 2 * Xi - Pv, np.zeros((nz, ne))],
                 [E_K / root_h, np.zeros((ne, nz)), np.eye(ne)]])
    problem = cp.Problem(cp.Minimize(cp.trace(loop.X0 @ Pv)), [0.5 * (M + M.T) >> 0, Pv >> 0])
    Gamma0 = (loop.F - np.eye(nz)) / h
    status = "not run"
    previous_decrease, ratio, converged = None, 0.0, False
    iteration = 0
    for iteration in range(1, max_iterations + 1):
        Xi.value = P
        Xi_Gamma0.value = P @ Gamma0
        for parameter, (GD, _) in zip(Xi_D, D, strict=True):
            parameter.value = P @ GD
        try:
            problem.solve(solver=SOLVER)
        except cp.error.SolverError as error:
            raise SolverFailure(f"discrete ILMI iteration {iteration}: {error}") from error
        status = problem.status
        if status != cp.OPTIMAL:
            raise SolverFailure(f"discrete ILMI iteration {iteration}: {SOLVER} returned "
                                f"status {status!r}, not 'optimal'")
        K_sdp = np.zeros((m, p))
        for (j, k), scale, value in zip(free, scales, y.value, strict=True):
            K_sdp[j, k] = scale * value
        direction = K_sdp - K
        best = (cost, K, P)
        step = 1.0
        while step <= 1024.0:
            trial_cost, trial_P = discrete_cost(loop, K + step * direction)
            if not trial_cost < best[0]:
                break
            best = (trial_cost, K + step * direction, trial_P)
            step *= 2.0
        decrease = (cost - best[0]) / best[0]
        cost, K, P = best
        if previous_decrease is not None and previous_decrease > 0:
            ratio = min(max(decrease / previous_decrease, 0.0), 0.999)
        previous_decrease = decrease
        remaining = decrease * ratio / (1.0 - ratio) if decrease > 0 else 0.0
        if decrease <= rtol and remaining <= rtol:
            converged = True
            break
    if not converged:
        raise NotConvergedError(f"discrete ILMI did not converge in {max_iterations} "
                                f"iterations (cost {cost:.10g})")
    direct_cost = None
    if check:
        direct_K, direct_cost = _direct_discrete(loop, K, mask)
        if direct_cost < (1.0 - check_rtol) * cost:
            raise NotOptimalError(
                f"the discrete LMI answer is not optimal: cost {cost:.10g} with K = {K[mask]}, "
                f"a direct minimisation reaches {direct_cost:.10g} with K = {direct_K[mask]}")
    poles = np.linalg.eigvals(loop.F - loop.G @ K @ loop.H)
    return DiscreteResult(K=K, P=P, cost=cost, iterations=iteration,
                          solve_seconds=time.perf_counter() - started, solver_status=status,
                          closed_loop_poles=poles, direct_cost=direct_cost,
                          rate_hz=1.0 / loop.period, delay_samples=loop.delay_samples)


def _direct_discrete(loop: SampledLoop, K_start: np.ndarray, mask: np.ndarray):
    scale = np.where(np.abs(K_start[mask]) > 0, np.abs(K_start[mask]), 1.0)

    def objective(x):
        K = np.zeros_like(K_start)
        K[mask] = x * scale
        cost, gradient = discrete_cost_gradient(loop, K)
        if gradient is None:
            return np.inf, np.zeros_like(x)
        return cost, gradient[mask] * scale

    with np.errstate(invalid="ignore", over="ignore"):
        solution = scipy.optimize.minimize(objective, K_start[mask] / scale, jac=True,
                                           method="BFGS", options={"gtol": 1e-10})
    K = np.zeros_like(K_start)
    K[mask] = solution.x * scale
    cost, _ = discrete_cost(loop, K)
    return K, cost


def discrete_comparison(sigma: float, rates_hz=(400.0, 50.0), params=None, cutoff_hz=None, *,
                        delay_samples: int = 0) -> list[dict]:
    """Continuous design vs discrete designs at each rate: gains, costs, relative changes.

    For each rate: the continuous gains' cost on the sampled loop (what running the
    continuous design at that rate costs), and the discrete design's gains and cost.
    """
    from synthesis.planar import design_planar, planar_weights

    continuous = design_planar(sigma, params, cutoff_hz)
    Q, R = planar_weights(sigma)
    rows = [{"rate_hz": math.inf, "Kv": continuous.Kv, "Kw": continuous.Kw,
             "cost": continuous.cost, "continuous_gains_cost": continuous.cost,
             "iterations": continuous.result.iterations,
             "seconds": continuous.result.solve_seconds}]
    for rate in rates_hz:
        loop = sampled_loop(continuous.model, Q, R, rate, delay_samples=delay_samples)
        continuous_gains_cost, _ = discrete_cost(loop, _embed(continuous.result.K))
        result = ilmi_discrete(loop, continuous.result.K)
        rows.append({"rate_hz": float(rate), "Kv": result.Kv, "Kw": result.Kw,
                     "cost": result.cost, "continuous_gains_cost": continuous_gains_cost,
                     "iterations": result.iterations, "seconds": result.solve_seconds})
    for row in rows[1:]:
        row["Kv_change"] = row["Kv"] / continuous.Kv - 1.0
        row["Kw_change"] = row["Kw"] / continuous.Kw - 1.0
        row["cost_change"] = row["cost"] / continuous.cost - 1.0
    return rows


def _embed(K: np.ndarray) -> np.ndarray:
    return np.asarray(K, dtype=float)
