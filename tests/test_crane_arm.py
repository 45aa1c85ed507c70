"""Crane and arm: native twins against their FMUs in closed loop, and the physics of each.

- FMU vs native twin in the closed loop (proposed controller, crane travel and arm jerks),
  FMI 2.0 and 3.0: the same plant state to 1e-9 (the C and Python equations are the same
  and both are sampled at the communication step).
- The arm's reaction wrench is minus the rate of change of the arm's momentum (finite
  differences of the kinematics), plus the gravity moment of its CoM shift.
- A constant suspension acceleration a tilts the hanging equilibrium by atan(a/g).
- The winch: the chain follows l1(t) and the swing after paying in has the slow-mode
  frequency of the new length (SPEC section 3 formula).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.closed_loop import build_closed_loop, simulate
from diagrams.config import ClosedLoopConfig
from drake_systems.arm import (
    ARM_LINK_LENGTHS,
    ARM_LINK_MASSES,
    ARM_LINK_RADIUS,
    ArmParameters,
    _forward,
    arm_joint_trajectory,
    arm_outputs,
)
from drake_systems.crane_plant import set_crane_joint_angles
from drake_systems.parameters import SamParameters, mode_frequencies_hz
from drake_systems.sam_plant import make_sam_plant
from fmu.project_fmus import build_arm_fmu, build_crane_fmu


@pytest.fixture(scope="module")
def project_fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("project_fmus")
    return {(kind, v): build(folder / f"{kind}{v}.fmu", v)
            for kind, build in (("crane", build_crane_fmu), ("arm", build_arm_fmu))
            for v in (2, 3)}


def closed_loop_config(crane: str, arm: str) -> ClosedLoopConfig:
    config = ClosedLoopConfig()
    config.simulation.duration = 5.0
    config.crane.source, config.arm.source = crane, arm
    config.crane.parameters = {"travel_x": 2.0, "travel_start": 0.5, "travel_max_speed": 1.0,
                               "travel_max_acceleration": 0.5}
    config.arm.parameters = {"jerk_start": 1.0, "moves_end": 4.0}
    return config


@pytest.mark.parametrize("version", [2, 3])
def test_fmus_and_native_twins_give_the_same_closed_loop(project_fmus, version):
    native = simulate(build_closed_loop(closed_loop_config("native", "native")))
    fmu = simulate(build_closed_loop(closed_loop_config(str(project_fmus["crane", version]),
                                                        str(project_fmus["arm", version]))))
    assert native["state"].shape == fmu["state"].shape == (2001, 14)
    # the disturbances really act: the platform swings by degrees
    assert np.abs(native["state"][:, 4:7]).max() > math.radians(1.0)
    np.testing.assert_allclose(fmu["state"], native["state"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(fmu["arm"], native["arm"], rtol=0, atol=1e-9)


def _kinematics(t, p):
    q, _, _ = arm_joint_trajectory(t, p)
    return _forward(q, [0.0] * 7, [0.0] * 7)


def test_arm_wrench_is_minus_the_rate_of_momentum():
    """F = -dP/dt and T = -dH_Bo/dt (g = 0), P and H from finite differences of poses."""
    p = ArmParameters(g=0.0, jerk_start=0.0, move_duration=0.8)
    masses = list(ARM_LINK_MASSES) + [p.payload_mass]
    delta = 1e-4

    def momentum(t):
        before, after = _kinematics(t - delta, p), _kinematics(t + delta, p)
        P, H = np.zeros(3), np.zeros(3)
        for i, (b0, b1, m) in enumerate(zip(before, after, masses, strict=True)):
            c = 0.5 * (np.array(b0[0]) + np.array(b1[0]))
            v = (np.array(b1[0]) - np.array(b0[0])) / (2 * delta)
            P += m * v
            H += m * np.cross(c, v)
            if i < 7:
                R0, R1 = np.array(b0[4]), np.array(b1[4])
                R = 0.5 * (R0 + R1)
                W = (R1 - R0) / (2 * delta) @ R.T  # skew(omega) in B
                w = np.array([W[2, 1], W[0, 2], W[1, 0]])
                d = ARM_LINK_LENGTHS[i]
                transverse = m * (3 * ARM_LINK_RADIUS**2 + d * d) / 12
                inertia = R @ np.diag([transverse, transverse, 0.5 * m * ARM_LINK_RADIUS**2]) @ R.T
                H += inertia @ w
        return P, H

    step = 1e-3
    for t in (0.1, 0.3, 0.55):
        P0, H0 = momentum(t - step)
        P1, H1 = momentum(t + step)
        wrench = arm_outputs(t, [1.0, 0.0, 0.0, 0.0], p)
        np.testing.assert_allclose(wrench[:3], -(P1 - P0) / (2 * step), atol=2e-3)
        np.testing.assert_allclose(wrench[3:6], -(H1 - H0) / (2 * step), atol=2e-3)
        assert np.abs(wrench[:6]).max() > 5.0  # a real, jerky disturbance


def test_arm_at_rest_gives_the_gravity_moment_of_its_com_shift():
    p = ArmParameters(jerk_start=0.0, move_duration=0.5, dwell=5.0, moves_end=0.1)
    at_home = arm_outputs(0.0, [1, 0, 0, 0], ArmParameters())
    np.testing.assert_allclose(at_home[:6], 0.0, atol=1e-12)
    away = arm_outputs(3.0, [1, 0, 0, 0], p)  # resting after one move away from home
    home_com = arm_outputs(0.0, [1, 0, 0, 0], p)[7:10]
    expected = np.cross(away[7:10] - home_com, [0.0, 0.0, -p.g]) * away[6]
    np.testing.assert_allclose(away[:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(away[3:6], expected, rtol=1e-12, atol=1e-12)


def _crane_plant_simulator(params, l1, a=(0.0, 0.0, 0.0)):
    sam = make_sam_plant(params, crane_inputs=True)
    diagram = sam.diagram
    context = diagram.CreateDefaultContext()
    for port in ("propeller_wrench_B", "disturbance_wrench_B", "arm_wrench_B"):
        diagram.GetInputPort(port).FixValue(context, np.zeros(6))
    diagram.GetInputPort("a_WS_W").FixValue(context, np.asarray(a, dtype=float))
    winch = diagram.GetInputPort("winch").FixValue(context, [l1, 0.0])
    simulator = Simulator(diagram, context)
    simulator.get_mutable_integrator().set_target_accuracy(1e-8)
    return sam, simulator, winch


def test_constant_suspension_acceleration_tilts_the_equilibrium():
    """In a frame accelerating at a, the pendulum rests along g - a: tilted by atan(a/g)."""
    params = SamParameters()
    a = 0.8
    sam, simulator, _ = _crane_plant_simulator(params, params.l1, (a, 0.0, 0.0))
    context = simulator.get_mutable_context()
    set_crane_joint_angles(sam, context, joint1_xy=(0.0, math.atan2(a, params.g)))
    start = sam.diagram.GetOutputPort("platform_pose").Eval(context)[4:].copy()
    simulator.AdvanceTo(5.0)
    end = sam.diagram.GetOutputPort("platform_pose").Eval(context)[4:]
    assert start[0] / start[2] == pytest.approx(a / params.g, rel=1e-9)  # behind S
    np.testing.assert_allclose(end, start, atol=1e-4)


def test_winch_pays_in_and_the_swing_has_the_new_frequency():
    """From 6 m to 4 m: the chain follows the winch; then the slow mode is the 4 m one."""
    params = SamParameters()
    sam, simulator, winch = _crane_plant_simulator(params, params.l1)
    context = simulator.get_mutable_context()
    set_crane_joint_angles(sam, context, joint1_xy=(math.radians(3.0), 0.0))
    from drake_systems.crane import CraneProfile, crane_motion

    profile = CraneProfile(l1_start=6.0, winch_start_1=0.0, l1_target_1=4.0, l1_target_2=4.0)
    plant_context = sam.plant.GetMyContextFromRoot(context)
    length = sam.plant.GetJointByName("chain_length")
    t, errors = 0.0, []
    while t < 14.0:  # drive the winch input along the profile
        t += 0.01
        winch.GetMutableData().set_value(crane_motion(t, profile)[9:11])
        simulator.AdvanceTo(t)
        errors.append(length.get_translation(plant_context) - crane_motion(t, profile)[9])
    assert max(abs(e) for e in errors) < 5e-3  # [m] the elastic chain follows l1(t)
    times, angles = [], []
    while t < 74.0:
        t += 0.01
        simulator.AdvanceTo(t)
        times.append(t)
        angles.append(sam.plant.GetJointByName("joint1").get_angles(plant_context)[0])
    angles = np.array(angles)
    crossings = np.flatnonzero(np.diff(np.sign(angles)) > 0)
    period = (times[crossings[-1]] - times[crossings[0]]) / (len(crossings) - 1)
    slow, _ = mode_frequencies_hz(params.m1, params.m2, 4.0, params.l2, params.g)
    slow_6, _ = mode_frequencies_hz(params.m1, params.m2, 6.0, params.l2, params.g)
    assert 1.0 / period == pytest.approx(slow, rel=0.03)
    assert abs(1.0 / period - slow_6) > 0.1 * slow_6  # and clearly not the 6 m one


def test_chain_force_on_the_crane_tip_is_the_tension_along_the_chain():
    """At rest the chain pulls the crane tip down with the weight of hook and platform; for a
    deflected chain the pull points from S to the hook, and its size is the tension."""
    import numpy as np

    from drake_systems.parameters import SamParameters
    from drake_systems.sam_plant import make_sam_plant, set_joint_angles

    params = SamParameters()
    sam = make_sam_plant(params, crane_inputs=True)
    diagram = sam.diagram
    context = diagram.CreateDefaultContext()
    for i in range(diagram.num_input_ports()):
        port = diagram.get_input_port(i)
        value = [params.l1, 0.0] if port.get_name() == "winch" else np.zeros(port.size())
        port.FixValue(context, value)
    weight = (params.m1 + params.m2) * params.g
    np.testing.assert_allclose(diagram.GetOutputPort("f_S_W").Eval(context), [0, 0, -weight],
                               atol=1e-9)
    rng = np.random.default_rng(4)
    hook = sam.plant.GetBodyByName("hook")
    for _ in range(5):
        set_joint_angles(sam, context, joint1_xy=rng.uniform(-0.6, 0.6, 2))
        force = diagram.GetOutputPort("f_S_W").Eval(context)
        p_WH = sam.plant.EvalBodyPoseInWorld(sam.plant.GetMyContextFromRoot(context),
                                            hook).translation()
        np.testing.assert_allclose(force / np.linalg.norm(force), p_WH / np.linalg.norm(p_WH),
                                   atol=1e-12)
        assert np.linalg.norm(force) == pytest.approx(weight, rel=1e-12)
