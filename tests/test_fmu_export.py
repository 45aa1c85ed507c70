"""The exported damping-controller FMU is the project's controller and a valid FMU.

Each FMU is compiled from source into a temporary folder by the fixture (nothing built is
committed) and driven through fmpy's low-level FMI 2.0 / 3.0 classes, sample by sample:
set the inputs of t_k, read the outputs (u[k]), doStep(t_k, h), read the outputs again.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmu.controller_reference import (
    ControllerParameters,
    controller_output,
    example_inputs,
    simulate,
    wrap_angle,
    yaw_from_quaternion,
)
from fmu.export import MODEL_IDENTIFIER, export_controller_fmu
from fmu.packaging import FmuBuildError, build_fmu, fmi_function_names, missing_exports

H = 1.0 / 400.0  # [s] default sample period
INPUTS = ["w_WB_B_x", "w_WB_B_y", "w_WB_B_z", "q_WB_w", "q_WB_x", "q_WB_y", "q_WB_z"]
OUTPUTS = ["F_x", "F_y", "F_z", "T_x", "T_y", "T_z"]
N_SAMPLES = 2000  # 5 s at 400 Hz

# Close to machine precision: the C code and the reference do the same IEEE operations with
# the same libm, so they agree to the last bit; the bound leaves room for a libm difference.
ATOL = 1e-12  # [N] or [N m], on outputs of order 10..300


def test_parameters() -> ControllerParameters:
    """Non-default values for every parameter, with saturation limits that are sometimes hit."""
    return ControllerParameters(Kv=137.5, Kw=61.25, l1=5.5, l2=2.05, cutoff_hz=0.52, k_yaw=85.0,
                                d_yaw=41.0, yaw_ref=2.9, max_force=230.0, max_torque=220.0,
                                w_lp_start_x=0.01, w_lp_start_y=-0.02, w_lp_start_z=0.005)


test_parameters.__test__ = False  # a factory, not a test


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[int, Path]:
    folder = tmp_path_factory.mktemp("fmus")
    return {version: export_controller_fmu(folder / f"controller_fmi{version}.fmu",
                                           fmi_version=version)
            for version in (2, 3)}


@pytest.fixture(scope="module")
def recorded():
    return example_inputs(N_SAMPLES, H, seed=7)


class FmuDriver:
    """One FMU instance through fmpy, by variable name, with its log messages collected."""

    def __init__(self, path: Path, fmi_version: int, instance_name: str = "controller"):
        from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
        from fmpy.fmi3 import FMU3Slave

        self.version = fmi_version
        self.messages: list[str] = []
        md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.unzipdir = extract(str(path))
        kwargs = dict(guid=md.guid, unzipDirectory=self.unzipdir,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name)
        if fmi_version == 2:
            from fmpy.fmi2 import calloc, free
            from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE as Allocate
            from fmpy.fmi2 import fmi2CallbackFreeMemoryTYPE as Free
            from fmpy.logging import addLoggerProxy

            def logger(environment, name, status, category, message):
                self.messages.append(message.decode())

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(logger)
            callbacks.allocateMemory = Allocate(calloc)
            callbacks.freeMemory = Free(free)
            addLoggerProxy(ctypes.byref(callbacks))
            self._callbacks = callbacks
            self.fmu = FMU2Slave(**kwargs)
            self.fmu.instantiate(callbacks=callbacks)
        else:
            def log_message(environment, status, category, message):
                self.messages.append(message.decode())

            self.fmu = FMU3Slave(**kwargs)
            self.fmu.instantiate(logMessage=log_message)
        self.time = 0.0

    def initialize(self, parameters: dict[str, float] | None = None, start_time: float = 0.0):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=start_time)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start_time)
        if parameters:
            self.set(parameters)
        self.fmu.exitInitializationMode()
        self.time = start_time

    def set(self, values: dict[str, float]):
        refs = [self.vr[name] for name in values]
        data = [float(value) for value in values.values()]
        if self.version == 2:
            self.fmu.setReal(refs, data)
        else:
            self.fmu.setFloat64(refs, data)

    def get(self, names: list[str]) -> np.ndarray:
        refs = [self.vr[name] for name in names]
        values = self.fmu.getReal(refs) if self.version == 2 else self.fmu.getFloat64(refs)
        return np.array(values)

    def do_step(self, step: float = H):
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=step)
        self.time += step

    def run(self, w: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Outputs after setting the inputs of each t_k (u) and after each step (u_after)."""
        n = w.shape[0]
        u, u_after = np.empty((n, 6)), np.empty((n, 6))
        for k in range(n):
            self.set(dict(zip(INPUTS, [*w[k], *q[k]], strict=True)))
            u[k] = self.get(OUTPUTS)
            self.do_step()
            u_after[k] = self.get(OUTPUTS)
        return u, u_after

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def _parameter_values(p: ControllerParameters) -> dict[str, float]:
    return p.as_dict()


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_fmu_outputs_equal_reference_on_recorded_inputs(fmus, recorded, fmi_version):
    """Every output sample of the compiled FMU equals the Python reference (yaw wrap and
    saturation included), both right after the inputs are set and after each step."""
    w, q = recorded
    p = test_parameters()
    reference = simulate(p, H, w, q)
    driver = FmuDriver(fmus[fmi_version], fmi_version)
    driver.initialize(_parameter_values(p))
    u, u_after = driver.run(w, q)
    lowpass = driver.get(["w_lp_x", "w_lp_y", "w_lp_z"])
    driver.close()

    np.testing.assert_allclose(u, reference.u, rtol=0, atol=ATOL)
    np.testing.assert_allclose(u_after, reference.u_after_step, rtol=0, atol=ATOL)
    np.testing.assert_allclose(lowpass, reference.x[-1], rtol=0, atol=1e-15)

    # the sequence exercises what it claims: the yaw error wraps, both limits bind
    errors = [wrap_angle(yaw_from_quaternion(*qk) - p.yaw_ref) for qk in q]
    assert np.any(np.abs(np.diff(errors)) > math.pi), "yaw error never wrapped"
    force_norm = np.linalg.norm(u[:, :3], axis=1)
    torque_norm = np.linalg.norm(u[:, 3:], axis=1)
    assert np.any(np.isclose(force_norm, p.max_force, rtol=1e-12)), "force limit never hit"
    assert np.any(force_norm < 0.9 * p.max_force), "force always saturated"
    assert np.any(np.isclose(torque_norm, p.max_torque, rtol=1e-12)), "torque limit never hit"
    assert np.any(torque_norm < 0.9 * p.max_torque), "torque always saturated"


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_fmu_with_default_start_values_equals_reference_defaults(fmus, recorded, fmi_version):
    """Without any parameter set by the importer the FMU runs the reference's defaults."""
    w, q = (array[:400] for array in recorded)
    reference = simulate(ControllerParameters(), H, w, q)
    driver = FmuDriver(fmus[fmi_version], fmi_version)
    driver.initialize()
    u, _ = driver.run(w, q)
    driver.close()
    np.testing.assert_allclose(u, reference.u, rtol=0, atol=ATOL)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_outputs_are_valid_at_initialisation(fmus, fmi_version):
    """Outputs read in initialization mode are the law applied to the inputs set there and
    the initial filter state w_lp_start."""
    p = test_parameters()
    driver = FmuDriver(fmus[fmi_version], fmi_version)
    if fmi_version == 2:
        driver.fmu.setupExperiment(startTime=0.0)
        driver.fmu.enterInitializationMode()
    else:
        driver.fmu.enterInitializationMode(startTime=0.0)
    driver.set(_parameter_values(p))
    w, q = [0.05, -0.08, 0.02], [0.9, 0.0, 0.0, 0.43]
    driver.set(dict(zip(INPUTS, w + q, strict=True)))
    in_init = driver.get(OUTPUTS)
    driver.fmu.exitInitializationMode()
    after_init = driver.get(OUTPUTS)
    driver.close()
    expected = controller_output(p, w, q, [p.w_lp_start_x, p.w_lp_start_y, p.w_lp_start_z])
    np.testing.assert_array_equal(in_init, expected)
    np.testing.assert_array_equal(after_init, expected)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_fmpy_validation_reports_no_problem(fmus, fmi_version):
    assert validate_fmu(str(fmus[fmi_version])) == []


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_fmpy_validate_command_reports_no_problem(fmus, fmi_version):
    """The `fmpy validate` command line (what an integrator runs) is satisfied too."""
    command = [sys.executable, "-m", "fmpy", "validate", str(fmus[fmi_version])]
    result = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "no problems found" in result.stdout.lower(), result.stdout


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_model_description_reports_sample_period_and_initial_unknowns(fmus, fmi_version):
    md = read_model_description(str(fmus[fmi_version]))
    assert float(md.defaultExperiment.stepSize) == H
    variables = {v.name: v for v in md.modelVariables}
    assert float(variables["sample_period"].start) == H
    outputs = sorted(u.variable.name for u in md.outputs)
    assert outputs == sorted(OUTPUTS)
    assert sorted(u.variable.name for u in md.initialUnknowns) == sorted(OUTPUTS)
    dependencies = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert dependencies["F_x"] == ["w_WB_B_x", "w_WB_B_y"]
    assert dependencies["F_z"] == []
    assert dependencies["T_z"] == sorted(INPUTS)
    for name in ("Kv", "Kw", "l1", "l2", "cutoff_hz", "k_yaw", "d_yaw", "yaw_ref",
                 "max_force", "max_torque"):
        assert variables[name].causality == "parameter"
        assert variables[name].variability == "tunable"
    assert md.coSimulation.canGetAndSetFMUstate
    assert md.coSimulation.canSerializeFMUstate
    assert not md.coSimulation.canBeInstantiatedOnlyOncePerProcess
    if fmi_version == 3:
        assert float(md.coSimulation.fixedInternalStepSize) == H


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_archive_holds_sources_build_description_and_binaries(fmus, fmi_version):
    names = set(zipfile.ZipFile(fmus[fmi_version]).namelist())
    platform = "linux64" if fmi_version == 2 else "x86_64-linux"
    assert f"binaries/{platform}/{MODEL_IDENTIFIER}.so" in names
    assert {"sources/sam_controller.c", "sources/sam_controller.h",
            "sources/sam_controller_config.h", "sources/sam_model.h", "sources/sam_wrapper.h",
            "sources/sam_model_config.h", f"sources/sam_fmi{fmi_version}.c"} <= names
    if fmi_version == 3:
        assert "sources/buildDescription.xml" in names
    # FMI 2: <SourceFiles> of the model description; FMI 3: the build description
    md = read_model_description(str(fmus[fmi_version]))
    sources = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert sorted(sources) == ["sam_controller.c", f"sam_fmi{fmi_version}.c"]


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_sources_in_archive_compile_alone_and_export_every_fmi_function(fmus, fmi_version,
                                                                        tmp_path):
    """A tool can rebuild the FMU from its sources/ with a bare C compiler, nothing else."""
    with zipfile.ZipFile(fmus[fmi_version]) as archive:
        archive.extractall(tmp_path)
    sources = sorted(str(p) for p in (tmp_path / "sources").glob("*.c"))
    library = tmp_path / "rebuilt.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror",
                    "-I", str(tmp_path / "sources"), "-o", str(library), *sources, "-lm"],
                   check=True, capture_output=True, text=True)
    assert missing_exports(library, fmi_version) == []
    platform = "linux64" if fmi_version == 2 else "x86_64-linux"
    shipped = tmp_path / "binaries" / platform / f"{MODEL_IDENTIFIER}.so"
    assert missing_exports(shipped, fmi_version) == []
    assert len(fmi_function_names(fmi_version)) == (44 if fmi_version == 2 else 75)


