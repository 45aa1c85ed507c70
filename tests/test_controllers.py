"""The damping laws: axes and signs, energy, and the decay of pushes in every direction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.closed_loop import build_closed_loop, make_simulator, simulate
from diagrams.config import ClosedLoopConfig
from drake_systems.controllers import (
    DampingGains,
    DiscreteImuDampingController,
    ImuDampingController,
    _damping_wrench_float,
    damping_wrench,
)
from drake_systems.sam_plant import sam_energy
from scenarios.results import swing_angle_deg, swing_metrics


def test_force_opposes_the_velocity_that_the_rates_imply(rng):
    """F = -Kv v_est with v_est = w x r for r = -l2 Bz (link 2) plus w_lp x (-l1 Bz)."""
    gains = DampingGains(Kv=40.0, Kw=0.0, l1=6.0, l2=2.2, k_yaw=0.0, d_yaw=0.0)
    for _ in range(20):
        w, w_lp = rng.normal(size=3), rng.normal(size=3)
        wrench = damping_wrench(w, w_lp, 0.0, gains.vector())
        v_est = np.cross(w, [0, 0, -gains.l2]) + np.cross(w_lp, [0, 0, -gains.l1])
        np.testing.assert_allclose(wrench[:3], -gains.Kv * v_est, atol=1e-12)


def test_torque_opposes_the_horizontal_rates_and_holds_yaw():
    gains = DampingGains(Kv=0.0, Kw=10.0, k_yaw=100.0, d_yaw=5.0, yaw_ref=0.0)
    wrench = damping_wrench([0.1, -0.2, 0.3], [0, 0, 0], 0.05, gains.vector())
    np.testing.assert_allclose(wrench[3:], [-1.0, 2.0, -100.0 * 0.05 - 5.0 * 0.3])
    # The yaw error is wrapped: 350 deg from the set point is -10 deg.
    wrapped = damping_wrench([0, 0, 0], [0, 0, 0], math.radians(350.0), gains.vector())
    np.testing.assert_allclose(wrapped[5], -100.0 * math.radians(-10.0))


def test_planar_law_is_the_3d_law_in_the_x_z_plane():
    """A planar angle theta is a rotation about -y: w_B = [0, -theta', 0]. Then the 3-D F_x
    is the planar F = -Kv (l1 w_lp + l2 w) and the 3-D T_y is minus the planar T = -Kw w."""
    gains = DampingGains(Kv=50.0, Kw=70.0, l1=6.0, l2=2.2)
    theta_rate, theta_lp = 0.3, 0.1
    wrench = damping_wrench([0, -theta_rate, 0], [0, -theta_lp, 0], 0.0, gains.vector())
    assert wrench[0] == pytest.approx(-gains.Kv * (gains.l1 * theta_lp + gains.l2 * theta_rate))
    assert wrench[4] == pytest.approx(+gains.Kw * theta_rate)
    assert wrench[1] == 0.0 and wrench[3] == 0.0


def test_fast_and_generic_laws_agree(rng):
    gains = DampingGains(Kv=54.0, Kw=73.0, max_force=30.0, max_torque=20.0)
    for _ in range(50):
        w, w_lp = rng.normal(size=3), rng.normal(size=3)
        yaw = rng.uniform(-4, 4)
        np.testing.assert_allclose(_damping_wrench_float(w, w_lp, yaw, gains.vector()),
                                   damping_wrench(w, w_lp, yaw, gains.vector()), rtol=1e-13)


def test_saturation_keeps_direction_and_limits_the_norm():
    gains = DampingGains(Kv=1000.0, Kw=1000.0, max_force=25.0, max_torque=7.0)
    wrench = damping_wrench([0.3, 0.4, 0.0], [0.0, 0.0, 0.0], 0.0, gains.vector())
    unsaturated = damping_wrench([0.3, 0.4, 0.0], [0.0, 0.0, 0.0], 0.0,
                                 DampingGains(Kv=1000.0, Kw=1000.0).vector())
    assert np.linalg.norm(wrench[:3]) == pytest.approx(25.0)
    assert np.linalg.norm(wrench[3:]) == pytest.approx(7.0)
    np.testing.assert_allclose(wrench[:3] / 25.0, unsaturated[:3] / np.linalg.norm(
        unsaturated[:3]))


def test_discrete_controller_updates_filter_after_the_wrench():
    gains = DampingGains(Kv=10.0, Kw=2.0, k_yaw=0.0, d_yaw=0.0)
    controller = DiscreteImuDampingController(gains, tau=0.5, period=0.01)
    context = controller.CreateDefaultContext()
    controller.GetInputPort("w_WB_B").FixValue(context, [0.2, -0.1, 0.0])
    controller.GetInputPort("q_WB").FixValue(context, [1.0, 0.0, 0.0, 0.0])
    update = controller.EvalUniquePeriodicDiscreteUpdate(context)
    a = math.exp(-0.01 / 0.5)
    np.testing.assert_allclose(update.get_vector(0).CopyToVector(),
                               (1 - a) * np.array([0.2, -0.1, 0.0]))
    # The wrench used the filter state from before the update (zero).
    np.testing.assert_allclose(update.get_vector(1).CopyToVector(),
                               damping_wrench([0.2, -0.1, 0.0], [0, 0, 0], 0.0, gains.vector()))


def test_continuous_law_is_scalar_convertible():
    controller = ImuDampingController(DampingGains())
    assert controller.ToAutoDiffXd() is not None


def _push_config(kind: str, direction_deg: float, duration: float, *, discrete=True):
    config = ClosedLoopConfig()
    config.controller.kind = kind
    config.controller.discrete = discrete
    config.push.impulse = 30.0
    config.push.direction_deg = direction_deg
    config.push.start = 0.5
    config.simulation.duration = duration
    return config


def test_ideal_damping_never_increases_the_energy():
    """Continuous ideal law without yaw stiffness: the propellers' power is
    -Kv |v_xy|^2 - Kw |w_xy|^2 - d_yaw w_z^2 <= 0 and the joints dissipate, so after the
    push has ended the energy never increases."""
    config = _push_config("ideal", 30.0, 20.0, discrete=False)
    config.controller.k_yaw = 0.0
    config.simulation.integrator = "runge_kutta5"
    config.simulation.accuracy = 1e-9
    closed_loop = build_closed_loop(config)
    simulator = make_simulator(closed_loop)
    context = simulator.get_context()
    simulator.AdvanceTo(config.push.start + config.push.duration)
    energies = []
    for t in np.arange(1.0, 20.0, 0.05):
        simulator.AdvanceTo(t)
        energies.append(sam_energy(closed_loop.sam, context))
    energies = np.array(energies)
    assert energies[0] - energies[-1] > 0.9 * (energies[0] - energies.min())  # it dissipates
    assert np.max(np.diff(energies)) <= 1e-9 * abs(energies[0])


@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 45.0])
def test_proposed_controller_damps_pushes_in_every_direction(direction_deg):
    duration = 25.0
    proposed = simulate(build_closed_loop(_push_config("proposed", direction_deg, duration)))
    passive = simulate(build_closed_loop(_push_config("off", direction_deg, duration)))
    m_proposed = swing_metrics(proposed, onset=0.5)
    m_passive = swing_metrics(passive, onset=0.5)
    # The push moves the platform in its direction: the swing starts where it was pushed.
    peak = np.argmax(swing_angle_deg(proposed))
    assert m_proposed["first_peak_deg"] > 1.0
    # Proposed: below 5 % of the first peak within 15 s; passive: still above 50 %.
    assert m_proposed["settling_time_s"] is not None and m_proposed["settling_time_s"] < 15.0
    assert m_proposed["final_amplitude_deg"] < 0.05 * m_proposed["first_peak_deg"]
    assert m_passive["final_amplitude_deg"] > 0.5 * m_passive["first_peak_deg"]
    assert peak > 0


@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 45.0])
def test_push_moves_the_platform_in_the_push_direction(direction_deg):
    config = _push_config("off", direction_deg, 1.0)
    trajectories = simulate(build_closed_loop(config))
    # Horizontal displacement of the platform CoM from the orientation of link 2 and the
    # chain (small angles): use the tilt direction of B's z axis, which points from the
    # platform towards the hook, i.e. against the displacement.
    q = trajectories["imu_q"][-1]
    qw, qx, qy, qz = q
    z_axis = np.array([2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx)])
    displacement_direction = -z_axis / np.linalg.norm(z_axis)
    expected = [math.cos(math.radians(direction_deg)), math.sin(math.radians(direction_deg))]
    np.testing.assert_allclose(displacement_direction, expected, atol=0.02)
