"""Export the SAM damping controller as a standalone C co-simulation FMU (FMI 2.0 or 3.0).

The FMU needs no Python, no Drake and no licence on the target: C sources (the model core
``fmu/sources/controller`` on the common FMI wrappers ``fmu/sources/common`` that the crane
and the arm use too) compiled at export time for linux64 (and win64 when a MinGW-w64 cross
compiler is installed), plus the sources and their build description so that a tool can
compile them for its own platform. The equations, the output timing and the error rules
are in ``sam_controller.c`` and docs/fmu-controller.md; ``fmu/controller_reference.py`` is
their Python twin.

This module holds the one table of the FMU's variables. From it and the export options it
generates ``modelDescription.xml`` (FMI 2.0 or 3.0), ``sam_controller_config.h`` (the sample
period) and ``sam_model_config.h`` (the common wrappers' variable table: start values,
causalities, instantiation token), so they always agree; the value references are those of
``sam_controller.h``.

    from fmu.export import export_controller_fmu
    export_controller_fmu(Path("sam_controller.fmu"), fmi_version=3)
"""

from __future__ import annotations

import hashlib
import math
import tempfile
import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path

from fmu.controller_reference import ControllerParameters
from fmu.packaging import add_real_variable, build_fmu, real_literal

__all__ = [
    "MODEL_IDENTIFIER",
    "NO_LIMIT",
    "SOURCE_DIR",
    "Variable",
    "controller_config_header",
    "controller_model_config_header",
    "controller_model_description",
    "controller_variables",
    "export_controller_fmu",
    "instantiation_token",
]

MODEL_IDENTIFIER = "sam_damping_controller"
SOURCE_DIR = Path(__file__).resolve().parent / "sources" / "controller"
COMMON_DIR = SOURCE_DIR.parent / "common"
CORE_SOURCES = ("sam_controller.h", "sam_controller.c")
# The common FMI wrappers (fmu/sources/common), shipped under their own names.
WRAPPER_SOURCE = {2: "sam_fmi2.c", 3: "sam_fmi3.c"}
# Value references 51 and 52 are slots of the controller's state, no variables (start time,
# sample count; see sam_controller.h), so the C table has 53 entries.
_SLOT_COUNT = 53
DEFAULT_RATE_HZ = 400.0  # [Hz] the IMU rate of the project's discrete controller

# Start value written for a saturation limit of +inf ("no limit"): some importers cannot
# read INF in XML, and no wrench of this controller comes near it.
NO_LIMIT = 1.0e300  # [N] or [N m]

_FMU_VERSION = "0.1.0"
_PARAMETER_NAMES = ("Kv", "Kw", "l1", "l2", "cutoff_hz", "k_yaw", "d_yaw", "yaw_ref",
                    "max_force", "max_torque", "w_lp_start_x", "w_lp_start_y", "w_lp_start_z")

_UNITS = {
    # name -> SI base-unit exponents (FMI BaseUnit attributes)
    "rad/s": {"rad": 1, "s": -1},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "m": {"m": 1},
    "Hz": {"s": -1},
    "s": {"s": 1},
}


@dataclass(frozen=True)
class Variable:
    """One scalar Float64 variable of the FMU."""

    name: str
    value_reference: int
    causality: str  # input, output, parameter, local, independent
    variability: str  # continuous, discrete, tunable, fixed, constant
    unit: str | None
    description: str
    start: float | None = None  # inputs, parameters, constants

    @property
    def initial(self) -> str | None:
        """'calculated' for outputs and computed locals; the default otherwise."""
        if self.causality in ("output", "local") and self.variability != "constant":
            return "calculated"
        return None


