"""Independent checks of an output-feedback design: Lyapunov cost and direct minimisation.

The direct method minimises J(K) = trace(P(K)) (equation (1) of `synthesis.lyapunov`) over
the free entries of K with scipy's BFGS and the exact gradient (2), started from a given
gain. It shares no code with the LMI iteration except the Lyapunov cost itself, which is a
plain scipy solve.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.optimize

from synthesis.lyapunov import SynthesisError, cost_and_gradient, lyapunov_cost


def direct_minimize(A, B, C, Q, R, K_start: np.ndarray, mask: np.ndarray, *,
                    gtol: float = 1e-10, max_iterations: int = 2000,
                    ) -> tuple[np.ndarray, float, float]:
    """Local minimum of J over the free gains from K_start: (K, cost, seconds).

    The free gains are scaled by |K_start| (1 where zero) so BFGS sees O(1) variables.
    An unstable trial point costs +inf, which the line search steps back from.
    """
    started = time.perf_counter()
    K_start = np.asarray(K_start, dtype=float)
    scale = np.where(np.abs(K_start[mask]) > 0, np.abs(K_start[mask]), 1.0)

    def unpack(x: np.ndarray) -> np.ndarray:
        K = np.zeros_like(K_start)
        K[mask] = x * scale
        return K

    def objective(x: np.ndarray):
        cost, gradient = cost_and_gradient(A, B, C, Q, R, unpack(x))
        if gradient is None:
            return np.inf, np.zeros_like(x)
        return cost, gradient[mask] * scale

    x0 = K_start[mask] / scale
    with np.errstate(invalid="ignore", over="ignore"):
        solution = scipy.optimize.minimize(
            objective, x0, jac=True, method="BFGS",
            options={"gtol": gtol, "maxiter": max_iterations})
    K = unpack(solution.x)
    cost, _ = lyapunov_cost(A, B, C, Q, R, K)
    start_cost, _ = lyapunov_cost(A, B, C, Q, R, K_start)
    if not cost <= start_cost:
        K, cost = K_start.copy(), start_cost
    return K, cost, time.perf_counter() - started


def verify_optimal(result, A, B, C, Q, R, *, rtol: float = 1e-4) -> None:
    """Re-check a design; fill result.direct_cost / direct_K; raise if it is not optimal.

    Checks: the returned cost equals trace(P) of an independent Lyapunov solve (1e-9
    relative), and a direct local minimisation started from the returned K finds no cost
    lower by more than rtol relative (default 0.01 %).
    """
    cost, P = lyapunov_cost(A, B, C, Q, R, result.K)
    if P is None:
        raise SynthesisError("independent check: the returned gain does not stabilise the plant")
    if abs(cost - result.cost) > 1e-9 * abs(cost):
        raise SynthesisError(
            f"independent check: Lyapunov cost {cost!r} differs from the reported {result.cost!r}")
    K_direct, direct_cost, _ = direct_minimize(A, B, C, Q, R, result.K, result.structure)
    result.direct_cost = direct_cost
    result.direct_K = K_direct
    if direct_cost < (1.0 - rtol) * result.cost:
        from synthesis.ilmi import NotOptimalError

        raise NotOptimalError(
            f"the LMI answer is not optimal: cost {result.cost:.10g} with K = "
            f"{result.K[result.structure]}, but a direct local minimisation from it reaches "
            f"{direct_cost:.10g} with K = {K_direct[result.structure]} "
            f"({(result.cost - direct_cost) / result.cost:.3%} lower, tolerance {rtol:.3%})")
