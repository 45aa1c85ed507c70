"""Gain schedule over l1, sampled-data (discrete) design and robust design: their facts."""

from __future__ import annotations

import numpy as np
import pytest

from drake_systems.parameters import model_cutoff_hz
from synthesis.discrete import discrete_cost, ilmi_discrete, sampled_loop
from synthesis.lyapunov import lyapunov_cost
from synthesis.planar import design_planar, planar_weights, sam_parameters
from synthesis.schedule import (
    compare_fixed_and_scheduled,
    design_schedule,
    interpolate_gains,
    linear_settling_time,
)

SIGMA = 5e-6


@pytest.fixture(scope="module")
def nominal():
    return design_planar(SIGMA)


@pytest.fixture(scope="module")
def schedule():
    return design_schedule(SIGMA, [4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0])[0]


def test_schedule_grid_points_are_the_designs_and_use_the_model_cutoff(schedule):
    for l1, Kv, Kw, cutoff in zip(schedule.l1, schedule.Kv, schedule.Kw, schedule.cutoff_hz,
                                  strict=True):
        assert cutoff == pytest.approx(model_cutoff_hz(sam_parameters(l1=l1)))
        assert schedule.gains_at(l1) == pytest.approx((Kv, Kw, cutoff))


def test_interpolated_gains_are_near_optimal_between_grid_points(schedule):
    """At the midpoints of a 1 m grid the interpolated gains cost < 0.01 % more than a design
    made there (the optimum is flat, gains vary smoothly with l1)."""
    Q, R = planar_weights(SIGMA)
    for l1 in (4.5, 7.5, 9.5):
        design = design_planar(SIGMA, sam_parameters(l1=l1))
        Kv, Kw, _ = schedule.gains_at(l1)
        cost, _ = lyapunov_cost(design.model.A, design.model.B, design.model.C, Q, R,
                                np.diag([Kv, Kw]))
        assert design.cost <= cost <= design.cost * (1 + 1e-4)


def test_interpolation_holds_the_end_values():
    table = {"l1": [4.0, 10.0], "Kv": [60.0, 40.0], "Kw": [100.0, 50.0],
             "cutoff_hz": [0.5, 0.4]}
    assert interpolate_gains(table, 7.0) == pytest.approx((50.0, 75.0, 0.45))
    assert interpolate_gains(table, 3.0) == pytest.approx((60.0, 100.0, 0.5))
    assert interpolate_gains(table, 12.0) == pytest.approx((40.0, 50.0, 0.4))


def test_scheduled_gains_cost_no_more_than_fixed_gains(schedule, nominal):
    """At l1 = 4 m and 10 m each scheduled gain is the optimum there, so its cost is at most
    the cost of the gains designed at 6 m; at 6 m both coincide."""
    rows = compare_fixed_and_scheduled(schedule, (nominal.Kv, nominal.Kw), (4.0, 6.0, 10.0))
    for row in rows:
        assert row["scheduled_cost"] <= row["fixed_cost"] * (1 + 1e-7)
        assert np.isfinite(row["fixed_settling_s"]) and np.isfinite(row["scheduled_settling_s"])
    assert rows[1]["scheduled_cost"] == pytest.approx(rows[1]["fixed_cost"], rel=1e-6)
    assert rows[0]["scheduled_cost"] < rows[0]["fixed_cost"] * (1 - 1e-3)


def test_linear_settling_time_of_a_first_order_decay():
    """x' = -x from 1: |x| < 5 % after ln(20) s."""
    A = -np.eye(3)
    settling = linear_settling_time(A, np.array([1.0, 0.0, 0.0]), angle_indices=(0,),
                                    step=1e-3)
    assert settling == pytest.approx(np.log(20.0), abs=2e-3)


def _simulate_sampled_cost(model, Q, R, K, rate_hz, substeps=20, horizon=40.0):
    """Sum over unit initial states of the integral of X'QX + U'RU for the continuous plant
    with a ZOH input and the discrete filter, by RK4 between samples (independent of the
    Van Loan integral)."""
    A, B, C, tau = model.A, model.B, model.C, model.tau
    h = 1.0 / rate_hz
    a = np.exp(-h / tau)
    plant = [0, 1, 2, 3]
    A_p, B_p = A[np.ix_(plant, plant)], B[plant]
    dt = h / substeps
    total = 0.0
    for i in range(5):
        x = np.zeros(5)
        x[i] = 1.0
        cost = 0.0
        for _ in range(int(horizon * rate_hz)):
            u = -K @ C @ x
            xp = x[:4].copy()

            def f(state, u=u):
                derivative = np.empty(5)
                derivative[:4] = A_p @ state[:4] + B_p @ u
                derivative[4] = state[:4] @ Q[:4, :4] @ state[:4] + u @ R @ u
                return derivative

            state = np.concatenate([xp, [0.0]])
            for _ in range(substeps):
                k1 = f(state)
                k2 = f(state + 0.5 * dt * k1)
                k3 = f(state + 0.5 * dt * k2)
                k4 = f(state + dt * k3)
                state = state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            cost += state[4] + h * Q[4, 4] * x[4] ** 2
            x = np.concatenate([state[:4], [a * x[4] + (1 - a) * x[3]]])
        total += cost
    return total


