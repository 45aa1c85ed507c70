"""Importers nobody on the project wrote run the exported FMU and give the reference outputs.

- ecos (PyPI ecospy; needs the Debian package libtbb12): its library through the Python API,
  and its `ecos simulate` command-line host with a scenario file of the recorded inputs,
  for FMI 2.0 and 3.0;
- libcosim (PyPI libcosimpy) for FMI 2.0.

Both are Jacobi-type masters: they set the inputs of t_k, call doStep(t_k, h) and then read
the outputs, so what they record at t_k+1 is the reference's u_after_step[k] =
f(w[k], q[k], x[k+1]) (see docs/fmu-controller.md). The FMU is exported with non-default
start values, so nothing has to be set through an importer-specific parameter mechanism.
Each test skips when its importer is not installed.
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from test_fmu_export import ATOL, INPUTS, OUTPUTS, H, test_parameters

from fmu.controller_reference import example_inputs, simulate
from fmu.export import export_controller_fmu

N_SAMPLES = 2000  # 5 s at 400 Hz
CSV_ATOL = 6e-7  # the ecos CSV writer prints 6 decimals
N_CLI_SAMPLES = 600  # the command-line host applies scenario actions slowly: 1.5 s of inputs


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[int, Path]:
    folder = tmp_path_factory.mktemp("importer_fmus")
    return {version: export_controller_fmu(folder / f"controller_fmi{version}.fmu",
                                           fmi_version=version, parameters=test_parameters(),
                                           windows=False)
            for version in (2, 3)}


@pytest.fixture(scope="module")
def recorded():
    w, q = example_inputs(N_SAMPLES, H, seed=11)
    return w, q, simulate(test_parameters(), H, w, q)


def _ecospy():
    try:
        return pytest.importorskip("ecospy")
    except OSError as error:  # the package is there but libtbb12 is not
        pytest.skip(f"ecospy cannot load its library: {error}")


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_ecos_library_gives_reference_outputs(fmus, recorded, fmi_version):
    ecospy = _ecospy()
    w, q, reference = recorded
    structure = ecospy.EcosSimulationStructure()
    structure.add_model("controller", fmus[fmi_version])
    simulation = ecospy.EcosSimulation(structure=structure, step_size=H)
    simulation.init()
    initial = [simulation.get_real(f"controller::{name}") for name in OUTPUTS]
    u = np.empty((N_SAMPLES, 6))
    for k in range(N_SAMPLES):
        for name, value in zip(INPUTS, [*w[k], *q[k]], strict=True):
            simulation.set_real(f"controller::{name}", float(value))
        simulation.step(1)
        u[k] = [simulation.get_real(f"controller::{name}") for name in OUTPUTS]
    end_time = simulation.get_time()
    simulation.terminate()
    simulation.free()
    structure.free()
    p = test_parameters()
    at_start = simulate(p, H, np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0, 0.0]])).u[0]
    np.testing.assert_allclose(initial, at_start, rtol=0, atol=ATOL)
    np.testing.assert_allclose(u, reference.u_after_step, rtol=0, atol=ATOL)
    assert end_time == pytest.approx(N_SAMPLES * H, abs=1e-9)


def _ecos_command(tmp_path: Path) -> Path:
    ecospy = _ecospy()
    binary = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not binary.is_file():
        pytest.skip("ecospy ships no ecos command-line binary for this platform")
    # the wheel installs it without its run bit: run a copy
    command = tmp_path / "ecos"
    shutil.copyfile(binary, command)
    command.chmod(0o755)
    return command


def _scenario_xml(w: np.ndarray, q: np.ndarray) -> str:
    """ecos scenario: the inputs of t_k applied at t_k (eps h/4), one action per sample."""
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<ecos:Scenario xmlns:ecos="http://github.com/Ecos-platform/ecos" name="recorded">']
    for k in range(w.shape[0]):
        lines.append(f'  <ecos:Action t="{k * H!r}" eps="{H / 4!r}">')
        for name, value in zip(INPUTS, [*w[k], *q[k]], strict=True):
            lines.append(f'    <ecos:Variable id="instance::{name}">'
                         f'<ecos:real value="{float(value)!r}"/></ecos:Variable>')
        lines.append("  </ecos:Action>")
    lines.append("</ecos:Scenario>")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_ecos_command_line_host_gives_reference_outputs(fmus, fmi_version, tmp_path):
    command = _ecos_command(tmp_path)
    n = N_CLI_SAMPLES
    w, q = example_inputs(n, H, seed=13)  # its yaw still turns through the wrap
    reference = simulate(test_parameters(), H, w, q)
    model = tmp_path / "controller.fmu"
    shutil.copyfile(fmus[fmi_version], model)
    scenario = tmp_path / "scenario.xml"
    scenario.write_text(_scenario_xml(w, q))
    result = subprocess.run(
        [str(command), "simulate", "--path", str(model), "--stepSize", repr(H),
         "--stopTime", repr((n + 0.5) * H), "--scenarioConfig", str(scenario), "-l", "warn"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
        env={**os.environ, "LD_LIBRARY_PATH": str(command.parent)})
    assert result.returncode == 0, result.stdout + result.stderr
    rows = list(csv.reader((tmp_path / "controller.csv").open()))
    header = [column.strip() for column in rows[0]]
    table = np.array([[float(value) for value in row] for row in rows[1:]])
    time = table[:, header.index("time")]
    columns = [header.index(f"instance::{name}[REAL]") for name in OUTPUTS]
    # row j is the state at t_j = j h, after the step that used the inputs of t_(j-1)
    steps = np.rint(time / H).astype(int)
    assert list(steps[:n + 1]) == list(range(n + 1))
    recorded_u = table[1:n + 1][:, columns]
    np.testing.assert_allclose(recorded_u, reference.u_after_step, rtol=0, atol=CSV_ATOL)


def test_libcosim_gives_reference_outputs_fmi2(fmus, recorded):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    w, q, reference = recorded
    execution = CosimExecution.from_step_size(round(H * 1e9))  # [ns]
    slave = CosimLocalSlave(fmu_path=str(fmus[2]), instance_name="controller")
    index = execution.add_local_slave(slave)
    variables = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    manipulator = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    execution.add_manipulator(manipulator)
    execution.add_observer(observer)
    input_refs = [variables[name] for name in INPUTS]
    output_refs = [variables[name] for name in OUTPUTS]
    u = np.empty((N_SAMPLES, 6))
    for k in range(N_SAMPLES):
        manipulator.slave_real_values(index, input_refs, [float(v) for v in [*w[k], *q[k]]])
        assert execution.step(1)
        u[k] = observer.last_real_values(index, output_refs)
    assert execution.status().current_time == N_SAMPLES * round(H * 1e9)
    np.testing.assert_allclose(u, reference.u_after_step, rtol=0, atol=ATOL)