@pytest.mark.skipif(shutil.which("x86_64-w64-mingw32-gcc") is None,
                    reason="no MinGW-w64 cross compiler installed")
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_win64_binary_when_cross_compiler_is_installed(fmus, fmi_version):
    platform = "win64" if fmi_version == 2 else "x86_64-windows"
    with zipfile.ZipFile(fmus[fmi_version]) as archive:
        dll = archive.read(f"binaries/{platform}/{MODEL_IDENTIFIER}.dll")
    assert dll[:2] == b"MZ"  # a PE image
    for name in fmi_function_names(fmi_version):
        assert name.encode() in dll  # in its export table


BAD_VALUES = [
    ("Kv", -1.0, "Kv"),
    ("Kw", -0.5, "Kw"),
    ("cutoff_hz", 250.0, "Nyquist"),  # above 1/(2h) = 200 Hz
    ("cutoff_hz", 0.0, "cutoff_hz"),
    ("max_force", 0.0, "max_force"),
    ("l1", math.nan, "l1"),
    ("w_WB_B_x", math.nan, "w_WB_B_x"),
    ("q_WB_z", math.inf, "q_WB_z"),
]


@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize(("name", "value", "text"), BAD_VALUES)
def test_bad_values_give_error_status_with_message_and_are_not_applied(
        fmus, recorded, fmi_version, name, value, text):
    w, q = (array[:50] for array in recorded)
    driver = FmuDriver(fmus[fmi_version], fmi_version)
    driver.initialize()
    driver.run(w[:20], q[:20])
    before = driver.get([name])
    with pytest.raises(FMICallException, match="error"):
        driver.set({name: value})
    assert any(text in message for message in driver.messages), driver.messages
    assert driver.get([name])[0] == before[0] or (math.isnan(value) and not math.isnan(before[0]))
    u, _ = driver.run(w[20:], q[20:])  # still the reference controller afterwards
    driver.close()
    reference = simulate(ControllerParameters(), H, w, q)
    np.testing.assert_allclose(u, reference.u[20:], rtol=0, atol=ATOL)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_cutoff_at_nyquist_is_accepted(fmus, fmi_version):
    driver = FmuDriver(fmus[fmi_version], fmi_version)
    driver.initialize({"cutoff_hz": 200.0})
    assert driver.get(["cutoff_hz"])[0] == 200.0
    driver.close()


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_step_size_must_be_a_multiple_of_the_sample_period(fmus, recorded, fmi_version):
    """doStep over n h runs n samples with the inputs held; other step sizes are errors."""
    w, q = recorded
    driver = FmuDriver(fmus[fmi_version], fmi_version)
    driver.initialize()
    with pytest.raises(FMICallException):
        driver.do_step(1.5 * H)
    assert any("multiple" in message for message in driver.messages)
    driver.time = 0.0
    driver.set(dict(zip(INPUTS, [*w[0], *q[0]], strict=True)))
    driver.do_step(3 * H)
    after = driver.get(OUTPUTS)
    lowpass = driver.get(["w_lp_x", "w_lp_y", "w_lp_z"])
    driver.close()
    held = simulate(ControllerParameters(), H, np.repeat(w[:1], 3, axis=0),
                    np.repeat(q[:1], 3, axis=0))
    np.testing.assert_array_equal(after, held.u_after_step[-1])
    np.testing.assert_array_equal(lowpass, held.x[-1])


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_step_from_a_wrong_time_is_an_error(fmus, fmi_version):
    driver = FmuDriver(fmus[fmi_version], fmi_version)
    driver.initialize()
    driver.do_step()
    driver.time = 10 * H
    with pytest.raises(FMICallException):
        driver.do_step()
    assert any("differs from the FMU's time" in message for message in driver.messages)
    driver.close()


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_state_get_set_and_serialisation_reproduce_outputs(fmus, recorded, fmi_version):
    """Rewinding to a saved state, or to its serialised bytes in another instance, replays
    the same outputs bit for bit."""
    w, q = recorded
    driver = FmuDriver(fmus[fmi_version], fmi_version)
    driver.initialize(_parameter_values(test_parameters()))
    driver.run(w[:500], q[:500])
    fmu = driver.fmu
    get_state = fmu.getFMUstate if fmi_version == 2 else fmu.getFMUState
    set_state = fmu.setFMUstate if fmi_version == 2 else fmu.setFMUState
    serialize = fmu.serializeFMUstate if fmi_version == 2 else fmu.serializeFMUState
    free_state = fmu.freeFMUstate if fmi_version == 2 else fmu.freeFMUState
    state = get_state()
    saved_time = driver.time
    first, first_after = driver.run(w[500:800], q[500:800])
    set_state(state)
    driver.time = saved_time
    again, again_after = driver.run(w[500:800], q[500:800])
    serialized = serialize(state)
    free_state(state)
    driver.close()
    np.testing.assert_array_equal(again, first)
    np.testing.assert_array_equal(again_after, first_after)

    other = FmuDriver(fmus[fmi_version], fmi_version, instance_name="other")
    other.initialize()
    ofmu = other.fmu
    deserialize = ofmu.deSerializeFMUstate if fmi_version == 2 else ofmu.deserializeFMUState
    restored = deserialize(serialized)
    (ofmu.setFMUstate if fmi_version == 2 else ofmu.setFMUState)(restored)
    other.time = saved_time
    replay, _ = other.run(w[500:800], q[500:800])
    (ofmu.freeFMUstate if fmi_version == 2 else ofmu.freeFMUState)(restored)
    with pytest.raises(FMICallException):
        deserialize(bytes(serialized)[:-8])
    assert any("serialized state" in message for message in other.messages)
    other.close()
    np.testing.assert_array_equal(replay, first)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_two_instances_in_one_process_are_independent(fmus, recorded, fmi_version):
    w, q = (array[:600] for array in recorded)
    p_a, p_b = ControllerParameters(), test_parameters()
    a = FmuDriver(fmus[fmi_version], fmi_version, instance_name="a")
    b = FmuDriver(fmus[fmi_version], fmi_version, instance_name="b")
    a.initialize()
    b.initialize(_parameter_values(p_b))
    u_a, u_b = np.empty((600, 6)), np.empty((600, 6))
    w_b = w[::-1].copy()  # b sees other inputs, interleaved sample by sample
    q_b = q[::-1].copy()
    for k in range(600):
        a.set(dict(zip(INPUTS, [*w[k], *q[k]], strict=True)))
        b.set(dict(zip(INPUTS, [*w_b[k], *q_b[k]], strict=True)))
        u_a[k], u_b[k] = a.get(OUTPUTS), b.get(OUTPUTS)
        a.do_step()
        b.do_step()
    a.close()
    b.close()
    np.testing.assert_allclose(u_a, simulate(p_a, H, w, q).u, rtol=0, atol=ATOL)
    np.testing.assert_allclose(u_b, simulate(p_b, H, w_b, q_b).u, rtol=0, atol=ATOL)