# The outputs' direct dependencies on the inputs (by value reference). Saturation couples the
# force components among themselves and the torque components among themselves.
_W_VRS = (1, 2, 3)
_Q_VRS = (4, 5, 6, 7)
_OUTPUT_DEPENDENCIES = {
    11: (1, 2),
    12: (1, 2),
    13: (),
    14: _W_VRS + _Q_VRS,
    15: _W_VRS + _Q_VRS,
    16: _W_VRS + _Q_VRS,
}


def controller_variables(parameters: ControllerParameters, sample_period: float,
                         fmi_version: int) -> list[Variable]:
    """The FMU's variables in model-description order, start values from ``parameters``."""
    p = parameters
    limit = {name: (NO_LIMIT if math.isinf(getattr(p, name)) else float(getattr(p, name)))
             for name in ("max_force", "max_torque")}
    variables = []
    if fmi_version == 3:
        variables.append(Variable("time", 0, "independent", "continuous", "s",
                                  "Simulation time"))
    variables += [
        Variable("w_WB_B_x", 1, "input", "continuous", "rad/s",
                 "Platform angular velocity w_WB_B, x component in platform frame B (IMU)", 0.0),
        Variable("w_WB_B_y", 2, "input", "continuous", "rad/s",
                 "Platform angular velocity w_WB_B, y component in platform frame B (IMU)", 0.0),
        Variable("w_WB_B_z", 3, "input", "continuous", "rad/s",
                 "Platform angular velocity w_WB_B, z component in platform frame B (IMU)", 0.0),
        Variable("q_WB_w", 4, "input", "continuous", None,
                 "Platform orientation quaternion q_WB, scalar part (IMU/AHRS)", 1.0),
        Variable("q_WB_x", 5, "input", "continuous", None,
                 "Platform orientation quaternion q_WB, x component", 0.0),
        Variable("q_WB_y", 6, "input", "continuous", None,
                 "Platform orientation quaternion q_WB, y component", 0.0),
        Variable("q_WB_z", 7, "input", "continuous", None,
                 "Platform orientation quaternion q_WB, z component", 0.0),
        Variable("F_x", 11, "output", "discrete", "N",
                 "Damping force at the platform, x in frame B: +Kv (l2 w_y + l1 w_lp_y)"),
        Variable("F_y", 12, "output", "discrete", "N",
                 "Damping force at the platform, y in frame B: -Kv (l2 w_x + l1 w_lp_x)"),
        Variable("F_z", 13, "output", "discrete", "N",
                 "Force at the platform, z in frame B: 0 (vertical force is not used)"),
        Variable("T_x", 14, "output", "discrete", "N.m",
                 "Damping torque on the platform, x in frame B: -Kw w_x"),
        Variable("T_y", 15, "output", "discrete", "N.m",
                 "Damping torque on the platform, y in frame B: -Kw w_y"),
        Variable("T_z", 16, "output", "discrete", "N.m",
                 "Yaw-hold torque, z in frame B: -k_yaw wrap(yaw - yaw_ref) - d_yaw w_z"),
        Variable("Kv", 21, "parameter", "tunable", "N.s/m",
                 "Velocity damping gain (>= 0)", p.Kv),
        Variable("Kw", 22, "parameter", "tunable", "N.m.s/rad",
                 "Angular-rate damping gain (>= 0)", p.Kw),
        Variable("l1", 23, "parameter", "tunable", "m",
                 "Crane chain length, suspension point to hook (>= 0)", p.l1),
        Variable("l2", 24, "parameter", "tunable", "m",
                 "Hook to platform centre of mass (>= 0)", p.l2),
        Variable("cutoff_hz", 25, "parameter", "tunable", "Hz",
                 "Low-pass cut-off nu_c = 1/(2 pi tau), 0 < nu_c <= 1/(2h)", p.cutoff_hz),
        Variable("k_yaw", 26, "parameter", "tunable", "N.m/rad",
                 "Yaw hold stiffness (>= 0)", p.k_yaw),
        Variable("d_yaw", 27, "parameter", "tunable", "N.m.s/rad",
                 "Yaw hold damping (>= 0)", p.d_yaw),
        Variable("yaw_ref", 28, "parameter", "tunable", "rad", "Yaw set point", p.yaw_ref),
        Variable("max_force", 29, "parameter", "tunable", "N",
                 f"Saturation of |F| (> 0; {NO_LIMIT:g} or inf: no limit)", limit["max_force"]),
        Variable("max_torque", 30, "parameter", "tunable", "N.m",
                 f"Saturation of |T| (> 0; {NO_LIMIT:g} or inf: no limit)",
                 limit["max_torque"]),
        Variable("w_lp_start_x", 31, "parameter", "fixed", "rad/s",
                 "Initial low-pass filter state, x", p.w_lp_start_x),
        Variable("w_lp_start_y", 32, "parameter", "fixed", "rad/s",
                 "Initial low-pass filter state, y", p.w_lp_start_y),
        Variable("w_lp_start_z", 33, "parameter", "fixed", "rad/s",
                 "Initial low-pass filter state, z", p.w_lp_start_z),
        Variable("w_lp_x", 41, "local", "discrete", "rad/s",
                 "Low-pass filtered angular velocity (filter state), x"),
        Variable("w_lp_y", 42, "local", "discrete", "rad/s",
                 "Low-pass filtered angular velocity (filter state), y"),
        Variable("w_lp_z", 43, "local", "discrete", "rad/s",
                 "Low-pass filtered angular velocity (filter state), z"),
        Variable("yaw", 44, "local", "discrete", "rad",
                 "Measured yaw atan2(2 (qw qz + qx qy), 1 - 2 (qy^2 + qz^2))"),
        Variable("sample_period", 50, "local", "constant", "s",
                 "Sample period h of the controller (fixed at export)", sample_period),
    ]
    return variables


