"""The batch engine is the Drake diagram's closed loop: same plant equations (mass matrix,
bias and applied forces, state derivatives against MultibodyPlant at random states), same
IMU noise draws, same discrete timing and RK3 steps (logged trajectories side by side)."""

from __future__ import annotations

import math

import numpy as np

from diagrams.closed_loop import build_closed_loop, simulate
from diagrams.config import ClosedLoopConfig, InitialConfig, SimulationConfig
from drake_systems import batch, batch_codegen
from drake_systems.controllers import DampingGains
from drake_systems.imu import GyroNoise, gyro_noise_sigma
from drake_systems.parameters import (
    PlatformGeometry,
    SamParameters,
    model_cutoff_hz,
    tau_from_cutoff,
)
from drake_systems.sam_plant import make_sam_plant


def _random_plant(rng) -> SamParameters:
    return SamParameters(m1=rng.uniform(5, 30), m2=rng.uniform(20, 90), l1=rng.uniform(3, 11),
                         l2=rng.uniform(1, 3), joint1_damping=rng.uniform(0, 2),
                         joint2_damping=rng.uniform(0, 2), hook_spin_damping=rng.uniform(0, .1),
                         hook_axial_inertia=rng.uniform(0.01, 0.2),
                         platform=PlatformGeometry(*rng.uniform(0.3, 2.0, 3)))


def test_plant_equations_match_multibody_plant_at_random_states():
    """M(q), the generalised forces tau_g + J'[F; T] - C v - D v, dq/dt, dv/dt and w_WB_B of
    the batch plant equal MultibodyPlant's to 1e-10 (relative) at random states, masses,
    lengths, damping and platform sizes."""
    rng = np.random.default_rng(6)
    for _ in range(6):
        params = _random_plant(rng)
        sam = make_sam_plant(params)
        plant = sam.plant
        context = sam.diagram.CreateDefaultContext()
        plant_context = plant.GetMyMutableContextFromRoot(context)
        P = batch.parameter_vector(params, DampingGains(), 0.3, 400.0)
        for _ in range(5):
            q = rng.uniform(-1.2, 1.2, 6)
            v = rng.uniform(-2.0, 2.0, 6)
            u = rng.uniform(-200.0, 200.0, 6)
            plant.SetPositions(plant_context, q)
            plant.SetVelocities(plant_context, v)
            sam.diagram.GetInputPort("propeller_wrench_B").FixValue(context, u)
            sam.diagram.GetInputPort("disturbance_wrench_B").FixValue(context, np.zeros(6))
            terms = batch.plant_terms(q, v, u, P)
            M = plant.CalcMassMatrix(plant_context)
            np.testing.assert_allclose(terms["M"], M, rtol=0, atol=1e-10 * np.abs(M).max())
            # The wrench-free generalised forces: gravity - bias - joint damping.
            free = batch.plant_terms(q, v, np.zeros(6), P)["rhs"]
            expected = (plant.CalcGravityGeneralizedForces(plant_context)
                        - plant.CalcBiasTerm(plant_context))
            damping = np.array([params.joint1_damping] * 2 + [params.hook_spin_damping]
                               + [params.joint2_damping] * 3)
            expected = expected - damping * v
            np.testing.assert_allclose(free, expected, rtol=0,
                                       atol=1e-10 * max(1.0, np.abs(expected).max()))
            xdot = sam.diagram.EvalTimeDerivatives(context).CopyToVector()
            np.testing.assert_allclose(terms["qdot"], xdot[:6], rtol=0, atol=1e-12)
            np.testing.assert_allclose(terms["vdot"], xdot[6:], rtol=0,
                                       atol=1e-10 * max(1.0, np.abs(xdot[6:]).max()))
            w = sam.diagram.GetOutputPort("w_WB_B").Eval(context)
            np.testing.assert_allclose(terms["w_WB_B"], w, rtol=0, atol=1e-13)


def test_generated_lane_kernel_is_up_to_date():
    """drake_systems/_batch_lanes.py is what batch_codegen generates from the equations."""
    assert batch_codegen.TARGET.read_text() == batch_codegen.generate()


def test_gyro_noise_is_the_imu_noise():
    """The batch engine draws the same gyro noise as the IMU system, sample by sample."""
    density, rate = math.radians(0.009), 400.0
    noise = batch.gyro_noise(17, 9000, density, rate)
    reference = GyroNoise(gyro_noise_sigma(density, rate), 17)
    for k in (0, 1, 4095, 4096, 8191, 8999):
        np.testing.assert_array_equal(noise[k], reference.sample(k))


def _cases(n, rng):
    P, X0 = [], np.zeros((n, 12))
    for i in range(n):
        params = SamParameters(l1=float(rng.uniform(4, 10)))
        tau = tau_from_cutoff(model_cutoff_hz(params))
        P.append(batch.parameter_vector(params, DampingGains(l1=params.l1, max_force=400.0),
                                        tau, 400.0, rng.uniform(-1e-3, 1e-3, 3)))
        X0[i, [0, 1, 3, 4]] = np.radians(rng.uniform(2, 45, 4))
        X0[i, [6, 7, 9, 10]] = rng.uniform(0, 1, 4)
    return np.array(P), X0