def test_other_rate_reports_its_period_and_rejects_cutoff_above_its_nyquist(tmp_path):
    path = export_controller_fmu(tmp_path / "c100.fmu", fmi_version=3, rate_hz=100.0,
                                 windows=False)
    md = read_model_description(str(path))
    assert float(md.defaultExperiment.stepSize) == 0.01
    driver = FmuDriver(path, 3)
    driver.initialize()
    with pytest.raises(FMICallException):
        driver.set({"cutoff_hz": 60.0})  # Nyquist is 50 Hz at 100 Hz
    with pytest.raises(FMICallException):
        driver.do_step(H)  # 1/400 s is not a multiple of 1/100 s
    driver.time = 0.0
    driver.do_step(0.01)
    driver.close()


def test_export_rejects_bad_parameters_before_compiling(tmp_path):
    with pytest.raises(ValueError, match="Kv"):
        export_controller_fmu(tmp_path / "x.fmu", parameters=ControllerParameters(Kv=-1.0))
    with pytest.raises(ValueError, match="Nyquist"):
        export_controller_fmu(tmp_path / "x.fmu", rate_hz=1.0,
                              parameters=ControllerParameters(cutoff_hz=0.9))
    assert not (tmp_path / "x.fmu").exists()


def test_same_export_gives_identical_archive(tmp_path):
    first = export_controller_fmu(tmp_path / "a.fmu", fmi_version=2, windows=False)
    second = export_controller_fmu(tmp_path / "b.fmu", fmi_version=2, windows=False)
    assert first.read_bytes() == second.read_bytes()


