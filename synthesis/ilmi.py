r"""Static output-feedback LQR by iterative LMIs (ILMI), with cvxpy and Clarabel.

Problem (SPEC section 5). For dX = A X + B U, Y = C X and U = -K Y with K restricted to a
pattern of free entries (diagonal by default), minimise

    J(K) = E integral_0^inf (X'QX + U'RU) dt  with E[x0 x0'] = I,  i.e. J = trace(P),
    (A - BKC)'P + P(A - BKC) + Q + C'K'RKC = 0.

The LMIs. Completing the square with G = K C - R^-1 B'P turns the Lyapunov inequality
(A - BKC)'P + P(A - BKC) + Q + C'K'RKC <= 0 into

    A'P + PA + Q - P B R^-1 B' P + G' R G <= 0.

The only non-convex term, -P B R^-1 B' P, is bounded above, for any symmetric Xi, by its
tangent at Xi (because (P - Xi) B R^-1 B' (P - Xi) >= 0):

    H(P; Xi) = -(Xi B) R^-1 (B'P) - (P B) R^-1 (B' Xi) + (Xi B) R^-1 (B' Xi),

so, by a Schur complement, every (K, P) with P > 0 and

    M(P, K; Xi) = [[A'P + PA + Q + H(P; Xi),  G'    ],
                   [G,                        -R^-1 ]]  <= 0                           (LMI)

gives a stabilising K with J(K) <= trace(P). Each iteration minimises trace(P) subject to
(LMI) and P >= 0 for the current Xi, then moves Xi. This is the iterative LMI scheme of

    Y.-Y. Cao, J. Lam and Y.-X. Sun, "Static output feedback stabilization: an ILMI
    approach", Automatica 34(12):1641-1645, 1998,

extended to the LQ cost as in the MATLAB `oflqr` library (iterative LMIs with YALMIP) that
the published SAM design used.

Numerics (the problem is badly scaled: entries of B ~ 1e-3, R^-1 up to ~1e6):

- Scaling. The LMI is solved after the congruence diag(I, R^1/2): with B_s = B R^-1/2,
      [[A'P + PA + Q - Xi B_s B_s'P - P B_s B_s' Xi + Xi B_s B_s' Xi,  (R^1/2 G)'],
       [R^1/2 G = R^1/2 K C - B_s'P,                                   -I        ]] <= 0,
  and the free gains are scaled by sqrt(R_ii) of their input, so every number the solver
  sees is O(1) for the SAM. The congruence changes neither the feasible set nor the optimum.
- Start. Xi_0 is the Lyapunov P of a stabilising gain of the required structure: the
  least-squares projection of the full-state Riccati gain onto the structure, scaled down
  until it stabilises. Only if no scaled projection stabilises does an alpha-shift phase
  (Cao, Lam and Sun's stabilisation ILMI: minimise alpha with A - BKC - alpha/2 I stable,
  by bisection) run first.
- Steps on the true cost. trace(P) of the SDP is only an upper bound. After each SDP the
  gain is judged by its true cost J(K) (a Lyapunov solve); the step from the current gain to
  the SDP's gain is extrapolated (t = 2, 4, ...) while J keeps falling, and Xi is the true
  Lyapunov P of the accepted gain. Then (K_k, P(K_k)) is feasible for the next SDP, so J
  decreases monotonically.
- Stopping. Convergence is linear and slows down sharply at small sigma. The iteration stops
  when the remaining decrease, estimated from the observed contraction ratio
  r = dJ_k / dJ_{k-1} as dJ_k r / (1 - r), is below `rtol` relative, and the scaled gradient
  of J over the free gains (K_ij dJ/dK_ij / J) is below `gtol`.
- DPP. The SDP is built once per (n, m, p, structure) with cvxpy Parameters for A, Q, B_s
  and the Xi-dependent terms, so that re-solves (iterations, sigma sweeps, gain schedules)
  reuse the compiled problem.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.linalg

from drake_systems.validation import ConfigError
from synthesis.lyapunov import (
    STABILITY_MARGIN,
    SynthesisError,
    check_problem,
    closed_loop_matrix,
    cost_and_gradient,
    lyapunov_cost,
    spectral_abscissa,
    structure_mask,
)

SOLVER = "CLARABEL"


class SolverFailure(SynthesisError):
    """The SDP solver did not report an optimal solution."""


class NotConvergedError(SynthesisError):
    """The LMI iteration did not reach its stopping rule within the iteration limit."""


class NotOptimalError(SynthesisError):
    """The independent direct minimisation found a clearly lower cost than the LMI answer."""


@dataclass
class OutputFeedbackResult:
    """A static output-feedback LQ design U = -K Y and its certificate.

    K: (m, p) gain [input units per output unit; for the SAM, Kv N/(m/s), Kw N m/(rad/s)].
    P: closed-loop Lyapunov matrix of equation (1) of `synthesis.lyapunov` (scipy solve).
    cost: J(K) = trace(P) [cost units], the true cost, not the SDP bound.
    sdp_bound: trace(P) of the last SDP (>= cost up to the solver tolerance).
    """

    K: np.ndarray
    P: np.ndarray
    cost: float
    sdp_bound: float
    iterations: int
    solve_seconds: float  # [s] wall time of the whole synthesis
    solver: str
    solver_status: str
    closed_loop_poles: np.ndarray  # [1/s] eigenvalues of A - BKC
    structure: np.ndarray  # boolean mask of the free entries of K
    start: str  # how the initial stabilising gain was found
    cost_history: list[float] = field(default_factory=list)
    scaled_gradient: float = float("nan")  # max |K_ij dJ/dK_ij| / J over free entries
    direct_cost: float | None = None  # cost of the independent direct minimisation
    direct_K: np.ndarray | None = None

    @property
    def Kv(self) -> float:
        """K[0, 0]: for the SAM the gain on the estimated velocity [N s/m]."""
        return float(self.K[0, 0])

    @property
    def Kw(self) -> float:
        """K[1, 1]: for the SAM the gain on the platform rate [N m s/rad]."""
        return float(self.K[1, 1])

    @property
    def damping_ratios(self) -> np.ndarray:
        """Damping ratio -Re/|lambda| of each closed-loop pole (1 for a real pole)."""
        poles = self.closed_loop_poles
        magnitude = np.abs(poles)
        return np.where(magnitude > 0, -poles.real / np.where(magnitude > 0, magnitude, 1), 1.0)


def _sqrtm_psd(matrix: np.ndarray, power: float) -> np.ndarray:
    values, vectors = np.linalg.eigh(0.5 * (matrix + matrix.T))
    return (vectors * values**power) @ vectors.T


class _CostSdp:
    """The scaled SDP of one ILMI step, compiled once for a problem size and structure."""

    def __init__(self, n: int, m: int, p: int, mask: np.ndarray):
        self.n, self.m, self.p = n, m, p
        self.free = [tuple(index) for index in np.argwhere(mask)]
        self.A = cp.Parameter((n, n), name="A")
        self.Q = cp.Parameter((n, n), name="Q")
        self.BsT = cp.Parameter((m, n), name="Bs_T")  # R^-1/2 B'
        self.W = cp.Parameter((n, n), name="Xi_Bs_BsT")  # Xi B_s B_s'
        self.V = cp.Parameter((n, n), name="Xi_Bs_BsT_Xi")  # Xi B_s B_s' Xi
        self.gain_columns = [cp.Parameter((m, n), name=f"G_{i}") for i in range(len(self.free))]
        self.P = cp.Variable((n, n), symmetric=True, name="P")
        self.z = cp.Variable(len(self.free), name="scaled_gains")
        P, A = self.P, self.A
        top = A.T @ P + P @ A + self.Q - self.W @ P - P @ self.W.T + self.V
        scaled_G = -self.BsT @ P
        for i, column in enumerate(self.gain_columns):
            scaled_G = scaled_G + self.z[i] * column
        M = cp.bmat([[top, scaled_G.T], [scaled_G, -np.eye(m)]])
        self.problem = cp.Problem(
            cp.Minimize(cp.trace(P)), [0.5 * (M + M.T) << 0, P >> 0])
        assert self.problem.is_dpp()

    def load(self, A, B, C, Q, R, mask):
        R_half = _sqrtm_psd(R, 0.5)
        R_minus_half = _sqrtm_psd(R, -0.5)
        self.Bs = B @ R_minus_half
        self.A.value = A
        self.Q.value = Q
        self.BsT.value = self.Bs.T
        # K = sum_i z_i scale_i E_i: the scaled gain z_i = sqrt(R_jj) K_jk is O(1).
        self.scales = np.array([1.0 / np.sqrt(R[j, j]) for j, _ in self.free])
        for (j, k), scale, parameter in zip(self.free, self.scales, self.gain_columns,
                                            strict=True):
            E = np.zeros((self.m, self.p))
            E[j, k] = scale
            parameter.value = R_half @ E @ C

    def gain(self, z: np.ndarray) -> np.ndarray:
        K = np.zeros((self.m, self.p))
        for (j, k), scale, value in zip(self.free, self.scales, z, strict=True):
            K[j, k] = scale * value
        return K

    def solve(self, Xi: np.ndarray, iteration: int) -> tuple[np.ndarray, float, str]:
        BsBsT = self.Bs @ self.Bs.T
        self.W.value = Xi @ BsBsT
        self.V.value = 0.5 * ((Xi @ BsBsT @ Xi) + (Xi @ BsBsT @ Xi).T)
        try:
            self.problem.solve(solver=SOLVER)
        except cp.error.SolverError as error:
            raise SolverFailure(f"ILMI iteration {iteration}: {SOLVER} failed: {error}") from error
        status = self.problem.status
        if status != cp.OPTIMAL:
            raise SolverFailure(
                f"ILMI iteration {iteration}: {SOLVER} returned status {status!r}, not "
                "'optimal'; the LMI step cannot be trusted")
        return self.gain(self.z.value), float(self.problem.value), status


_SDP_CACHE: dict[tuple, _CostSdp] = {}


def _cost_sdp(n: int, m: int, p: int, mask: np.ndarray) -> _CostSdp:
    key = (n, m, p, mask.tobytes())
    if key not in _SDP_CACHE:
        _SDP_CACHE[key] = _CostSdp(n, m, p, mask)
    return _SDP_CACHE[key]


def project_gain(K_full: np.ndarray, C: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Structured K minimising ||K C - K_full||_F (least squares over the free entries)."""
    m, p = mask.shape
    K = np.zeros((m, p))
    for j in range(m):
        columns = np.flatnonzero(mask[j])
        if columns.size == 0:
            continue
        solution, *_ = np.linalg.lstsq(C[columns].T, K_full[j], rcond=None)
        K[j, columns] = solution
    return K