def test_lane_kernel_equals_scalar_closed_loop():
    """The vectorised lane kernel gives the verdicts of the readable scalar loop (8 lanes
    and a partly filled group of 3), to 1e-8 relative."""
    rng = np.random.default_rng(3)
    n_steps = 2400
    P, X0 = _cases(11, rng)
    noise = np.array([batch.gyro_noise(i, n_steps + 1, math.radians(0.009), 400.0)
                      for i in range(11)])
    reference = np.empty((11, batch.N_RESULTS))
    for i in range(11):
        batch.simulate_case(P[i], X0[i], noise[i], n_steps, 0.5, 1.0, reference[i],
                            np.empty((1, 1)), False)
    lanes = np.empty((11, batch.N_RESULTS))
    for first in (0, 8):
        group = slice(first, min(first + batch.LANES, 11))
        out = np.empty((group.stop - group.start, batch.N_RESULTS))
        batch.simulate_lanes(P[group], X0[group], noise[group], n_steps, 0.5, 1.0, out)
        lanes[group] = out
    np.testing.assert_array_equal(lanes[:, 0], reference[:, 0])
    np.testing.assert_allclose(lanes[:, 1:], reference[:, 1:], rtol=1e-8, atol=1e-9)


def test_closed_loop_trajectory_equals_drake_diagram():
    """A 4 s run from a large swing (30 deg on joint 1, 20 deg on joint 2, 0.5 rad/s, gyro
    bias, force saturation): the batch state equals Drake's at every IMU sample to 1e-9 rad,
    and the IMU sample, filter state and wrench the diagram logs at t_k (held from t_k-1)
    equal the batch's after the updates at t_k-1."""
    config = ClosedLoopConfig(
        initial=InitialConfig(joint1_deg=[30.0, -25.0], joint2_deg=[20.0, 15.0, 5.0],
                              joint1_rate=[0.5, 0.0], joint2_rate=[0.0, -0.3, 0.1]),
        simulation=SimulationConfig(duration=4.0))
    config.imu.gyro_bias = [1e-3, -2e-3, 5e-4]
    config.imu.seed = 5
    config.controller.max_force = 300.0
    config.validate()
    logs = simulate(build_closed_loop(config))
    P = batch.parameter_vector(config.plant, config.gains(), tau_from_cutoff(config.cutoff_hz()),
                               config.imu.rate_hz, config.imu.gyro_bias)
    x0 = np.zeros(12)
    x0[[0, 1]] = np.radians(config.initial.joint1_deg)
    x0[3:6] = np.radians(config.initial.joint2_deg)
    x0[[6, 7]] = config.initial.joint1_rate
    x0[9:12] = config.initial.joint2_rate
    n_steps = 1600
    noise = batch.gyro_noise(5, n_steps + 1, math.radians(0.009), 400.0)
    log = np.empty((n_steps + 1, len(batch.LOG_NAMES)))
    batch.simulate_case(P, x0, noise, n_steps, 0.5, 1.0, np.empty(batch.N_RESULTS), log, True)
    assert len(logs.time) == n_steps + 1
    np.testing.assert_allclose(log[:, :12], logs["state"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(log[:-1, 12:15], logs["imu_w"][1:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(log[:-1, 15:18], logs["filter"][1:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(log[:-1, 18:24], logs["wrench"][1:], rtol=0, atol=1e-6)
    assert np.abs(logs["wrench"][1:, :3]).max() > 100.0  # the law did act (and saturate)


def test_a_start_beyond_90_deg_is_not_divergence():
    """The platform may start tilted beyond the horizontal (relative joint angles add up);
    only turning over (beyond 170 deg) or non-finite values count as diverged."""
    P = batch.parameter_vector(SamParameters(), DampingGains(), 0.3, 400.0)
    x0 = np.zeros(12)
    x0[0] = math.radians(44.0)
    x0[3] = math.radians(56.0)  # joint 2 relative to the chain: 100 deg of platform tilt
    result = np.empty((1, batch.N_RESULTS))
    batch.simulate_lanes(P[None], x0[None], np.zeros((1, 801, 3)), 800, 0.5, 1.0, result)
    assert result[0, 0] != batch.DIVERGED
    assert result[0, 3] > 90.0


def test_lane_sin_cos_match_libm():
    """The vectorised sin and cos of the lane kernel are within 2 ulp of math.sin/cos over
    angles from 1e-3 to 1e4 rad (both signs)."""
    from drake_systems import _batch_lanes as lanes

    rng = np.random.default_rng(2)
    for scale in (1e-3, 1.0, 3.5, 50.0, 1e4):
        B = np.zeros(lanes.N_ROWS * lanes.LANES)
        x = rng.uniform(-scale, scale, 6 * lanes.LANES)
        B[:x.size] = x
        lanes.trig_lanes(B)
        T = B[lanes.ROW_T * lanes.LANES:(lanes.ROW_T + 12) * lanes.LANES].reshape(6, 2, -1)
        q = x.reshape(6, -1)
        np.testing.assert_allclose(T[:, 0], np.sin(q), rtol=0, atol=2.3e-16)
        np.testing.assert_allclose(T[:, 1], np.cos(q), rtol=0, atol=2.3e-16)