def test_build_fmu_checks_the_model_description(tmp_path):
    source = tmp_path / "empty.c"
    source.write_text("int unused;\n")
    xml = ('<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" '
           'guid="{0}"><CoSimulation modelIdentifier="other"/></fmiModelDescription>')
    with pytest.raises(FmuBuildError, match="modelIdentifier"):
        build_fmu("m", [source], xml, 2, tmp_path / "m.fmu")
    with pytest.raises(FmuBuildError, match="fmiVersion"):
        build_fmu("other", [source], xml, 3, tmp_path / "m.fmu")
    with pytest.raises(ValueError, match="C identifier"):
        build_fmu("not-an-id", [source], xml, 2, tmp_path / "m.fmu")
    broken = tmp_path / "broken.c"
    broken.write_text("this is not C\n")
    with pytest.raises(FmuBuildError, match="compiling"):
        build_fmu("other", [broken], xml, 2, tmp_path / "m.fmu", windows=False)
    assert not (tmp_path / "m.fmu").exists()


def test_build_description_lists_sources_and_definitions_and_fits_the_schema(tmp_path):
    from fmpy.model_description import read_build_description

    from fmu.packaging import build_description_xml

    path = tmp_path / "buildDescription.xml"
    path.write_text(build_description_xml("crane", ["crane.c", "common.c"],
                                          {"RATE_HZ": "400", "WITH_LOG": None}))
    (configuration,) = read_build_description(str(path), validate=True)
    assert configuration.modelIdentifier == "crane"
    (file_set,) = configuration.sourceFileSets
    assert file_set.sourceFiles == ["crane.c", "common.c"]
    assert [(d.name, d.value) for d in file_set.preprocessorDefinitions] == [
        ("RATE_HZ", "400"), ("WITH_LOG", None)]
    assert file_set.includeDirectories == ["."]