def _riccati_gain(A, B, Q, R) -> np.ndarray | None:
    try:
        X = scipy.linalg.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError):
        return None
    return np.linalg.solve(R, B.T @ X)


def stabilising_start(A, B, C, Q, R, mask) -> tuple[np.ndarray, str]:
    """A stabilising gain of the given structure, and how it was found.

    First the projection of the full-state Riccati gain onto the structure, scaled by
    2^-k (k = 0..16) and by -1, keeping the stabilising candidate of lowest cost; if A is
    Hurwitz, K = 0 is a candidate too. If none stabilises, the alpha-shift phase.
    """
    candidates = []
    if spectral_abscissa(A) < -STABILITY_MARGIN:
        candidates.append((np.zeros(mask.shape), "zero gain (A is Hurwitz)"))
    K_full = _riccati_gain(A, B, Q + 1e-9 * np.eye(A.shape[0]) * max(np.trace(Q), 1.0), R)
    if K_full is not None:
        K_projected = project_gain(K_full, C, mask)
        for k in range(17):
            for sign in (1.0, -1.0):
                candidates.append((sign * 2.0**-k * K_projected,
                                   f"projected Riccati gain x {sign * 2.0**-k:g}"))
    best = None
    for K, how in candidates:
        cost, _ = lyapunov_cost(A, B, C, Q, R, K)
        if np.isfinite(cost) and (best is None or cost < best[0]):
            best = (cost, K, how)
    if best is not None:
        return best[1], best[2]
    return alpha_shift_start(A, B, C, mask), "alpha-shift phase"


