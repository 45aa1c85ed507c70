"""The project's crane and arm FMUs: model descriptions generated from one variable table each,
C sources in fmu/sources/{common,crane,arm}, built with fmu.packaging.build_fmu.

Each FMU's variables are, in value-reference order: ``time`` (0), the parameters (the fields
of `CraneProfile` / `ArmParameters`, whose defaults are the start values), the inputs and the
outputs of its interface contract (fmu/contracts/*.json). From the table this module writes
``modelDescription.xml`` (FMI 2.0 or 3.0) and ``sam_model_config.h`` (value references, start
values, causalities, instantiation token) so the C code and the XML always agree.

    from fmu.project_fmus import build_crane_fmu, build_arm_fmu
    build_crane_fmu(Path("crane.fmu"), fmi_version=3)
"""

from __future__ import annotations

import tempfile
import uuid
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from drake_systems.arm import ARM_PARAMETER_UNITS, ArmParameters
from drake_systems.crane import CRANE_PARAMETER_UNITS, CraneProfile
from fmu.contracts import load_contract
from fmu.packaging import add_real_variable, build_fmu, real_literal

SOURCE_DIR = Path(__file__).resolve().parent / "sources"
COMMON_SOURCES = ("sam_model.h", "sam_wrapper.h")
WRAPPER = {2: "sam_fmi2.c", 3: "sam_fmi3.c"}
DEFAULT_STEP_SIZE = 1.0 / 400.0  # [s] the IMU and controller period of the closed loop
CRANE_IDENTIFIER = "sam_crane"
ARM_IDENTIFIER = "sam_arm"
FMU_VERSION = "0.1.0"

# FMI unit name -> SI base-unit exponents.
UNITS = {
    "s": {"s": 1}, "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "kg": {"kg": 1}, "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2},
    "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1},
}


@dataclass(frozen=True)
class ModelVariable:
    """One Float64 scalar of a project FMU."""

    name: str
    causality: str  # independent, parameter, input, output
    unit: str  # "1": dimensionless (no unit attribute)
    start: float | None = None
    description: str = ""

    @property
    def variability(self) -> str:
        return "fixed" if self.causality == "parameter" else "continuous"


def _contract_rows(contract_name: str, inputs: Mapping[str, Sequence[float]],
                   outputs: Sequence[str]) -> list[ModelVariable]:
    contract = load_contract(contract_name)
    rows = []
    for port in contract.inputs():
        if port.name in inputs:
            starts = inputs[port.name]
            rows += [ModelVariable(name, "input", unit, float(start), port.description)
                     for name, unit, start in zip(port.port_map.variables, port.port_map.units,
                                                  starts, strict=True)]
    for port in contract.outputs():
        if port.name in outputs:
            rows += [ModelVariable(name, "output", unit, None, port.description)
                     for name, unit in zip(port.port_map.variables, port.port_map.units,
                                           strict=True)]
    return rows


def crane_variables(profile: CraneProfile | None = None) -> list[ModelVariable]:
    profile = (profile or CraneProfile()).validate()
    rows = [ModelVariable("time", "independent", "s", None, "simulation time")]
    rows += [ModelVariable(name, "parameter", CRANE_PARAMETER_UNITS[name], getattr(profile, name))
             for name in CraneProfile.names()]
    rows += _contract_rows("crane", {}, ("p_WS_W", "v_WS_W", "a_WS_W", "winch"))
    return rows


def arm_variables(parameters: ArmParameters | None = None) -> list[ModelVariable]:
    parameters = (parameters or ArmParameters()).validate()
    rows = [ModelVariable("time", "independent", "s", None, "simulation time")]
    rows += [ModelVariable(name, "parameter", ARM_PARAMETER_UNITS[name],
                           getattr(parameters, name)) for name in ArmParameters.names()]
    rows += _contract_rows("arm", {"q_WB": (1.0, 0.0, 0.0, 0.0)},
                           ("arm_wrench_B", "arm_mass", "p_BoAcm_B"))
    return rows


