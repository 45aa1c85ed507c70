"""Configuration checks, determinism of the closed loop, faults in the middle of a run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagrams.closed_loop import SimulationFault, build_closed_loop, make_simulator, simulate
from diagrams.config import ClosedLoopConfig, load_config
from drake_systems.validation import ConfigError
from scenarios.common import run


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, field, value", [
    ("[plant]\nm1 = -1.0\n", "plant.m1", "-1.0"),
    ("[plant]\nm2 = 0\n", "plant.m2", "0"),
    ("[plant]\nl1 = 0.0\n", "plant.l1", "0.0"),
    ("[plant]\nl2 = -2.2\n", "plant.l2", "-2.2"),
    ("[controller]\ncutoff_hz = 0.0\n", "controller.cutoff_hz", "0.0"),
    ("[controller]\ncutoff_hz = 250.0\n", "controller.cutoff_hz", "250.0"),
    ("[imu]\nrate_hz = 50.0\n[controller]\ncutoff_hz = 30.0\n", "controller.cutoff_hz", "30.0"),
    ("[plant]\nmass = 55.0\n", "plant.mass", None),
    ("[plant.platform]\ncolour = 1\n", "plant.platform.colour", None),
    ("[controler]\nKv = 1.0\n", "controler", None),
    ("[controller]\nkind = \"fast\"\n", "controller.kind", "'fast'"),
    ("[controller]\nKv = -3.0\n", "controller.Kv", "-3.0"),
])
def test_bad_configuration_fails_at_load_naming_field_and_value(tmp_path, text, field, value):
    path = _write(tmp_path, "bad.toml", text)
    with pytest.raises(ConfigError) as error:
        load_config(path)
    message = str(error.value)
    assert field in message
    if value is not None:
        assert value in message
    assert str(path) in message


def test_yaml_and_toml_give_the_same_configuration(tmp_path):
    toml = _write(tmp_path, "a.toml", "[plant]\nl1 = 8.0\n[controller]\nKv = 40\n"
                                      "nu_slow_hz = 0.15\nnu_fast_hz = 0.7\n")
    yaml = _write(tmp_path, "a.yaml", "plant:\n  l1: 8.0\ncontroller:\n  Kv: 40\n"
                                      "  nu_slow_hz: 0.15\n  nu_fast_hz: 0.7\n")
    a, b = load_config(toml), load_config(yaml)
    assert a == b
    assert a.cutoff_hz() == pytest.approx(0.425)
    assert a.gains().l1 == 8.0  # the controller's l1 follows the plant's unless given


def test_gains_file_sets_kv_kw_and_cutoff(tmp_path):
    gains = _write(tmp_path, "gains.json", '{"format": "sam-damping-gains", "version": 1, '
                                           '"Kv": 41.5, "Kw": 60.0, "cutoff_hz": 0.5}')
    config = load_config(_write(tmp_path, "c.toml", f"[controller]\ngains_file = '{gains}'\n"))
    assert (config.controller.Kv, config.controller.Kw, config.cutoff_hz()) == (41.5, 60.0, 0.5)


def _short(seed=0, kind="proposed"):
    config = ClosedLoopConfig()
    config.controller.kind = kind
    config.imu.seed = seed
    config.push.impulse = 20.0
    config.push.start = 0.2
    config.simulation.duration = 3.0
    return config


def _all(trajectories):
    return np.hstack([trajectories.time[:, None]] + list(trajectories.channels.values()))


def test_same_seed_same_log_bit_for_bit_other_seed_other_log():
    first = _all(simulate(build_closed_loop(_short(seed=5))))
    second = _all(simulate(build_closed_loop(_short(seed=5))))
    other = _all(simulate(build_closed_loop(_short(seed=6))))
    assert np.array_equal(first, second)
    assert not np.array_equal(first, other)


def test_one_diagram_simulated_twice_and_a_cloned_context_give_the_same_log():
    closed_loop = build_closed_loop(_short(seed=2))
    first = _all(simulate(closed_loop))
    second = _all(simulate(closed_loop))  # a fresh default context each time
    assert np.array_equal(first, second)
    simulator = make_simulator(closed_loop)
    simulator.AdvanceTo(1.0)
    clone = simulator.get_context().Clone()
    simulator.AdvanceTo(3.0)
    end_original = simulator.get_context().get_continuous_state_vector().CopyToVector()
    replay = make_simulator(closed_loop, clone)
    replay.AdvanceTo(3.0)
    end_clone = replay.get_context().get_continuous_state_vector().CopyToVector()
    assert np.array_equal(end_original, end_clone)


def test_yaw_hold_brings_the_platform_back_to_its_yaw_set_point():
    config = _short()
    config.push.impulse = 0.0
    config.initial.joint2_deg = [0.0, 0.0, 25.0]
    config.simulation.duration = 15.0
    q = simulate(build_closed_loop(config))["imu_q"]
    yaw = np.degrees(np.arctan2(2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]),
                                1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2)))
    assert yaw[1] == pytest.approx(25.0, abs=0.1)
    assert abs(yaw[-1]) < 0.25


def test_a_non_finite_wrench_stops_the_run_saying_when_and_keeps_what_was_computed(tmp_path):
    """A gyro bias of 1e307 rad/s makes the wrench overflow to inf at the first sample that
    reaches the controller; the watch stops the run and the CSV up to then is written."""
    config = _short()
    config.imu.gyro_bias = [1e307, 0.0, 0.0]
    with pytest.raises(SimulationFault) as error:
        run(config, tmp_path, "faulty")
    message = str(error.value)
    assert "controller: non-finite wrench F_y" in message
    assert "t = " in message
    assert math.isfinite(error.value.time) and error.value.time < 1.0
    partial = tmp_path / "faulty_partial.csv"
    assert partial.exists()
    header = partial.read_text().splitlines()[0]
    assert header.startswith("time [s],state.joint1_x [rad]")
    assert len(partial.read_text().splitlines()) > 2


def test_a_gains_file_from_synthesis_drives_the_closed_loop(tmp_path):
    from synthesis.cli import main as synth

    path = tmp_path / "gains.json"
    assert synth(["--sigma", "2e-5", "--output", str(path)]) == 0
    config = load_config(_write(tmp_path, "c.yaml", f"controller:\n  gains_file: {path}\n"))
    assert 30.0 < config.controller.Kv < 60.0 and 30.0 < config.controller.Kw < 60.0
    bad = _write(tmp_path, "bad.json", '{"Kv": 1.0}')
    with pytest.raises(ConfigError, match="bad.json"):
        load_config(_write(tmp_path, "d.yaml", f"controller:\n  gains_file: {bad}\n"))
