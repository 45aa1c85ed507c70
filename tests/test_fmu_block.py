"""FmuBlock: the Drake block that steps a co-simulation FMU.

Physical and timing facts: outputs at a communication point are the FMU's values there (not
one step ahead); the same diagram run twice and a cloned context rerun give identical logs;
FMUs the project did not write (pythonfmu) run under the same contract; every deliberate fault
is refused with an error naming the FMU file and the variable, and a run stopped by one keeps
its logs up to the fault.
"""

from __future__ import annotations

import copy
import importlib.util
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from diagrams.closed_loop import SimulationFault, build_closed_loop, simulate
from diagrams.config import ClosedLoopConfig
from drake_systems.arm import ArmParameters, arm_outputs
from drake_systems.crane import CraneProfile, crane_motion
from fmu.block import FmuBlock, FmuError
from fmu.project_fmus import build_arm_fmu, build_crane_fmu
from tests.fmu_fixtures import (
    build_fault_fmu,
    build_pythonfmu_crane,
    model_exchange_only,
    with_escaping_member,
    without_state_support,
)

H = 0.0025  # [s] communication step of the project FMUs
TRAVEL = {"travel_x": 3.0, "travel_start": 0.2, "travel_max_speed": 1.0,
          "travel_max_acceleration": 0.5}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmus")
    built = {}
    for version in (2, 3):
        built[f"crane{version}"] = build_crane_fmu(folder / f"crane{version}.fmu", version)
        built[f"arm{version}"] = build_arm_fmu(folder / f"arm{version}.fmu", version)
        built[f"fault{version}"] = build_fault_fmu(folder / f"fault{version}.fmu", version)
    built["missing"] = build_fault_fmu(folder / "missing.fmu", 2, drop="l1_dot")
    built["wrong_unit"] = build_fault_fmu(folder / "wrong_unit.fmu", 3,
                                          units={"a_WS_W_x": "m/s"})
    built["model_exchange"] = model_exchange_only(built["fault2"], folder / "me_only.fmu")
    built["escape"] = with_escaping_member(built["crane2"], folder / "escape.fmu")
    built["stateless"] = without_state_support(built["crane3"], folder / "stateless.fmu")
    built["folder"] = folder
    return built


def crane_diagram(block):
    builder = DiagramBuilder()
    builder.AddSystem(block)
    logger = builder.AddSystem(VectorLogSink(2, H))
    builder.Connect(block.GetOutputPort("winch"), logger.get_input_port())
    position = builder.AddSystem(VectorLogSink(3, H))
    builder.Connect(block.GetOutputPort("p_WS_W"), position.get_input_port())
    return builder.Build(), position


@pytest.mark.parametrize("version", [2, 3])
def test_crane_outputs_at_t_are_the_values_at_t(fmus, version):
    """After the update at t_k the output is the crane's position at t_k, not at t_k + h."""
    block = FmuBlock.from_contract(fmus[f"crane{version}"], "crane", parameters=TRAVEL)
    assert block.step_size == H  # from the FMU's DefaultExperiment
    profile = CraneProfile(**TRAVEL)
    simulator = Simulator(block)
    for t in (0.5, 1.0, 2.5):
        simulator.AdvanceTo(t)
        simulator.AdvancePendingEvents()
        p = block.GetOutputPort("p_WS_W").Eval(simulator.get_context())
        np.testing.assert_allclose(p, crane_motion(t, profile)[0:3], atol=1e-12)
        ahead = crane_motion(t + H, profile)[0]
        assert abs(p[0] - ahead) > 1e-6  # the crane moves: one step ahead would differ
    block.close()


@pytest.mark.parametrize("version", [2, 3])
def test_arm_feedthrough_uses_the_input_at_t(fmus, version):
    """The arm's wrench at t uses the platform orientation set at t (gravity tilted in B)."""
    parameters = {"jerk_start": 0.1, "moves_end": 1.0}
    block = FmuBlock.from_contract(fmus[f"arm{version}"], "arm", parameters=parameters)
    angle = 0.3
    q = np.array([np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0])  # tilted about x
    builder = DiagramBuilder()
    builder.AddSystem(block)
    source = builder.AddSystem(ConstantVectorSource(q))
    builder.Connect(source.get_output_port(), block.GetInputPort("q_WB"))
    simulator = Simulator(builder.Build())
    context = block.GetMyContextFromRoot(simulator.get_context())
    reference = ArmParameters(**parameters)
    for t in (0.2, 0.45, 0.9):
        simulator.AdvanceTo(t)
        simulator.AdvancePendingEvents()
        wrench = block.GetOutputPort("arm_wrench_B").Eval(context)
        np.testing.assert_allclose(wrench, arm_outputs(t, q, reference)[:6], rtol=1e-10,
                                   atol=1e-10)
    assert block.GetOutputPort("arm_mass").Eval(context)[0] == pytest.approx(16.0)


@pytest.mark.parametrize("key", ["crane2", "crane3", "stateless"])
def test_same_diagram_twice_gives_identical_logs(fmus, key):
    block = FmuBlock.from_contract(fmus[key], "crane", parameters=TRAVEL)
    assert block.can_save_state == (key != "stateless")
    diagram, logger = crane_diagram(block)
    logs = []
    for _ in range(2):
        simulator = Simulator(diagram)
        simulator.AdvanceTo(3.0)
        logs.append(logger.FindLog(simulator.get_context()).data().copy())
    assert logs[0].shape[1] == 1201
    np.testing.assert_array_equal(logs[0], logs[1])


