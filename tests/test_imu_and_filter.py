"""IMU noise, bias, determinism and axes; the low-pass filter's discretisation and response."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import accurate_simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput
from scipy import signal

from diagrams.closed_loop import build_closed_loop, simulate
from diagrams.config import ClosedLoopConfig
from drake_systems.imu import GyroNoise, SampledImu, gyro_noise_sigma
from drake_systems.low_pass_filter import (
    ContinuousLowPassFilter,
    DiscreteLowPassFilter,
    discrete_filter_coefficient,
)
from drake_systems.sam_plant import make_sam_plant, set_joint_angles


def _imu_at_rest(duration, *, seed=0, bias=(0.0, 0.0, 0.0), density_deg=0.009, rate_hz=400.0):
    config = ClosedLoopConfig()
    config.controller.kind = "off"
    config.imu.seed = seed
    config.imu.gyro_bias = list(bias)
    config.imu.gyro_noise_density_deg = density_deg
    config.imu.rate_hz = rate_hz
    config.simulation.duration = duration
    return simulate(build_closed_loop(config))


def test_gyro_noise_one_sided_psd_equals_density_squared():
    density = math.radians(0.009)
    rate = 400.0
    trajectories = _imu_at_rest(200.0, density_deg=0.009, rate_hz=rate)
    w = trajectories["imu_w"]
    frequency, psd = signal.welch(w, fs=rate, nperseg=4096, axis=0)  # one-sided by default
    band = (frequency > 2.0) & (frequency < 190.0)  # away from the swing and the edges
    measured = psd[band].mean(axis=0)
    np.testing.assert_allclose(measured, density**2, rtol=0.10)
    # and the per-sample spread follows sigma = density sqrt(f_s / 2)
    np.testing.assert_allclose(w.std(axis=0), gyro_noise_sigma(density, rate), rtol=0.05)


def test_gyro_bias_shows_in_the_mean():
    bias = (0.01, -0.02, 0.005)
    w = _imu_at_rest(20.0, bias=bias)["imu_w"]
    standard_error = gyro_noise_sigma(math.radians(0.009), 400.0) / math.sqrt(len(w))
    np.testing.assert_allclose(w.mean(axis=0), bias, atol=6 * standard_error)


def test_same_seed_same_log_other_seed_other_noise():
    first = _imu_at_rest(2.0, seed=7)["imu_w"]
    second = _imu_at_rest(2.0, seed=7)["imu_w"]
    other = _imu_at_rest(2.0, seed=8)["imu_w"]
    assert np.array_equal(first, second)
    assert not np.allclose(first, other)


def test_noise_is_a_function_of_seed_and_sample_index():
    noise = GyroNoise(1.0, seed=3)
    late_first = GyroNoise(1.0, seed=3)
    a = [noise.sample(k) for k in range(10000)]
    b = late_first.sample(9999)  # no history needed
    assert np.array_equal(a[9999], b)


def test_imu_measures_the_body_rate_in_the_body_frame():
    """Noise-free sampled IMU against Drake's Gyroscope (an independent implementation) on a
    tilted, yawed platform that rotates about all three axes."""
    builder = DiagramBuilder()
    sam = make_sam_plant()
    plant = builder.AddSystem(sam.diagram)
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    builder.Connect(zero.get_output_port(), plant.GetInputPort("propeller_wrench_B"))
    builder.Connect(zero.get_output_port(), plant.GetInputPort("disturbance_wrench_B"))
    body = int(sam.plant.GetBodyByName("platform").index())
    imu = builder.AddSystem(SampledImu(body, 400.0, noise_density=0.0))
    builder.Connect(plant.GetOutputPort("body_poses"), imu.GetInputPort("body_poses"))
    builder.Connect(plant.GetOutputPort("body_spatial_velocities"),
                    imu.GetInputPort("body_spatial_velocities"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    set_joint_angles(sam, context, joint1_xy=(0.2, -0.1), joint2_rpy=(0.3, 0.2, 1.0),
                     joint1_rates=(0.1, 0.2), joint2_rates=(-0.3, 0.4, 0.5))
    plant_context = plant.GetMyContextFromRoot(context)
    expected_w = plant.GetOutputPort("w_WB_B").Eval(plant_context)
    expected_q = plant.GetOutputPort("platform_pose").Eval(plant_context)[:4]
    sample = imu.EvalUniquePeriodicDiscreteUpdate(imu.GetMyContextFromRoot(context))
    w_measured = sample.get_vector(0).CopyToVector()
    q_measured = sample.get_vector(1).CopyToVector()
    np.testing.assert_allclose(w_measured, expected_w, atol=1e-14)
    np.testing.assert_allclose(q_measured, expected_q, atol=1e-14)
    assert np.linalg.norm(expected_w) > 0.5


@pytest.mark.parametrize("tau, period", [(0.338, 1 / 400), (0.1, 1 / 50), (2.0, 0.01)])
def test_discrete_filter_is_the_exact_zoh_discretisation(tau, period):
    """The coefficient against scipy's zero-order-hold discretisation of 1/(tau s + 1)."""
    numerator, denominator, _ = signal.cont2discrete(([1.0], [tau, 1.0]), period, "zoh")
    a = discrete_filter_coefficient(tau, period)
    # H(z) = (1 - a) / (z - a)
    np.testing.assert_allclose(-denominator[1], a, rtol=1e-13)
    np.testing.assert_allclose(np.ravel(numerator)[-1], 1.0 - a, rtol=1e-12)


def test_filters_follow_a_step_with_time_constant_tau():
    tau, period = 0.338, 1 / 400
    builder = DiagramBuilder()
    step = builder.AddSystem(ConstantVectorSource([1.0, -2.0, 0.5]))
    continuous = builder.AddSystem(ContinuousLowPassFilter(3, tau))
    discrete = builder.AddSystem(DiscreteLowPassFilter(3, tau, period))
    builder.Connect(step.get_output_port(), continuous.get_input_port())
    builder.Connect(step.get_output_port(), discrete.get_input_port())
    log_c = LogVectorOutput(continuous.get_output_port(), builder, period)
    log_d = LogVectorOutput(discrete.get_output_port(), builder, period)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    accurate_simulator(diagram, context, accuracy=1e-12, max_step=period).AdvanceTo(2.0)
    t = log_c.FindLog(context).sample_times()
    yc = log_c.FindLog(context).data()
    yd = log_d.FindLog(context).data()
    expected = np.outer([1.0, -2.0, 0.5], 1.0 - np.exp(-t / tau))
    np.testing.assert_allclose(yc, expected, atol=1e-9)
    # A logger sampling at t_k sees the state before that instant's update, x[k]: exactly
    # the continuous filter's value at t_k (the input is constant, so holding it is exact).
    np.testing.assert_allclose(log_d.FindLog(context).sample_times(), t)
    np.testing.assert_allclose(yd, expected, atol=1e-12)