def alpha_shift_start(A, B, C, mask, *, max_iterations: int = 50) -> np.ndarray:
    r"""Stabilising structured gain by Cao, Lam and Sun's stabilisation ILMI.

    For fixed Xi and alpha, with B scaled to unit norm, find P >= I and K such that

        [[A'P + PA - Xi B B'P - P B B' Xi + Xi B B' Xi - alpha P,  (B'P - K C)'],
         [B'P - K C,                                               -I         ]] <= 0,

    which implies (A - BKC - alpha/2 I) is stable. alpha is minimised by bisection, Xi
    is set to the resulting P, and the loop ends when A - BKC itself is stable.
    """
    n, m = B.shape
    p = C.shape[0]
    b_scale = np.linalg.norm(B)
    Bn = B / b_scale
    free = [tuple(index) for index in np.argwhere(mask)]
    alpha = cp.Parameter(name="alpha")
    A_p = cp.Parameter((n, n))
    W = cp.Parameter((n, n))
    V = cp.Parameter((n, n))
    P = cp.Variable((n, n), symmetric=True)
    z = cp.Variable(len(free))
    KC = 0
    for i, (j, k) in enumerate(free):
        E = np.zeros((m, p))
        E[j, k] = 1.0
        KC = KC + z[i] * (E @ C)
    top = A_p.T @ P + P @ A_p - W @ P - P @ W.T + V - alpha * P
    G = Bn.T @ P - KC
    M = cp.bmat([[top, G.T], [G, -np.eye(m)]])
    problem = cp.Problem(cp.Minimize(0), [0.5 * (M + M.T) << 0, P >> np.eye(n),
                                         P << 1e6 * np.eye(n)])
    A_p.value = A
    # Start from the Riccati solution of the fully actuated problem (Cao, Lam and Sun's choice).
    Xi = scipy.linalg.solve_continuous_are(A, Bn, np.eye(n), np.eye(m))
    for _ in range(max_iterations):
        W.value = Xi @ Bn @ Bn.T
        V.value = 0.5 * (Xi @ Bn @ Bn.T @ Xi + (Xi @ Bn @ Bn.T @ Xi).T)
        # K = 0 is feasible for alpha above 2 x the open-loop abscissa (up to the P bounds).
        high = 2.0 * max(spectral_abscissa(A), 0.0) + 1.0
        low = -2.0 * max(np.linalg.norm(A), 1.0)
        best = None
        for _ in range(40):
            alpha.value = 0.5 * (low + high)
            try:
                with warnings.catch_warnings():
                    # Bisection probes infeasible alphas on purpose; inaccuracy there is moot.
                    warnings.simplefilter("ignore", UserWarning)
                    problem.solve(solver=SOLVER)
            except cp.error.SolverError:
                feasible = False  # Clarabel gives up on nearly infeasible instances
            else:
                feasible = problem.status == cp.OPTIMAL
            if feasible:
                high = alpha.value
                best = (P.value.copy(), z.value.copy())
            else:
                low = alpha.value
            if high - low < 1e-6 * max(abs(high), 1.0):
                break
        if best is None:
            raise SolverFailure("alpha-shift phase: no feasible alpha; cannot stabilise")
        P_value, z_value = best
        K = np.zeros((m, p))
        for value, (j, k) in zip(z_value, free, strict=True):
            K[j, k] = value / b_scale
        if spectral_abscissa(closed_loop_matrix(A, B, C, K)) < -STABILITY_MARGIN:
            return K
        Xi = P_value
    raise NotConvergedError(
        f"alpha-shift phase found no stabilising gain of the requested structure in "
        f"{max_iterations} iterations; the plant may not be stabilisable by static output "
        "feedback of this structure")