def instantiation_token(parameters: ControllerParameters, sample_period: float,
                        fmi_version: int) -> str:
    """A GUID determined by the sources, the sample period, the start values and the version."""
    digest = hashlib.sha256()
    for path in (*(SOURCE_DIR / name for name in CORE_SOURCES),
                 COMMON_DIR / "sam_model.h", COMMON_DIR / "sam_wrapper.h",
                 COMMON_DIR / WRAPPER_SOURCE[fmi_version]):
        digest.update(path.read_bytes())
    digest.update(repr((fmi_version, sample_period, sorted(parameters.as_dict().items()),
                        _FMU_VERSION)).encode())
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, digest.hexdigest())) + "}"


def controller_model_description(parameters: ControllerParameters, rate_hz: float,
                                 fmi_version: int) -> str:
    """modelDescription.xml text of the controller FMU for FMI 2.0 or 3.0."""
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version = {fmi_version!r}: expected 2 or 3")
    h = _sample_period(rate_hz)
    parameters.validate(h)
    variables = controller_variables(parameters, h, fmi_version)
    token = instantiation_token(parameters, h, fmi_version)
    description = ("SAM oscillation damping: IMU-only damping law with low-pass filter and yaw "
                   f"hold, discrete at {rate_hz:g} Hz (h = {h!r} s)")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0" if fmi_version == 2 else "3.0",
        "modelName": MODEL_IDENTIFIER,
        ("guid" if fmi_version == 2 else "instantiationToken"): token,
        "description": description,
        "version": _FMU_VERSION,
        "generationTool": "sam-damping fmu.export",
        "variableNamingConvention": "flat",
    })
    if fmi_version == 2:
        root.set("numberOfEventIndicators", "0")
        ET.SubElement(root, "CoSimulation", {
            "modelIdentifier": MODEL_IDENTIFIER,
            "canHandleVariableCommunicationStepSize": "false",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "false",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false",
        })
    else:
        ET.SubElement(root, "CoSimulation", {
            "modelIdentifier": MODEL_IDENTIFIER,
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canGetAndSetFMUState": "true",
            "canSerializeFMUState": "true",
            "providesDirectionalDerivatives": "false",
            "providesAdjointDerivatives": "false",
            "canHandleVariableCommunicationStepSize": "false",
            "fixedInternalStepSize": real_literal(h),
            "maxOutputDerivativeOrder": "0",
            "hasEventMode": "false",
            "providesIntermediateUpdate": "false",
            "canReturnEarlyAfterIntermediateUpdate": "false",
        })
    units = ET.SubElement(root, "UnitDefinitions")
    used_units = sorted({v.unit for v in variables if v.unit})
    for unit_name in used_units:
        unit = ET.SubElement(units, "Unit", name=unit_name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in _UNITS[unit_name].items()})
    categories = ET.SubElement(root, "LogCategories")
    ET.SubElement(categories, "Category", name="logEvents",
                  description="Initialisation messages (only with logging on)")
    ET.SubElement(categories, "Category", name="logStatusError",
                  description="Rejected values and calls, always reported")
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime="10.0",
                  stepSize=real_literal(h))
    model_variables = ET.SubElement(root, "ModelVariables")
    for variable in variables:
        attributes = {"name": variable.name, "valueReference": str(variable.value_reference),
                      "description": variable.description, "causality": variable.causality,
                      "variability": variable.variability}
        if variable.initial:
            attributes["initial"] = variable.initial
        type_attributes = {}
        if variable.unit:
            type_attributes["unit"] = variable.unit
        if variable.start is not None:
            type_attributes["start"] = real_literal(variable.start)
        add_real_variable(model_variables, attributes, type_attributes, fmi_version)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in variables if v.causality == "output"]
    if fmi_version == 2:
        index = {v.value_reference: i + 1 for i, v in enumerate(variables)}  # 1-based
        outputs_element = ET.SubElement(structure, "Outputs")
        for v in outputs:
            dependencies = " ".join(str(index[vr]) for vr in _OUTPUT_DEPENDENCIES[
                v.value_reference])
            ET.SubElement(outputs_element, "Unknown", index=str(index[v.value_reference]),
                          dependencies=dependencies)
        initial = ET.SubElement(structure, "InitialUnknowns")
        for v in outputs:
            ET.SubElement(initial, "Unknown", index=str(index[v.value_reference]))
    else:
        for v in outputs:
            dependencies = " ".join(map(str, _OUTPUT_DEPENDENCIES[v.value_reference]))
            ET.SubElement(structure, "Output", valueReference=str(v.value_reference),
                          dependencies=dependencies)
        for v in outputs:
            ET.SubElement(structure, "InitialUnknown", valueReference=str(v.value_reference))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def controller_config_header(parameters: ControllerParameters, rate_hz: float,
                             fmi_version: int) -> str:
    """``sam_controller_config.h``: the sample period for the controller core."""
    h = _sample_period(rate_hz)
    parameters.validate(h)
    lines = [
        "/* Generated by fmu/export.py for this FMU: do not edit (re-export instead). */",
        "#ifndef SAM_CONTROLLER_CONFIG_H",
        "#define SAM_CONTROLLER_CONFIG_H",
        "",
        f"/* sample period h [s] = 1 / {rate_hz!r} Hz */",
        f"#define SAM_CONTROLLER_SAMPLE_PERIOD {real_literal(h)}",
        "",
        "#endif /* SAM_CONTROLLER_CONFIG_H */",
        "",
    ]
    return "\n".join(lines)