def instantiation_token(model_identifier: str, variables: Sequence[ModelVariable],
                        step_size: float) -> str:
    """A GUID that changes whenever the variable table or the step size changes."""
    text = model_identifier + repr(step_size) + "".join(
        f"|{v.name},{v.causality},{v.unit},{v.start!r}" for v in variables)
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "sam-damping:" + text)) + "}"


def model_description_xml(model_identifier: str, description: str,
                          variables: Sequence[ModelVariable], fmi_version: int,
                          step_size: float = DEFAULT_STEP_SIZE, stop_time: float = 60.0,
                          output_dependencies: Sequence[str] = ()) -> str:
    """modelDescription.xml (FMI 2.0 or 3.0) of a project FMU.

    ``output_dependencies``: the input names every output depends on at a communication
    point (direct feedthrough inside the FMU); empty: outputs depend on no input.
    """
    token = instantiation_token(model_identifier, variables, step_size)
    root = ET.Element("fmiModelDescription")
    root.set("fmiVersion", "2.0" if fmi_version == 2 else "3.0")
    root.set("modelName", model_identifier)
    root.set("guid" if fmi_version == 2 else "instantiationToken", token)
    root.set("description", description)
    root.set("version", FMU_VERSION)
    root.set("generationTool", "sam-damping fmu.project_fmus")
    root.set("variableNamingConvention", "flat")
    if fmi_version == 2:
        root.set("numberOfEventIndicators", "0")
    cs = ET.SubElement(root, "CoSimulation", modelIdentifier=model_identifier)
    cs.set("canHandleVariableCommunicationStepSize", "true")
    if fmi_version == 2:
        cs.set("canGetAndSetFMUstate", "true")
        cs.set("canSerializeFMUstate", "true")
        cs.set("canNotUseMemoryManagementFunctions", "false")
    else:
        cs.set("canGetAndSetFMUState", "true")
        cs.set("canSerializeFMUState", "true")
    used_units = sorted({v.unit for v in variables if v.unit != "1"})
    units = ET.SubElement(root, "UnitDefinitions")
    for name in used_units:
        unit = ET.SubElement(units, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=real_literal(stop_time),
                  stepSize=real_literal(step_size))
    model_variables = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        attributes = {"name": v.name, "valueReference": str(vr), "causality": v.causality,
                      "variability": v.variability}
        if v.description:
            attributes["description"] = v.description
        if v.causality == "parameter":
            attributes["initial"] = "exact"
        elif v.causality == "output":
            attributes["initial"] = "calculated"
        typed = {}
        if v.unit != "1":
            typed["unit"] = v.unit
        if v.start is not None:
            typed["start"] = real_literal(v.start)
        add_real_variable(model_variables, attributes, typed, fmi_version)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [vr for vr, v in enumerate(variables) if v.causality == "output"]
    known = [vr for vr, v in enumerate(variables) if v.name in output_dependencies]
    if fmi_version == 2:
        dependencies = " ".join(str(vr + 1) for vr in known)  # FMI 2: 1-based indices
        section = ET.SubElement(structure, "Outputs")
        for vr in outputs:
            ET.SubElement(section, "Unknown", index=str(vr + 1), dependencies=dependencies)
        section = ET.SubElement(structure, "InitialUnknowns")
        for vr in outputs:
            ET.SubElement(section, "Unknown", index=str(vr + 1))
    else:
        dependencies = " ".join(str(vr) for vr in known)
        for vr in outputs:
            ET.SubElement(structure, "Output", valueReference=str(vr),
                          dependencies=dependencies)
        for vr in outputs:
            ET.SubElement(structure, "InitialUnknown", valueReference=str(vr))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


_CAUSALITY_CODES = {"independent": "SAM_CAUSALITY_INDEPENDENT",
                    "parameter": "SAM_CAUSALITY_PARAMETER", "input": "SAM_CAUSALITY_INPUT",
                    "output": "SAM_CAUSALITY_OUTPUT"}