def _scaled_gradient(A, B, C, Q, R, K, mask) -> float:
    cost, gradient = cost_and_gradient(A, B, C, Q, R, K)
    if gradient is None:
        return float("inf")
    scale = np.where(np.abs(K) > 0, np.abs(K), 1.0)
    return float(np.max(np.abs(gradient[mask] * scale[mask])) / cost)


def ilmi_output_feedback(A, B, C, Q, R, structure="diagonal", *, K0: np.ndarray | None = None,
                         start: str = "auto",
                         rtol: float = 1e-8, gtol: float = 1e-4, max_iterations: int = 400,
                         check: bool = True, check_rtol: float = 1e-4,
                         ) -> OutputFeedbackResult:
    """Minimise trace(P) over structured static output feedback U = -K Y by ILMI.

    A (n, n), B (n, m), C (p, n), Q (n, n) symmetric PSD, R (m, m) symmetric PD.
    structure: 'diagonal' (SPEC's K = diag(Kv, Kw)), 'full', or an (m, p) boolean mask.
    K0: optional stabilising start gain of that structure.
    start: 'auto' (projected Riccati gain, alpha-shift phase as fallback) or 'alpha-shift'
        (force the fallback, e.g. to test it); ignored when K0 is given.
    rtol, gtol: stopping rule (see the module docstring).
    check: run the independent direct minimisation (synthesis.check) and raise
        NotOptimalError if it finds a cost more than check_rtol (0.01 %) below the LMI one.

    Raises ConfigError for bad input, SolverFailure unless Clarabel reports 'optimal' at
    every step, NotConvergedError when the stopping rule is not met within max_iterations,
    and SynthesisError when the certificate does not hold (closed loop not stable, P not
    positive semidefinite, the SDP bound below the Lyapunov cost).
    """
    started = time.perf_counter()
    A, B, C, Q, R = check_problem(A, B, C, Q, R)
    n, m = B.shape
    p = C.shape[0]
    mask = structure_mask(structure, m, p)
    if start not in ("auto", "alpha-shift"):
        raise ConfigError(f"start = {start!r} is not allowed: it must be 'auto' or 'alpha-shift'")
    if K0 is None and start == "alpha-shift":
        K = alpha_shift_start(A, B, C, mask)
    elif K0 is None:
        K, start = stabilising_start(A, B, C, Q, R, mask)
    else:
        K = np.asarray(K0, dtype=float)
        if K.shape != (m, p):
            raise SynthesisError(f"K0 has shape {K.shape}, expected ({m}, {p})")
        if np.any(K[~mask] != 0):
            raise SynthesisError("K0 has non-zero entries outside the requested structure")
        start = "given K0"
    cost, P = lyapunov_cost(A, B, C, Q, R, K)
    if P is None:
        raise SynthesisError(f"the start gain does not stabilise the plant ({start})")
    sdp = _cost_sdp(n, m, p, mask)
    sdp.load(A, B, C, Q, R, mask)
    history = [cost]
    sdp_bound = float("nan")
    status = "not run"
    ratio = 0.0
    previous_decrease = None
    converged = False
    iteration = 0
    for iteration in range(1, max_iterations + 1):
        K_sdp, sdp_bound, status = sdp.solve(P, iteration)
        direction = K_sdp - K
        best_cost, best_K, best_P = cost, K, P
        step = 1.0
        while step <= 1024.0:
            trial_K = K + step * direction
            trial_cost, trial_P = lyapunov_cost(A, B, C, Q, R, trial_K)
            if not trial_cost < best_cost:
                break
            best_cost, best_K, best_P = trial_cost, trial_K, trial_P
            step *= 2.0
        decrease = (cost - best_cost) / best_cost
        K, P, cost = best_K, best_P, best_cost
        history.append(cost)
        if previous_decrease is not None and previous_decrease > 0:
            ratio = min(max(decrease / previous_decrease, 0.0), 0.999)
        previous_decrease = decrease
        remaining = decrease * ratio / (1.0 - ratio) if decrease > 0 else 0.0
        small_step = decrease <= rtol and remaining <= rtol
        if small_step and _scaled_gradient(A, B, C, Q, R, K, mask) <= gtol:
            converged = True
            break
        if decrease <= 1e-14 and _scaled_gradient(A, B, C, Q, R, K, mask) <= 10 * gtol:
            # No further progress possible at the solver's precision, and stationary.
            converged = True
            break
    scaled_gradient = _scaled_gradient(A, B, C, Q, R, K, mask)
    if not converged:
        raise NotConvergedError(
            f"ILMI did not converge in {max_iterations} iterations: cost {cost:.10g}, last "
            f"relative decrease {history[-2] / history[-1] - 1:.3g}, scaled gradient "
            f"{scaled_gradient:.3g} (rtol {rtol:g}, gtol {gtol:g})")
    poles = np.linalg.eigvals(closed_loop_matrix(A, B, C, K))
    if np.max(poles.real) >= -STABILITY_MARGIN:
        raise SynthesisError(f"closed loop not stable: poles {poles}")
    if np.min(np.linalg.eigvalsh(P)) < -1e-9 * np.max(np.abs(P)):
        raise SynthesisError("Lyapunov P of the result is not positive semidefinite")
    result = OutputFeedbackResult(
        K=K, P=P, cost=cost, sdp_bound=sdp_bound, iterations=iteration,
        solve_seconds=time.perf_counter() - started, solver=SOLVER, solver_status=status,
        closed_loop_poles=poles, structure=mask, start=start, cost_history=history,
        scaled_gradient=scaled_gradient)
    if check:
        from synthesis.check import verify_optimal

        verify_optimal(result, A, B, C, Q, R, rtol=check_rtol)
        result.solve_seconds = time.perf_counter() - started
    return result
