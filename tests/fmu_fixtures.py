"""Building the FMUs the tests run: the project's own, faulty ones, one made by pythonfmu.

Nothing built is committed: every FMU is made from source into a pytest temporary folder.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from fmu.project_fmus import ModelVariable, build_model_fmu

FAULT_SOURCE = Path(__file__).resolve().parent / "fmu_faults" / "sam_fault.c"

_CRANE_OUTPUTS = [("p_WS_W_x", "m"), ("p_WS_W_y", "m"), ("p_WS_W_z", "m"),
                  ("v_WS_W_x", "m/s"), ("v_WS_W_y", "m/s"), ("v_WS_W_z", "m/s"),
                  ("a_WS_W_x", "m/s2"), ("a_WS_W_y", "m/s2"), ("a_WS_W_z", "m/s2"),
                  ("l1", "m"), ("l1_dot", "m/s")]


def fault_variables(*, drop: str | None = None, units: dict | None = None):
    rows = [ModelVariable("time", "independent", "s"),
            ModelVariable("accel", "parameter", "m/s2", 0.2),
            ModelVariable("l1_start", "parameter", "m", 6.0),
            ModelVariable("fault_time", "parameter", "s", 1e9),
            ModelVariable("fault_kind", "parameter", "1", 0.0)]
    for name, unit in _CRANE_OUTPUTS:
        if name != drop:
            rows.append(ModelVariable(name, "output", (units or {}).get(name, unit)))
    return rows


def build_fault_fmu(out: Path, fmi_version: int = 2, **table) -> Path:
    """The fault model (tests/fmu_faults/sam_fault.c) with a crane-contract variable table."""
    return build_model_fmu("sam_fault", "test FMU with deliberate faults",
                           fault_variables(**table), [FAULT_SOURCE], out, fmi_version)


def rewrite_model_description(source: Path, out: Path, edit) -> Path:
    """A copy of an FMU whose modelDescription.xml text is replaced by edit(text)."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(out, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info.filename)
            if info.filename == "modelDescription.xml":
                data = edit(data.decode("utf-8")).encode("utf-8")
            zout.writestr(info, data)
    return out


def model_exchange_only(source: Path, out: Path) -> Path:
    """A copy whose model description offers model exchange (valid XML) but no co-simulation."""
    def edit(text):
        root = ET.fromstring(text)
        co_simulation = root.find("CoSimulation")
        position = list(root).index(co_simulation)
        root.remove(co_simulation)
        root.insert(position, ET.Element(
            "ModelExchange", modelIdentifier=co_simulation.get("modelIdentifier")))
        return ET.tostring(root, "unicode")
    return rewrite_model_description(source, out, edit)


def without_state_support(source: Path, out: Path) -> Path:
    """The same FMU declaring that it cannot get, set or serialize its state."""
    def edit(text):
        return (text.replace('canGetAndSetFMUstate="true"', 'canGetAndSetFMUstate="false"')
                .replace('canSerializeFMUstate="true"', 'canSerializeFMUstate="false"')
                .replace('canGetAndSetFMUState="true"', 'canGetAndSetFMUState="false"')
                .replace('canSerializeFMUState="true"', 'canSerializeFMUState="false"'))
    return rewrite_model_description(source, out, edit)


def with_escaping_member(source: Path, out: Path) -> Path:
    """A copy of an FMU with an extra member whose path leaves the extraction folder."""
    shutil.copyfile(source, out)
    with zipfile.ZipFile(out, "a") as archive:
        archive.writestr("../escaped.txt", "this file must never be written")
    return out


PYTHONFMU_CRANE = textwrap.dedent('''
    """A crane-contract FMU made with pythonfmu (a route other than the project's C code).

    The crane profile is drake_systems.crane's (same equations as the project's crane).
    pythonfmu 0.7 cannot declare units, so Real variables get theirs in to_xml below.
    """
    from xml.etree.ElementTree import SubElement

    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

    from drake_systems.crane import CRANE_OUTPUT_NAMES, CraneProfile, crane_motion

    UNITS = {"p": "m", "v": "m/s", "a": "m/s2", "l1": "m", "l1_dot": "m/s"}


    class UnitReal(Real):
        def __init__(self, name, unit, **kwargs):
            super().__init__(name, **kwargs)
            self.unit = unit

        def to_xml(self):
            element = super().to_xml()
            element.find("Real").set("unit", self.unit)
            return element


    class PyCrane(Fmi2Slave):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.travel_x = 0.0
            self.travel_start = 5.0
            self.outputs = [0.0] * 11
            self.register_variable(UnitReal("travel_x", "m", causality=Fmi2Causality.parameter,
                                            variability=Fmi2Variability.tunable))
            self.register_variable(UnitReal("travel_start", "s",
                                            causality=Fmi2Causality.parameter,
                                            variability=Fmi2Variability.tunable))
            for index, name in enumerate(CRANE_OUTPUT_NAMES):
                unit = UNITS[name] if name.startswith("l1") else UNITS[name[0]]
                self.register_variable(UnitReal(
                    name, unit, causality=Fmi2Causality.output,
                    getter=lambda index=index: self.outputs[index]))
            self._update(0.0)

        def _update(self, t):
            profile = CraneProfile(travel_x=self.travel_x, travel_start=self.travel_start)
            self.outputs = [float(x) for x in crane_motion(t, profile)]

        def exit_initialization_mode(self):
            self._update(0.0)

        def do_step(self, current_time, step_size):
            self._update(current_time + step_size)
            return True

        def to_xml(self, model_options=None):
            root = super().to_xml(model_options or {})
            units = root.find("UnitDefinitions")
            if units is None:
                units = SubElement(root, "UnitDefinitions")
                # UnitDefinitions comes right after the CoSimulation element in FMI 2.0
                root.remove(units)
                root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
            for name in ("m", "m/s", "m/s2", "s"):
                SubElement(units, "Unit", name=name)
            return root
''')


def build_pythonfmu_crane(folder: Path) -> Path:
    """Build the pythonfmu crane FMU into `folder` (needs the pythonfmu package)."""
    script = folder / "pycrane.py"
    script.write_text(PYTHONFMU_CRANE)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d",
                    str(folder)], check=True, capture_output=True, text=True)
    return folder / "PyCrane.fmu"