def model_config_header(model_identifier: str, variables: Sequence[ModelVariable],
                        step_size: float = DEFAULT_STEP_SIZE) -> str:
    """sam_model_config.h: the C side of the variable table (see fmu/sources/common)."""
    token = instantiation_token(model_identifier, variables, step_size)
    starts = ", ".join(real_literal(v.start if v.start is not None else 0.0) for v in variables)
    causalities = ", ".join(_CAUSALITY_CODES[v.causality] for v in variables)
    lines = [
        f"/* Generated by fmu/project_fmus.py for {model_identifier}: do not edit. */",
        "#ifndef SAM_MODEL_CONFIG_H",
        "#define SAM_MODEL_CONFIG_H",
        "",
        f'#define SAM_MODEL_NAME "{model_identifier}"',
        f'#define SAM_MODEL_INSTANTIATION_TOKEN "{token}"',
        f"#define SAM_MODEL_VARIABLE_COUNT {len(variables)}",
        f"#define SAM_MODEL_START_VALUES {{{starts}}}",
        f"#define SAM_MODEL_CAUSALITIES {{{causalities}}}",
        "",
    ]
    lines += [f"#define SAM_VR_{v.name} {vr}" for vr, v in enumerate(variables)]
    lines += ["", "#endif /* SAM_MODEL_CONFIG_H */", ""]
    return "\n".join(lines)


def build_model_fmu(model_identifier: str, description: str, variables: Sequence[ModelVariable],
                    model_sources: Sequence[Path], out: Path, fmi_version: int,
                    step_size: float = DEFAULT_STEP_SIZE, output_dependencies: Sequence[str] = (),
                    windows: bool | None = False) -> Path:
    """Generate the model description and config header and build one FMU into ``out``.

    Also used by the tests for their deliberately faulty FMUs (same wrappers, other cores).
    """
    xml = model_description_xml(model_identifier, description, variables, fmi_version,
                                step_size, output_dependencies=output_dependencies)
    with tempfile.TemporaryDirectory(prefix=f"{model_identifier}-") as folder:
        config = Path(folder) / "sam_model_config.h"
        config.write_text(model_config_header(model_identifier, variables, step_size))
        sources = [SOURCE_DIR / "common" / name for name in COMMON_SOURCES]
        sources += [SOURCE_DIR / "common" / WRAPPER[fmi_version], config, *model_sources]
        return build_fmu(model_identifier, sources, xml, fmi_version, Path(out),
                         windows=windows)


CRANE_DESCRIPTION = ("SAM crane: suspension point travel with speed and acceleration limits, "
                     "and a winch paying the chain in and out (interface contract 'crane')")
ARM_DESCRIPTION = ("SAM arm: 7-DoF arm on the platform making jerky point-to-point moves; its "
                   "reaction wrench on the platform from inverse dynamics (contract 'arm')")


def build_crane_fmu(out: Path, fmi_version: int = 2, profile: CraneProfile | None = None,
                    step_size: float = DEFAULT_STEP_SIZE, windows: bool | None = False) -> Path:
    """Build the crane FMU (start values from `profile`) into ``out``."""
    return build_model_fmu(CRANE_IDENTIFIER, CRANE_DESCRIPTION, crane_variables(profile),
                           [SOURCE_DIR / "crane" / "sam_crane.c"], out, fmi_version, step_size,
                           windows=windows)


def build_arm_fmu(out: Path, fmi_version: int = 2, parameters: ArmParameters | None = None,
                  step_size: float = DEFAULT_STEP_SIZE, windows: bool | None = False) -> Path:
    """Build the arm FMU (start values from `parameters`) into ``out``."""
    inputs = ("q_WB_w", "q_WB_x", "q_WB_y", "q_WB_z")
    return build_model_fmu(ARM_IDENTIFIER, ARM_DESCRIPTION, arm_variables(parameters),
                           [SOURCE_DIR / "arm" / "sam_arm.c"], out, fmi_version, step_size,
                           output_dependencies=inputs, windows=windows)
