"""The exported controller FMU in the Drake closed loop in place of the native discrete
controller (through the FMU import block), and the controller's l1 input and gain schedule."""

from __future__ import annotations

import numpy as np
import pytest

from diagrams.closed_loop import build_closed_loop, simulate
from diagrams.config import ClosedLoopConfig
from drake_systems.validation import ConfigError
from fmu.export import export_controller_fmu


def _push(duration=10.0, **controller):
    config = ClosedLoopConfig()
    config.push.impulse = 30.0
    config.push.direction_deg = 30.0
    config.initial.joint2_deg = [0.0, 0.0, 10.0]  # a yaw error for the yaw hold
    config.simulation.duration = duration
    for key, value in controller.items():
        setattr(config.controller, key, value)
    return config


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_exported_fmu_gives_the_native_closed_loop_log(tmp_path, fmi_version):
    """Same law, same timing (the block sets inputs, reads outputs, then steps): the logs of
    the plant state, the wrench and the IMU are identical, bit for bit."""
    fmu = export_controller_fmu(tmp_path / f"controller{fmi_version}.fmu", fmi_version,
                                windows=False)
    native = simulate(build_closed_loop(_push(Kv=40.0, Kw=60.0, max_force=15.0)))
    closed_loop = build_closed_loop(_push(Kv=40.0, Kw=60.0, max_force=15.0, fmu=str(fmu)))
    exported = simulate(closed_loop)
    closed_loop.systems["controller"].close()
    for channel in ("state", "wrench", "imu_w", "imu_q"):
        assert np.array_equal(native[channel], exported[channel]), channel
    assert np.abs(native["wrench"]).max() > 10.0  # the controller did work
    # the saturation set through the FMU's parameters acted
    assert np.linalg.norm(exported["wrench"][:, :3], axis=1).max() == pytest.approx(15.0)


def test_fmu_controller_configuration_is_checked():
    config = _push(fmu="controller.zip")
    with pytest.raises(ConfigError, match="controller.fmu"):
        config.validate()
    config = _push(fmu="c.fmu", discrete=False)
    with pytest.raises(ConfigError, match="native discrete controller"):
        config.validate()


@pytest.mark.parametrize("discrete", [True, False])
def test_constant_l1_input_equals_the_fixed_law(discrete):
    fixed = simulate(build_closed_loop(_push(5.0, discrete=discrete)))
    with_input = simulate(build_closed_loop(_push(5.0, l1_from_winch=True, discrete=discrete)))
    assert np.array_equal(fixed["wrench"], with_input["wrench"])


def test_schedule_at_a_constant_l1_equals_the_interpolated_fixed_gains():
    table = {"l1": [4.0, 8.0], "Kv": [60.0, 40.0], "Kw": [100.0, 60.0],
             "cutoff_hz": [0.55, 0.40]}
    scheduled = simulate(build_closed_loop(_push(5.0, scheduled=True, schedule=table)))
    # At the plant's l1 = 6 m: half-way.
    fixed = simulate(build_closed_loop(_push(5.0, Kv=50.0, Kw=80.0, cutoff_hz=0.475)))
    np.testing.assert_allclose(scheduled["wrench"], fixed["wrench"], rtol=1e-9, atol=1e-9)
    assert np.abs(fixed["wrench"]).max() > 10.0


def test_scheduled_without_a_schedule_is_refused():
    with pytest.raises(ConfigError, match="needs a gain schedule"):
        _push(scheduled=True).validate()
    with pytest.raises(ConfigError, match="strictly increasing"):
        _push(scheduled=True, schedule={"l1": [8.0, 4.0], "Kv": [1, 2], "Kw": [1, 2],
                                        "cutoff_hz": [0.4, 0.5]}).validate()
