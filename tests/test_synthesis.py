"""Output-feedback LQR by iterative LMIs: each test checks a mathematical fact of the design."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize

from diagrams.linearization import linearize_planar, spec_planar_matrices
from drake_systems.parameters import SamParameters, model_cutoff_hz, tau_from_cutoff
from drake_systems.validation import ConfigError
from synthesis.check import verify_optimal
from synthesis.ilmi import (
    NotConvergedError,
    NotOptimalError,
    _cost_sdp,
    ilmi_output_feedback,
)
from synthesis.lyapunov import cost_and_gradient, lyapunov_cost, structure_mask
from synthesis.planar import design_planar, planar_weights

Q_SPEC = np.diag([0.0, 10.0, 0.0, 1.0, 0.0])


def undamped_params() -> SamParameters:
    """SPEC section 5's design model: point masses, no joint damping."""
    return SamParameters(joint1_damping=0.0, joint2_damping=0.0)


@pytest.fixture(scope="module")
def spec_model():
    """Drake's linearisation of SPEC's planar problem, checked against the hand oracle."""
    params = undamped_params()
    model = linearize_planar(params)
    A, B, C = spec_planar_matrices(params.m1, params.m2, params.l1, params.l2, params.g,
                                   tau_from_cutoff(model_cutoff_hz(params)))
    np.testing.assert_allclose(model.A, A, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(model.B, B, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(model.C, C, rtol=1e-12, atol=1e-12)
    return model


def test_double_integrator_lqr_gain_is_one_sqrt3():
    """x'' = u, Q = I, R = 1, y = x: the LQR gain is K = [1, sqrt(3)] and J = trace(P) = 2 sqrt3."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    result = ilmi_output_feedback(A, B, np.eye(2), np.eye(2), np.eye(1), "full")
    np.testing.assert_allclose(result.K, [[1.0, math.sqrt(3.0)]], rtol=1e-6)
    assert result.cost == pytest.approx(2.0 * math.sqrt(3.0), rel=1e-8)


@pytest.mark.parametrize("sigma", [1e-6, 2e-5])
def test_full_state_feedback_equals_riccati_lqr(spec_model, sigma):
    """With C = I and a full K, output feedback is state feedback: K = R^-1 B'X of the CARE,
    the same gain as Drake's LinearQuadraticRegulator."""
    from pydrake.systems.controllers import LinearQuadraticRegulator

    Q, R = planar_weights(sigma)
    A, B = spec_model.A, spec_model.B
    X = scipy.linalg.solve_continuous_are(A, B, Q, R)
    K_scipy = np.linalg.solve(R, B.T @ X)
    K_drake, _ = LinearQuadraticRegulator(A, B, Q, R)
    np.testing.assert_allclose(K_drake, K_scipy, rtol=1e-6, atol=1e-9 * np.abs(K_scipy).max())
    result = ilmi_output_feedback(A, B, np.eye(5), Q, R, "full")
    relative = np.abs(result.K - K_scipy).max() / np.abs(K_scipy).max()
    assert relative < 1e-4
    assert result.cost == pytest.approx(np.trace(X), rel=1e-8)


def _grid_optimum(A, B, C, Q, R) -> tuple[float, np.ndarray]:
    """Best (Kv, Kw) of a dense log grid, refined by Nelder-Mead: an oracle without LMIs."""

    def cost(log_gains):
        value, _ = lyapunov_cost(A, B, C, Q, R, np.diag(np.exp(log_gains)))
        return value

    grid = np.linspace(np.log(1.0), np.log(1e4), 61)
    best = min(((cost(np.array([a, b])), a, b) for a in grid for b in grid),
               key=lambda entry: entry[0])
    refined = scipy.optimize.minimize(cost, np.array(best[1:]), method="Nelder-Mead",
                                      options={"xatol": 1e-10, "fatol": 1e-13, "maxiter": 4000})
    return float(refined.fun), np.exp(refined.x)


@pytest.mark.parametrize("sigma", [1e-6, 5e-6, 2e-5, 8e-5])
def test_spec_problem_matches_dense_grid_optimum(spec_model, sigma):
    """The ILMI gains of SPEC's planar problem cost no more than 1e-5 relative above the best
    a dense (Kv, Kw) grid with local refinement finds, and the closed loop is stable."""
    Q, R = planar_weights(sigma)
    A, B, C = spec_model.A, spec_model.B, spec_model.C
    result = ilmi_output_feedback(A, B, C, Q, R)
    grid_cost, grid_gains = _grid_optimum(A, B, C, Q, R)
    assert result.cost <= grid_cost * (1.0 + 1e-5)
    np.testing.assert_allclose([result.Kv, result.Kw], grid_gains, rtol=1e-2)
    assert np.max(result.closed_loop_poles.real) < 0.0
    assert result.Kv > 0 and result.Kw > 0


def test_cost_equals_integral_of_simulated_closed_loop(spec_model):
    """trace(P) = sum over unit initial states e_i of integral(X'QX + U'RU) dt of the
    linearised closed loop (simulated with scipy's RK45 at rtol 1e-10; tolerance 1e-6)."""
    sigma = 5e-6
    Q, R = planar_weights(sigma)
    A, B, C = spec_model.A, spec_model.B, spec_model.C
    result = ilmi_output_feedback(A, B, C, Q, R, check=False)
    K = result.K
    A_K = A - B @ K @ C

    def rhs(_t, z):
        x = z[:-1]
        u = -K @ C @ x
        return np.concatenate([A_K @ x, [x @ Q @ x + u @ R @ u]])

    slowest = -np.max(result.closed_loop_poles.real)
    horizon = 40.0 / slowest  # the state has decayed by e^-40
    total = 0.0
    for i in range(5):
        z0 = np.zeros(6)
        z0[i] = 1.0
        solution = scipy.integrate.solve_ivp(rhs, (0.0, horizon), z0, rtol=1e-10, atol=1e-12)
        total += solution.y[-1, -1]
    assert total == pytest.approx(result.cost, rel=1e-6)


def test_gradient_matches_finite_differences(spec_model):
    """dJ/dK = 2 (R K C - B'P) L C' against central differences of J."""
    Q, R = planar_weights(2e-5)
    A, B, C = spec_model.A, spec_model.B, spec_model.C
    K = np.array([[30.0, 5.0], [-3.0, 40.0]])
    _, gradient = cost_and_gradient(A, B, C, Q, R, K)
    for i in range(2):
        for j in range(2):
            step = 1e-4 * max(abs(K[i, j]), 1.0)
            E = np.zeros((2, 2))
            E[i, j] = step
            numeric = (lyapunov_cost(A, B, C, Q, R, K + E)[0]
                       - lyapunov_cost(A, B, C, Q, R, K - E)[0]) / (2 * step)
            assert gradient[i, j] == pytest.approx(numeric, rel=1e-5, abs=1e-9)


def test_more_free_gains_never_cost_more(spec_model):
    """cost(full-state LQR) <= cost(full 2x2 output K) <= cost(diagonal K): each set of gains
    contains the next."""
    Q, R = planar_weights(5e-6)
    A, B, C = spec_model.A, spec_model.B, spec_model.C
    diagonal = ilmi_output_feedback(A, B, C, Q, R, "diagonal")
    full = ilmi_output_feedback(A, B, C, Q, R, "full")
    riccati = np.trace(scipy.linalg.solve_continuous_are(A, B, Q, R))
    assert riccati <= full.cost * (1 + 1e-9)
    assert full.cost <= diagonal.cost * (1 + 1e-9)


def test_alpha_shift_start_reaches_the_same_optimum(spec_model):
    """The fallback start (Cao, Lam and Sun's alpha-shift phase) converges to the same gains."""
    Q, R = planar_weights(2e-5)
    A, B, C = spec_model.A, spec_model.B, spec_model.C
    default = ilmi_output_feedback(A, B, C, Q, R, check=False)
    shifted = ilmi_output_feedback(A, B, C, Q, R, start="alpha-shift", check=False)
    assert shifted.start == "alpha-shift"
    assert shifted.cost == pytest.approx(default.cost, rel=1e-7)


def test_unstable_plant_is_stabilised():
    """A static-output-feedback-stabilisable unstable plant (det(A - BkC) > 0 needs k > 2)."""
    A = np.array([[1.0, 1.0], [0.0, -2.0]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])
    result = ilmi_output_feedback(A, B, C, np.eye(2), np.eye(1), "full")
    assert result.K[0, 0] > 2.0
    assert np.max(result.closed_loop_poles.real) < 0.0


def test_direct_check_rejects_a_suboptimal_answer(spec_model):
    """verify_optimal raises NotOptimalError for a gain 20 % off the optimum."""
    Q, R = planar_weights(2e-5)
    A, B, C = spec_model.A, spec_model.B, spec_model.C
    result = ilmi_output_feedback(A, B, C, Q, R, check=False)
    result.K = result.K * 1.2
    result.cost, result.P = lyapunov_cost(A, B, C, Q, R, result.K)
    with pytest.raises(NotOptimalError, match="not optimal"):
        verify_optimal(result, A, B, C, Q, R)


def test_iteration_limit_raises_not_converged(spec_model):
    Q, R = planar_weights(1e-6)
    with pytest.raises(NotConvergedError, match="did not converge in 2 iterations"):
        ilmi_output_feedback(spec_model.A, spec_model.B, spec_model.C, Q, R, max_iterations=2,
                             check=False)


def test_sdp_is_dpp_and_compiled_once(spec_model):
    """Re-solves reuse one parametrised cvxpy problem (no recompilation)."""
    mask = structure_mask("diagonal", 2, 2)
    first = _cost_sdp(5, 2, 2, mask)
    assert first.problem.is_dpp()
    assert _cost_sdp(5, 2, 2, mask.copy()) is first


@pytest.mark.parametrize("sigma", [0.0, -1e-6, float("nan")])
def test_bad_sigma_is_rejected(sigma):
    with pytest.raises(ConfigError, match="sigma"):
        planar_weights(sigma)


def _good_problem(spec_model):
    Q, R = planar_weights(5e-6)
    return dict(A=spec_model.A, B=spec_model.B, C=spec_model.C, Q=Q, R=R)


@pytest.mark.parametrize("change, message", [
    (lambda p: p.update(Q=p["Q"] + np.triu(np.ones((5, 5)), 1)), "Q is not symmetric"),
    (lambda p: p.update(Q=np.diag([0.0, 10.0, -1.0, 1.0, 0.0])), "Q is not positive semidef"),
    (lambda p: p.update(R=np.diag([1e-6, 0.0])), "R is not positive definite"),
    (lambda p: p.update(R=np.array([[1.0, 2.0], [2.0, 1.0]])), "R is not positive definite"),
    (lambda p: p.update(R=np.array([[1.0, 0.5], [0.0, 1.0]])), "R is not symmetric"),
    (lambda p: p.update(B=p["B"][:4]), "B has shape"),
    (lambda p: p.update(C=p["C"][:, :4]), "C has shape"),
    (lambda p: p.update(A=p["A"][:, :4]), "A has shape"),
    (lambda p: p.update(Q=np.eye(4)), "Q has shape"),
    (lambda p: p.update(A=np.where(np.isfinite(p["A"]), p["A"], 0) * np.nan), "non-finite"),
])
def test_bad_problem_data_raise_clear_errors(spec_model, change, message):
    problem = _good_problem(spec_model)
    change(problem)
    with pytest.raises(ConfigError, match=message):
        ilmi_output_feedback(**problem)


def test_uncontrollable_pair_is_rejected():
    """A marginal mode that the input cannot reach: no feedback can stabilise it."""
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    B = np.array([[0.0], [1.0], [0.0]])
    with pytest.raises(ConfigError, match="not stabilisable"):
        ilmi_output_feedback(A, B, np.eye(3), np.eye(3), np.eye(1), "full")


def test_unobservable_pair_is_rejected():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(ConfigError, match="not detectable"):
        ilmi_output_feedback(A, B, np.array([[0.0, 1.0]]), np.eye(2), np.eye(1))


def test_bad_structure_is_rejected(spec_model):
    problem = _good_problem(spec_model)
    with pytest.raises(ConfigError, match="structure"):
        ilmi_output_feedback(**problem, structure="lower")
    with pytest.raises(ConfigError, match="mask has shape"):
        ilmi_output_feedback(**problem, structure=np.ones((3, 2), dtype=bool))


def test_design_on_drake_linearisation_has_positive_damping_gains():
    """The nominal SAM (with joint damping) at sigma = 5e-6: gains positive, loop stable,
    the cost below the open loop's, and the direct check agrees within 0.01 %."""
    design = design_planar(5e-6)
    assert design.Kv > 0 and design.Kw > 0
    assert design.cutoff_hz == pytest.approx(model_cutoff_hz(SamParameters()))
    assert np.all(design.result.damping_ratios > 0.05)
    assert design.result.direct_cost >= design.cost * (1 - 1e-4)
    model = design.model
    Q, R = planar_weights(5e-6)
    open_loop, _ = lyapunov_cost(model.A, model.B, model.C, Q, R, np.zeros((2, 2)))
    assert design.cost < 0.01 * open_loop


def test_cli_json_and_gains_file_round_trip(tmp_path, capsys):
    from synthesis.cli import main
    from synthesis.results import load_gains

    output = tmp_path / "gains.json"
    assert main(["--sigma", "2e-5", "--l1", "8", "--json", "--output", str(output)]) == 0
    record = json.loads(capsys.readouterr().out)
    for key in ("Kv", "Kw", "cost", "iterations", "seconds", "solver", "cutoff_hz",
                "closed_loop_poles", "damping_ratios"):
        assert key in record
    params = SamParameters(l1=8.0)
    assert record["cutoff_hz"] == pytest.approx(model_cutoff_hz(params))
    gains = load_gains(output)
    assert gains["Kv"] == record["Kv"] and gains["Kw"] == record["Kw"]
    assert gains["l1"] == 8.0


def test_cli_reports_bad_input(capsys):
    from synthesis.cli import main

    assert main(["--sigma", "0"]) == 2
    assert "sigma = 0.0 is not allowed" in capsys.readouterr().err


def test_gains_file_errors_name_the_key(tmp_path):
    from synthesis.results import load_gains

    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"format": "sam-damping-gains", "version": 1, "Kv": 10.0,
                                "Kw": -1.0, "cutoff_hz": 0.5}))
    with pytest.raises(ConfigError, match="Kw = -1.0"):
        load_gains(path)
    path.write_text(json.dumps({"format": "sam-damping-gains", "version": 1, "Kv": 10.0,
                                "Kw": 1.0}))
    with pytest.raises(ConfigError, match="missing required key 'cutoff_hz'"):
        load_gains(path)


def test_sweep_cli_writes_csv_and_plot(tmp_path):
    from synthesis.cli import main

    csv_path, png_path = tmp_path / "sweep.csv", tmp_path / "sweep.png"
    assert main(["sweep", "--points", "3", "--csv", str(csv_path), "--plot", str(png_path)]) == 0
    lines = csv_path.read_text().splitlines()
    assert lines[0].startswith("sigma,Kv,Kw,cost")
    assert len(lines) == 4
    assert png_path.stat().st_size > 1000
    # More effort weight, less gain and more cost: Kv and cost are monotone in sigma.
    rows = [dict(zip(lines[0].split(","), line.split(","), strict=True)) for line in lines[1:]]
    kv = [float(r["Kv"]) for r in rows]
    cost = [float(r["cost"]) for r in rows]
    assert kv == sorted(kv, reverse=True) and cost == sorted(cost)