def _causality_code(variable: Variable) -> str:
    if variable.causality == "parameter":
        return ("SAM_CAUSALITY_FIXED_PARAMETER" if variable.variability == "fixed"
                else "SAM_CAUSALITY_PARAMETER")
    if variable.causality == "local":
        return ("SAM_CAUSALITY_CONSTANT" if variable.variability == "constant"
                else "SAM_CAUSALITY_LOCAL")
    return "SAM_CAUSALITY_" + variable.causality.upper()


def controller_model_config_header(parameters: ControllerParameters, rate_hz: float,
                                   fmi_version: int) -> str:
    """``sam_model_config.h``: the common wrappers' table, indexed by value reference.

    Entries that are no variable of this FMU version (and the state slots) are
    SAM_CAUSALITY_NONE; the filter state starts at w_lp_start.
    """
    h = _sample_period(rate_hz)
    parameters.validate(h)
    variables = controller_variables(parameters, h, fmi_version)
    by_vr = {v.value_reference: v for v in variables}
    start = {v.name: v.start for v in variables}
    for axis in "xyz":
        start[f"w_lp_{axis}"] = start[f"w_lp_start_{axis}"]
    starts, causalities = [], []
    for vr in range(_SLOT_COUNT):
        v = by_vr.get(vr)
        value = start.get(v.name) if v is not None else None
        starts.append(real_literal(value if value is not None else 0.0))
        causalities.append(_causality_code(v) if v is not None else "SAM_CAUSALITY_NONE")
    lines = [
        f"/* Generated by fmu/export.py for {MODEL_IDENTIFIER}: do not edit (re-export). */",
        "#ifndef SAM_MODEL_CONFIG_H",
        "#define SAM_MODEL_CONFIG_H",
        "",
        f'#define SAM_MODEL_NAME "{MODEL_IDENTIFIER}"',
        f'#define SAM_MODEL_INSTANTIATION_TOKEN "{instantiation_token(parameters, h, fmi_version)}"',  # noqa: E501
        f"#define SAM_MODEL_VARIABLE_COUNT {_SLOT_COUNT}",
        f"#define SAM_MODEL_START_VALUES {{{', '.join(starts)}}}",
        f"#define SAM_MODEL_CAUSALITIES {{{', '.join(causalities)}}}",
        "/* the controller checks every value and runs the n samples of a step itself */",
        "#define SAM_MODEL_CHECKS_VALUES 1",
        "#define SAM_MODEL_OWNS_TIME 1",
        "",
        "#endif /* SAM_MODEL_CONFIG_H */",
        "",
    ]
    return "\n".join(lines)


