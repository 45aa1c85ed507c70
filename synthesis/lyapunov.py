"""Closed-loop LQ cost of a static output feedback, its gradient, and input checks.

For dX = A X + B U, Y = C X, U = -K Y and the cost J = E integral(X'QX + U'RU) dt with
E[x0 x0'] = I, the closed loop A_K = A - B K C gives

    A_K' P + P A_K + Q + C'K'RKC = 0,          J(K) = trace(P)                       (1)
    A_K L + L A_K' + I = 0,                    dJ/dK = 2 (R K C - B'P) L C'          (2)

(Levine and Athans 1970, "On the determination of the optimal constant output feedback
gains for linear multivariable systems", IEEE TAC 15(1)). Everything here is plain
numpy/scipy: it is the independent judge of what the LMI iteration returns.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from drake_systems.validation import ConfigError


class SynthesisError(RuntimeError):
    """A gain synthesis that did not give a trustworthy answer."""


STABILITY_MARGIN = 1e-9  # [1/s] a closed-loop pole with real part above -margin is unstable


def spectral_abscissa(matrix: np.ndarray) -> float:
    """Largest real part of the eigenvalues [1/s]."""
    return float(np.max(np.linalg.eigvals(matrix).real))


def closed_loop_matrix(A: np.ndarray, B: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    """A - B K C: the closed loop of U = -K Y."""
    return A - B @ K @ C


def lyapunov_cost(A: np.ndarray, B: np.ndarray, C: np.ndarray, Q: np.ndarray, R: np.ndarray,
                  K: np.ndarray) -> tuple[float, np.ndarray]:
    """(trace(P), P) of equation (1); (inf, None) when A - BKC is not Hurwitz."""
    A_K = closed_loop_matrix(A, B, C, K)
    if spectral_abscissa(A_K) >= -STABILITY_MARGIN:
        return float("inf"), None
    KC = K @ C
    P = scipy.linalg.solve_continuous_lyapunov(A_K.T, -(Q + KC.T @ R @ KC))
    P = 0.5 * (P + P.T)
    return float(np.trace(P)), P


def cost_and_gradient(A: np.ndarray, B: np.ndarray, C: np.ndarray, Q: np.ndarray, R: np.ndarray,
                      K: np.ndarray) -> tuple[float, np.ndarray | None]:
    """J(K) of (1) and the full gradient dJ/dK of (2); (inf, None) if unstable."""
    cost, P = lyapunov_cost(A, B, C, Q, R, K)
    if P is None:
        return cost, None
    A_K = closed_loop_matrix(A, B, C, K)
    L = scipy.linalg.solve_continuous_lyapunov(A_K, -np.eye(A.shape[0]))
    gradient = 2.0 * (R @ K @ C - B.T @ P) @ L @ C.T
    return cost, gradient


def structure_mask(structure, m: int, p: int) -> np.ndarray:
    """Boolean (m, p) mask of the free entries of K from 'diagonal', 'full' or a mask."""
    if isinstance(structure, str):
        if structure == "diagonal":
            mask = np.zeros((m, p), dtype=bool)
            for i in range(min(m, p)):
                mask[i, i] = True
            return mask
        if structure == "full":
            return np.ones((m, p), dtype=bool)
        raise ConfigError(
            f"structure = {structure!r} is not allowed: it must be 'diagonal', 'full' or a "
            f"boolean mask of shape ({m}, {p})")
    mask = np.asarray(structure)
    if mask.shape != (m, p):
        raise ConfigError(
            f"structure mask has shape {mask.shape}, expected (m, p) = ({m}, {p})")
    mask = mask.astype(bool)
    if not mask.any():
        raise ConfigError("structure mask has no free entry: there is nothing to design")
    return mask


def _check_matrix(name: str, value, shape: tuple[int, int]) -> np.ndarray:
    matrix = np.asarray(value, dtype=float)
    if matrix.ndim != 2 or matrix.shape != shape:
        raise ConfigError(f"{name} has shape {matrix.shape}, expected {shape}")
    if not np.all(np.isfinite(matrix)):
        raise ConfigError(f"{name} has non-finite entries")
    return matrix


def _uncontrollable_modes(A: np.ndarray, B: np.ndarray, threshold: float) -> list[complex]:
    """Eigenvalues lambda with Re >= threshold where [A - lambda I, B] loses rank (PBH)."""
    n = A.shape[0]
    scale = max(np.linalg.norm(A), 1.0)
    # B is scaled to unit norm so that rank decisions do not depend on its units.
    B_unit = B / max(np.linalg.norm(B), np.finfo(float).tiny)
    bad = []
    for eigenvalue in np.linalg.eigvals(A):
        if eigenvalue.real < threshold:
            continue
        pencil = np.hstack([A - eigenvalue * np.eye(n), B_unit * scale])
        singular_values = np.linalg.svd(pencil, compute_uv=False)
        if singular_values[-1] < 1e-9 * scale:
            bad.append(complex(eigenvalue))
    return bad


def check_problem(A, B, C, Q, R) -> tuple[np.ndarray, ...]:
    """Validate an output-feedback LQ problem; return float copies of (A, B, C, Q, R).

    Raises ConfigError naming the defect: shapes, non-finite entries, Q not symmetric
    positive semidefinite, R not symmetric positive definite, (A, B) not stabilisable or
    (C, A) not detectable (an unstable or marginal mode that no static output feedback can
    move), each with the offending value.
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ConfigError(f"A has shape {A.shape}, expected a non-empty square (n, n) matrix")
    n = A.shape[0]
    A = _check_matrix("A", A, (n, n))
    B = np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != n or B.shape[1] == 0:
        raise ConfigError(f"B has shape {B.shape}, expected (n, m) = ({n}, m) with m >= 1")
    m = B.shape[1]
    B = _check_matrix("B", B, (n, m))
    C = np.asarray(C, dtype=float)
    if C.ndim != 2 or C.shape[1] != n or C.shape[0] == 0:
        raise ConfigError(f"C has shape {C.shape}, expected (p, n) = (p, {n}) with p >= 1")
    C = _check_matrix("C", C, C.shape)
    Q = _check_matrix("Q", Q, (n, n))
    R = _check_matrix("R", R, (m, m))
    for name, matrix in (("Q", Q), ("R", R)):
        asymmetry = np.max(np.abs(matrix - matrix.T))
        if asymmetry > 1e-12 * max(np.max(np.abs(matrix)), 1.0):
            raise ConfigError(f"{name} is not symmetric (max |{name} - {name}'| = {asymmetry:g})")
    q_min = float(np.min(np.linalg.eigvalsh(Q)))
    if q_min < -1e-12 * max(np.max(np.abs(Q)), 1.0):
        raise ConfigError(
            f"Q is not positive semidefinite: smallest eigenvalue {q_min:g}, must be >= 0")
    r_min = float(np.min(np.linalg.eigvalsh(R)))
    if r_min <= 0.0:
        raise ConfigError(f"R is not positive definite: smallest eigenvalue {r_min:g}, must be > 0")
    bad = _uncontrollable_modes(A, B, threshold=-STABILITY_MARGIN)
    if bad:
        raise ConfigError(
            f"(A, B) is not stabilisable: the mode(s) {bad} (Re >= 0) are uncontrollable, so no "
            "feedback can make the closed loop stable")
    bad = _uncontrollable_modes(A.T, C.T, threshold=-STABILITY_MARGIN)
    if bad:
        raise ConfigError(
            f"(C, A) is not detectable: the mode(s) {bad} (Re >= 0) are unobservable, so no "
            "output feedback can make the closed loop stable")
    return A, B, C, Q, R