@pytest.mark.parametrize("version", [2, 3])
def test_cloned_context_rerun_is_identical(fmus, version):
    """Clone the context at t = 1 s, finish the run, rerun the clone: the same samples."""
    block = FmuBlock.from_contract(fmus[f"crane{version}"], "crane", parameters=TRAVEL)
    diagram, logger = crane_diagram(block)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    clone = simulator.get_context().Clone()
    simulator.AdvanceTo(3.0)
    first = logger.FindLog(simulator.get_context())
    rerun = Simulator(diagram, clone)  # (its Initialize logs t = 1 s a second time)
    rerun.AdvanceTo(3.0)
    second = logger.FindLog(rerun.get_context())
    after = first.sample_times() > 1.0
    assert after.sum() == 800
    np.testing.assert_array_equal(first.data()[:, after],
                                  second.data()[:, second.sample_times() > 1.0])


def test_fmu_without_state_support_refuses_a_foreign_context(fmus):
    block = FmuBlock.from_contract(fmus["stateless"], "crane", parameters=TRAVEL)
    diagram, _ = crane_diagram(block)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    clone = simulator.get_context().Clone()
    simulator.AdvanceTo(2.0)
    with pytest.raises(FmuError, match="cannot get and set its state"):
        Simulator(diagram, clone).AdvanceTo(1.5)


@pytest.mark.skipif(importlib.util.find_spec("pythonfmu") is None, reason="needs pythonfmu")
def test_pythonfmu_crane_matches_the_project_crane(fmus):
    """An FMU built by another route (pythonfmu, Python inside) under the crane contract."""
    pycrane = build_pythonfmu_crane(fmus["folder"])
    parameters = {"travel_x": 3.0, "travel_start": 0.2}
    results = []
    for path in (pycrane, fmus["crane2"]):
        block = FmuBlock.from_contract(path, "crane", parameters=parameters, step_size=H)
        diagram, logger = crane_diagram(block)
        simulator = Simulator(diagram)
        simulator.AdvanceTo(4.0)
        results.append(logger.FindLog(simulator.get_context()).data().copy())
        block.close()
    np.testing.assert_allclose(results[0], results[1], atol=1e-12)
    assert results[0][0, -1] == pytest.approx(crane_motion(4.0 - H, CraneProfile(
        **parameters))[0])


def test_model_exchange_only_is_refused(fmus):
    with pytest.raises(FmuError, match="no co-simulation interface") as error:
        FmuBlock.from_contract(fmus["model_exchange"], "crane")
    assert "me_only.fmu" in str(error.value)


def test_missing_variable_is_named(fmus):
    with pytest.raises(FmuError, match="'l1_dot'") as error:
        FmuBlock.from_contract(fmus["missing"], "crane")
    assert "missing.fmu" in str(error.value) and "winch" in str(error.value)


def test_wrong_unit_is_named(fmus):
    with pytest.raises(FmuError, match=r"'a_WS_W_x'.*unit 'm/s'.*needs 'm/s2'") as error:
        FmuBlock.from_contract(fmus["wrong_unit"], "crane")
    assert "wrong_unit.fmu" in str(error.value)


def test_unknown_or_non_parameter_is_refused(fmus):
    with pytest.raises(FmuError, match="'travel_z'.*not found"):
        FmuBlock.from_contract(fmus["crane2"], "crane", parameters={"travel_z": 1.0})
    with pytest.raises(FmuError, match="'l1'.*causality 'output'"):
        FmuBlock.from_contract(fmus["crane2"], "crane", parameters={"l1": 5.0})
    with pytest.raises(FmuError, match="'travel_x' = nan"):
        FmuBlock.from_contract(fmus["crane2"], "crane", parameters={"travel_x": float("nan")})


def test_archive_escaping_the_folder_is_refused(fmus, tmp_path):
    with pytest.raises(FmuError, match=r"'\.\./escaped\.txt'") as error:
        FmuBlock.from_contract(fmus["escape"], "crane")
    assert "escape.fmu" in str(error.value)
    assert not any(Path(fmus["folder"]).parent.glob("escaped.txt"))


def fault_config(path: Path, kind: float, fault_time: float = 0.5) -> ClosedLoopConfig:
    config = ClosedLoopConfig()
    config.simulation.duration = 1.0
    config.crane.source = str(path)
    config.crane.parameters = {"fault_kind": kind, "fault_time": fault_time}
    return config


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("kind, pattern", [(1.0, r"DoStep\(t = 0\.5 s.*returned error"),
                                           (3.0, r"DoStep\(t = 0\.5 s.*returned discard"),
                                           (2.0, r"'a_WS_W_x' is nan at t = 0\.5 s")])
def test_runtime_faults_stop_with_time_fmu_and_variable(fmus, version, kind, pattern):
    closed_loop = build_closed_loop(fault_config(fmus[f"fault{version}"], kind))
    with pytest.raises(SimulationFault, match=pattern) as fault:
        simulate(closed_loop)
    assert f"fault{version}.fmu" in str(fault.value)
    assert fault.value.time == pytest.approx(0.5)
    logs = fault.value.logs  # nothing lost: every sample up to the fault
    assert logs.time[-1] == pytest.approx(0.5)
    assert np.isfinite(logs["state"]).all() and len(logs.time) == 201
    # the broken instance was freed: the same diagram runs again from the start
    with pytest.raises(SimulationFault, match=pattern):
        simulate(closed_loop)


def test_close_terminates_and_deletes_the_extraction(fmus):
    block = FmuBlock.from_contract(fmus["crane2"], "crane")
    folder = block._holder.folder
    assert folder.is_dir()
    block.close()
    assert block.closed and not folder.exists()
    block.close()  # idempotent


def test_context_copies_share_the_immutable_snapshot(fmus):
    block = FmuBlock.from_contract(fmus["crane2"], "crane")
    snapshot = block.CreateDefaultContext().get_abstract_state(0).get_value()
    assert copy.deepcopy(snapshot) is snapshot and snapshot.step == 0