def export_controller_fmu(
    out: Path,
    fmi_version: int = 2,
    parameters: ControllerParameters | None = None,
    rate_hz: float = DEFAULT_RATE_HZ,
    windows: bool | None = None,
) -> Path:
    """Build the controller FMU into ``out`` (a .fmu file) and return its path.

    ``parameters`` are the start values (default: ControllerParameters()); ``rate_hz`` fixes
    the sample period h = 1 / rate_hz; ``windows`` as in fmu.packaging.build_fmu (None: a
    win64 binary too when a MinGW-w64 cross compiler is installed).
    """
    parameters = replace(parameters) if parameters is not None else ControllerParameters()
    model_description = controller_model_description(parameters, rate_hz, fmi_version)
    with tempfile.TemporaryDirectory(prefix="sam-controller-") as folder:
        folder = Path(folder)
        config = folder / "sam_controller_config.h"
        config.write_text(controller_config_header(parameters, rate_hz, fmi_version))
        model_config = folder / "sam_model_config.h"
        model_config.write_text(controller_model_config_header(parameters, rate_hz, fmi_version))
        sources = [SOURCE_DIR / name for name in CORE_SOURCES]
        sources += [COMMON_DIR / "sam_model.h", COMMON_DIR / "sam_wrapper.h",
                    COMMON_DIR / WRAPPER_SOURCE[fmi_version], config, model_config]
        return build_fmu(MODEL_IDENTIFIER, sources, model_description, fmi_version, Path(out),
                         windows=windows)


def _sample_period(rate_hz: float) -> float:
    if not (isinstance(rate_hz, int | float) and math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"rate_hz = {rate_hz!r} is not allowed: it must be > 0")
    return 1.0 / float(rate_hz)