def test_sampled_cost_equals_simulated_sampled_data_loop(nominal):
    """trace(P) of the sampled loop (Van Loan weights) = the integral of the continuous cost
    of the ZOH loop with the discrete filter, simulated at 50 Hz (tolerance 1e-6)."""
    Q, R = planar_weights(SIGMA)
    loop = sampled_loop(nominal.model, Q, R, 50.0)
    cost, _ = discrete_cost(loop, nominal.result.K)
    simulated = _simulate_sampled_cost(nominal.model, Q, R, nominal.result.K, 50.0)
    assert simulated == pytest.approx(cost, rel=1e-6)


def test_sampled_cost_tends_to_the_continuous_cost(nominal):
    Q, R = planar_weights(SIGMA)
    costs = [discrete_cost(sampled_loop(nominal.model, Q, R, rate), nominal.result.K)[0]
             for rate in (50.0, 400.0, 5000.0)]
    assert costs[0] > costs[1] > costs[2] > nominal.cost
    assert costs[2] == pytest.approx(nominal.cost, rel=2e-4)


@pytest.mark.parametrize("rate_hz, delay", [(400.0, 0), (50.0, 0), (50.0, 1)])
def test_discrete_design_is_optimal_on_the_sampled_loop(nominal, rate_hz, delay):
    """The discrete ILMI gains cost no more than the continuous gains on the same sampled loop
    and pass the direct check (0.01 %); the sampled closed loop is Schur stable."""
    Q, R = planar_weights(SIGMA)
    loop = sampled_loop(nominal.model, Q, R, rate_hz, delay_samples=delay)
    continuous_gains_cost, _ = discrete_cost(loop, nominal.result.K)
    result = ilmi_discrete(loop, nominal.result.K)
    assert result.cost <= continuous_gains_cost * (1 + 1e-9)
    assert result.direct_cost >= result.cost * (1 - 1e-4)
    assert np.max(np.abs(result.closed_loop_poles)) < 1.0


def test_robust_design_certificate_bounds_every_plant():
    """Common-P design over l1 in {4, 10} m: the certificate satisfies the Lyapunov
    inequality at both plants, so its trace bounds both true costs, and the robust gains'
    bound is no higher than that of the l1 = 6 m gains."""
    from synthesis.robust import certificate_violation, guaranteed_cost, plant_points, robust_design

    nominal = design_planar(SIGMA)
    points = plant_points((4.0, 10.0), payload_kg=0.0)
    result = robust_design(SIGMA, points, nominal.result.K)
    Q, R = planar_weights(SIGMA)
    for point in points:
        assert certificate_violation(point, Q, R, result.K, result.P) <= 1e-6 * result.bound
        true_cost, _ = lyapunov_cost(point.model.A, point.model.B, point.model.C, Q, R, result.K)
        assert true_cost <= result.bound * (1 + 1e-6)
    nominal_bound, _ = guaranteed_cost(points, Q, R, nominal.result.K)
    assert result.bound <= nominal_bound * (1 + 1e-6)


@pytest.mark.slow
def test_robust_comparison_over_chain_length_and_payload():
    """Full comparison (dense l1 grid, with and without payload): each gain choice keeps every
    plant stable; the schedule's worst case is no worse than the fixed 6 m gains'."""
    from synthesis.robust import robust_comparison

    report = robust_comparison(SIGMA, check_l1=np.arange(4.0, 10.01, 1.0))
    worst = report["worst_case_cost"]
    assert all(np.isfinite(value) for value in worst.values())
    assert worst["schedule"] <= worst["nominal"]
    assert report["robust"]["bound"] <= report["nominal"]["bound"]
    assert report["robust"]["bound"] >= max(row["robust"] for row in report["points"]
                                            if row["l1"] in report["design_l1"]) * (1 - 1e-6)
