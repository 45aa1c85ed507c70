"""A Drake LeafSystem that steps one FMI 2.0 or FMI 3.0 co-simulation FMU with fmpy.

Timing (communication step h, start time t0, sample times t_k = t0 + k h): a periodic
unrestricted update at every t_k

    1. sets the FMU inputs to the block's input ports at t_k (held over the step),
    2. reads the FMU outputs: the FMU's values at t_k (after the step that ended at t_k, with
       the inputs of step 1 for an FMU with direct feedthrough), into the output state,
    3. calls doStep(t_k, h).

The output ports are that state, so the block has no direct feedthrough (no algebraic
loop), and the outputs during [t_k, t_k+1) are the FMU's at t_k: never one step ahead.
Before the first update the outputs are the FMU's after initialization.

State: for an FMU that can get, set and serialize its state (canGetAndSetFMUstate and
canSerializeFMUstate), the serialized FMU state after each step is part of the Drake Context
(abstract state), so the same diagram simulated twice, or a cloned context rerun, gives
identical results: the block restores the FMU from the context whenever the live instance
holds another state. An FMU that cannot is reset and re-initialized when a context starts
again from its initial state, and refused (FmuError) for any other context it did not
produce, never stepped on from a stale state.

Checks, each an FmuError naming the FMU file and, where there is one, the variable:
- the archive is extracted once, into a private temporary folder, refusing members whose
  path leaves it (absolute paths, "..", drive letters, backslashes, links);
- the model description is validated by fmpy (schema and model-description checks) before
  anything is loaded;
- an FMU without co-simulation (model exchange only), a port variable that is missing, of
  the wrong type (not FMI 2 Real / FMI 3 Float64 or Float32), causality or unit, a
  parameter that is not a parameter, or a non-finite parameter value, are refused;
- a doStep that returns discard or error, a failed FMI call, and a NaN or Inf output stop
  the simulation (an FmuError raised from the update) with the time, the FMU and the
  variable in the message; the simulator's logs up to that time stay in the context.

The FMU instance is terminated and freed, its library unloaded and its folder deleted by
`close()`, when the block is garbage collected, or at interpreter exit, whichever comes
first; after a failure the broken instance is freed at once and the next simulation gets a
new one.
"""

from __future__ import annotations

import ctypes
import itertools
import math
import shutil
import stat
import tempfile
import weakref
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from fmu.contracts import Contract, PortMap, load_contract

__all__ = ["FmuBlock", "FmuError", "PortMap", "safe_extract"]

_STATUS = ("OK", "warning", "discard", "error", "fatal", "pending")
_TIME_TOLERANCE = 1e-9  # [s] relative to 1 + |t|: how far the context time may be off t_k
_snapshot_keys = itertools.count(1)


class FmuError(RuntimeError):
    """An FMU the block refuses to run, or a failure while running it."""


def _normalize_unit(unit: str | None) -> str:
    if unit in (None, "", "1"):
        return "1"
    return unit.replace(" ", ".").replace("*", ".")


def safe_extract(fmu_path: Path, folder: Path) -> None:
    """Extract the FMU archive into ``folder``, refusing members that would leave it."""
    root = folder.resolve()
    try:
        archive = zipfile.ZipFile(fmu_path)
    except (OSError, zipfile.BadZipFile) as error:
        raise FmuError(f"{fmu_path}: not a readable FMU (zip) archive: {error}") from None
    with archive:
        for info in archive.infolist():
            name = info.filename
            parts = PurePosixPath(name).parts
            mode = info.external_attr >> 16
            if ("\\" in name or name.startswith("/") or ":" in name or ".." in parts
                    or stat.S_ISLNK(mode)):
                raise FmuError(f"{fmu_path}: archive member {name!r} has a path that leaves the "
                               "extraction folder (absolute, '..', drive, backslash or link); "
                               "refusing to extract it")
            target = (root / name).resolve()
            if target != root and root not in target.parents:
                raise FmuError(f"{fmu_path}: archive member {name!r} would be extracted to "
                               f"{target}, outside {root}; refusing to extract it")
        archive.extractall(root)


@dataclass(frozen=True)
class _Snapshot:
    """What the Context holds of the FMU: its time, steps done and (if it can) its state."""

    key: int  # identity of this state (the live instance remembers the key it holds)
    step: int  # communication steps done since initialization
    time: float  # [s] the FMU's time
    blob: bytes | None  # serialized FMU state, or None when the FMU cannot serialize

    def __deepcopy__(self, memo):  # immutable: copies may share it
        return self

    def __copy__(self):
        return self


class _Instance:
    """One fmpy slave (FMI 2 or 3) with fast calls for the per-step path."""

    def __init__(self, path: Path, folder: Path, md, name: str):
        self.path = path
        self.fmi_version = 2 if md.fmiVersion == "2.0" else 3
        self.messages: list[str] = []
        kwargs = dict(guid=md.guid, unzipDirectory=str(folder),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        try:
            if self.fmi_version == 2:
                from fmpy.fmi2 import FMU2Slave
                self.fmu = FMU2Slave(**kwargs)
            else:
                from fmpy.fmi3 import FMU3Slave
                self.fmu = FMU3Slave(**kwargs)
        except Exception as error:  # fmpy raises bare Exceptions for missing libraries
            raise FmuError(f"{path}: cannot load the FMU's shared library: {error}") from None
        self.functions = self.fmu._functions
        self.component = None
        self.initialized = False
        self.state_handle = ctypes.c_void_p()
        self._byte = ctypes.c_char if self.fmi_version == 2 else ctypes.c_uint8  # fmi*Byte
        self._make_logger()

    def _make_logger(self):
        messages = self.messages

        def remember(status, category, message):
            label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
            text = message.decode("utf-8", "replace") if isinstance(message, bytes) else str(
                message)
            messages.append(f"[{label}] {text}")
            del messages[:-20]

        if self.fmi_version == 2:
            from fmpy.fmi1 import calloc, free
            from fmpy.fmi2 import (
                fmi2CallbackAllocateMemoryTYPE,
                fmi2CallbackFreeMemoryTYPE,
                fmi2CallbackFunctions,
                fmi2CallbackLoggerTYPE,
            )

            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(
                lambda env, instance, status, category, message: remember(status, category,
                                                                          message))
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            try:
                from fmpy.logging import addLoggerProxy
                addLoggerProxy(ctypes.byref(callbacks))
            except Exception:  # without the proxy the message is the unformatted template
                pass
            self.callbacks = callbacks
        else:
            self.log_message = lambda env, status, category, message: remember(status, category,
                                                                                 message)

    def call_error(self, what: str, error: Exception) -> FmuError:
        tail = "; FMU log: " + " | ".join(self.messages[-5:]) if self.messages else ""
        return FmuError(f"{self.path}: {what} failed: {error}{tail}")

    def instantiate(self, parameters: Mapping[int, float], start_time: float):
        """Instantiate, set the parameters, initialize at start_time (step mode after it)."""
        try:
            if self.fmi_version == 2:
                self.fmu.instantiate(callbacks=self.callbacks)
            else:
                self.fmu.instantiate(logMessage=self.log_message)
        except Exception as error:
            raise self.call_error("instantiating the FMU", error) from None
        self.component = self.fmu.component
        try:
            if parameters:
                self.set_reals(list(parameters), list(parameters.values()))
            if self.fmi_version == 2:
                self.fmu.setupExperiment(startTime=start_time)
                self.fmu.enterInitializationMode()
                self.fmu.exitInitializationMode()
            else:
                self.fmu.enterInitializationMode(startTime=start_time)
                self.fmu.exitInitializationMode()
        except Exception as error:
            raise self.call_error("initializing the FMU", error) from None
        self.initialized = True

    def set_reals(self, references, values):
        if self.fmi_version == 2:
            self.fmu.setReal(references, values)
        else:
            self.fmu.setFloat64(references, values)

    def prepare_fast_calls(self, input_refs, output_refs):
        """Preallocated ctypes arrays and raw functions for set inputs / get outputs / step."""
        n_in, n_out = len(input_refs), len(output_refs)
        self.n_in, self.n_out = n_in, n_out
        self.in_refs = (ctypes.c_uint32 * max(n_in, 1))(*input_refs)
        self.in_values = (ctypes.c_double * max(n_in, 1))()
        self.out_refs = (ctypes.c_uint32 * max(n_out, 1))(*output_refs)
        self.out_values = (ctypes.c_double * max(n_out, 1))()
        v = self.fmi_version
        self._set = self.functions["fmi2SetReal" if v == 2 else "fmi3SetFloat64"]
        self._get = self.functions["fmi2GetReal" if v == 2 else "fmi3GetFloat64"]

    def _raw(self, name: str, *args) -> int:
        """Call an FMI function through fmpy (status > warning raises FMICallException)."""
        return self.fmu._call(name, *args)

    def set_inputs(self, values: np.ndarray):
        if self.n_in == 0:
            return
        self.in_values[:] = values
        v = self.fmi_version
        if v == 2:
            self._raw("fmi2SetReal", self.component, self.in_refs, self.n_in, self.in_values)
        else:
            self._raw("fmi3SetFloat64", self.component, self.in_refs, self.n_in, self.in_values,
                      self.n_in)

    def get_outputs(self) -> np.ndarray:
        if self.fmi_version == 2:
            self._raw("fmi2GetReal", self.component, self.out_refs, self.n_out, self.out_values)
        else:
            self._raw("fmi3GetFloat64", self.component, self.out_refs, self.n_out,
                      self.out_values, self.n_out)
        return np.frombuffer(self.out_values, dtype=np.float64, count=self.n_out).copy()

    def do_step(self, t: float, h: float) -> int:
        """doStep; returns the raw status (no exception for discard / error)."""
        if self.fmi_version == 2:
            f = self.functions["fmi2DoStep"]
            return f(self.component, ctypes.c_double(t), ctypes.c_double(h), 1)
        f = self.functions["fmi3DoStep"]
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        status = f(self.component, ctypes.c_double(t), ctypes.c_double(h), True,
                   ctypes.byref(flags[0]), ctypes.byref(flags[1]), ctypes.byref(flags[2]),
                   ctypes.byref(last))
        if status <= 1 and flags[1].value:  # terminateSimulation requested
            self.messages.append("[terminate] the FMU asked to terminate the simulation")
            return 3
        return status

    def get_state(self) -> bytes:
        v = self.fmi_version
        names = (("fmi2GetFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate")
                 if v == 2 else
                 ("fmi3GetFMUState", "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState"))
        self._raw(names[0], self.component, ctypes.byref(self.state_handle))
        size = ctypes.c_size_t()
        self._raw(names[1], self.component, self.state_handle, ctypes.byref(size))
        buffer = getattr(self, "_buffer", None)
        if buffer is None or len(buffer) != size.value:
            buffer = self._buffer = (self._byte * size.value)()
        self._raw(names[2], self.component, self.state_handle, buffer, size)
        return bytes(buffer)

    def set_state(self, blob: bytes):
        v = self.fmi_version
        names = (("fmi2DeSerializeFMUstate", "fmi2SetFMUstate") if v == 2 else
                 ("fmi3DeserializeFMUState", "fmi3SetFMUState"))
        data = (self._byte * len(blob)).from_buffer_copy(blob)
        self._raw(names[0], self.component, data, len(blob), ctypes.byref(self.state_handle))
        self._raw(names[1], self.component, self.state_handle)

    def free(self):
        """Terminate (when initialized) and free the instance; never raises."""
        if self.component is None:
            return
        v = self.fmi_version
        try:
            if self.state_handle.value:
                self._raw("fmi2FreeFMUstate" if v == 2 else "fmi3FreeFMUState", self.component,
                          ctypes.byref(self.state_handle))
        except Exception:
            pass
        try:
            if self.initialized:
                self.fmu.terminate()
        except Exception:
            pass
        try:  # the raw call: fmpy's freeInstance() also unloads the library
            self.functions["fmi2FreeInstance" if v == 2 else "fmi3FreeInstance"](self.component)
        except Exception:
            pass
        self.component = None
        self.initialized = False
        self.state_handle = ctypes.c_void_p()

    def unload(self):
        self.free()
        try:
            self.fmu.freeLibrary()
        except Exception:
            pass


class _Holder:
    """What the finalizer needs (no reference to the block itself)."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.instance: _Instance | None = None
        self.library: _Instance | None = None


def _cleanup(holder: _Holder) -> None:
    if holder.library is not None:
        holder.library.unload()
        holder.library = None
    holder.instance = None
    shutil.rmtree(holder.folder, ignore_errors=True)


class FmuBlock(LeafSystem):
    """Steps one co-simulation FMU (FMI 2.0 or 3.0) as a sampled Drake system.

    See the module docstring for timing, state and checks.

    Parameters:
        fmu_path: the .fmu file.
        outputs: output port name -> PortMap (FMU output variables and their units).
        inputs: input port name -> PortMap (FMU input variables and their units).
        parameters: FMU parameter name -> value, set before initialization.
        step_size: the communication step h [s]; default: the FMU's DefaultExperiment
            stepSize (an error if it has none).
        start_time: t0 [s] of the first communication point.
        name: the system's name (default: the FMU's model name).

    Input and output ports are vectors in the order of their PortMap's variables.
    """

    def __init__(self, fmu_path, outputs: Mapping[str, PortMap],
                 inputs: Mapping[str, PortMap] | None = None,
                 parameters: Mapping[str, float] | None = None,
                 step_size: float | None = None, start_time: float = 0.0,
                 name: str | None = None):
        super().__init__()
        self.fmu_path = Path(fmu_path).resolve()
        inputs = dict(inputs or {})
        outputs = dict(outputs)
        if not self.fmu_path.is_file():
            raise FmuError(f"{self.fmu_path}: no such FMU file")
        if not outputs:
            raise FmuError(f"{self.fmu_path}: the block needs at least one output port")
        folder = Path(tempfile.mkdtemp(prefix="sam-fmu-"))
        self._holder = _Holder(folder)
        self._finalizer = weakref.finalize(self, _cleanup, self._holder)
        try:
            safe_extract(self.fmu_path, folder)
            self.model_description = self._read_model_description(folder)
            self._check_and_declare(inputs, outputs, parameters or {}, step_size, start_time,
                                    name)
        except BaseException:
            self._finalizer()
            raise

    # -- construction ---------------------------------------------------------------------

    def _read_model_description(self, folder: Path):
        import fmpy
        from fmpy.model_description import ValidationError

        try:
            md = fmpy.read_model_description(str(folder), validate=True)
        except ValidationError as error:
            problems = "; ".join(str(p) for p in error.problems[:5])
            raise FmuError(f"{self.fmu_path}: the model description is not valid (fmpy): "
                           f"{problems}") from None
        except Exception as error:
            raise FmuError(f"{self.fmu_path}: cannot read modelDescription.xml: {error}") from None
        if md.fmiVersion != "2.0" and not str(md.fmiVersion).startswith("3."):
            raise FmuError(f"{self.fmu_path}: FMI version {md.fmiVersion} is not supported: "
                           "the block runs FMI 2.0 and 3.0 co-simulation FMUs")
        if md.coSimulation is None:
            kinds = [k for k, v in (("model exchange", md.modelExchange),
                                    ("scheduled execution",
                                     getattr(md, "scheduledExecution", None))) if v is not None]
            raise FmuError(f"{self.fmu_path}: the FMU has no co-simulation interface (it offers "
                           f"{' and '.join(kinds) or 'none'}); the block runs co-simulation "
                           "FMUs only")
        return md

    def _variable(self, name: str, causalities: tuple[str, ...], role: str):
        variable = self._variables.get(name)
        if variable is None:
            raise FmuError(f"{self.fmu_path}: variable {name!r} ({role}) not found in the FMU")
        if variable.type not in ("Real", "Float64", "Float32"):
            raise FmuError(f"{self.fmu_path}: variable {name!r} ({role}) has type "
                           f"{variable.type}, expected a real (FMI 2 Real, FMI 3 Float64)")
        if variable.causality not in causalities:
            raise FmuError(f"{self.fmu_path}: variable {name!r} ({role}) has causality "
                           f"{variable.causality!r}, expected {' or '.join(causalities)}")
        if getattr(variable, "dimensions", None):
            raise FmuError(f"{self.fmu_path}: variable {name!r} ({role}) is an array; the block "
                           "maps scalar variables only")
        return variable

    def _unit(self, variable) -> str:
        unit = variable.unit
        if unit is None and variable.declaredType is not None:
            unit = getattr(variable.declaredType, "unit", None)
        return _normalize_unit(unit)

    def _port_references(self, port: str, port_map: PortMap, causality: str) -> list[int]:
        references = []
        for name, unit in zip(port_map.variables, port_map.units, strict=True):
            role = f"{causality} of port {port!r}"
            variable = self._variable(name, (causality,), role)
            actual, expected = self._unit(variable), _normalize_unit(unit)
            if actual != expected:
                raise FmuError(f"{self.fmu_path}: variable {name!r} ({role}) has unit "
                               f"{actual!r}, but the port needs {expected!r}")
            references.append(variable.valueReference)
        return references

    def _check_and_declare(self, inputs, outputs, parameters, step_size, start_time, name):
        md = self.model_description
        self._variables = {v.name: v for v in md.modelVariables}
        self.fmi_version = 2 if md.fmiVersion == "2.0" else 3
        cs = md.coSimulation
        # fmpy reads FMI 3's canGetAndSetFMUState into the FMI 2 spelling, for both versions.
        self.can_save_state = bool(cs.canGetAndSetFMUstate and cs.canSerializeFMUstate)
        if step_size is None:
            experiment = md.defaultExperiment
            if experiment is None or experiment.stepSize is None:
                raise FmuError(f"{self.fmu_path}: no step_size given and the FMU's "
                               "DefaultExperiment has no stepSize")
            step_size = float(experiment.stepSize)
        if not (isinstance(step_size, int | float) and math.isfinite(step_size)
                and step_size > 0):
            raise FmuError(f"{self.fmu_path}: step_size = {step_size!r} must be > 0 [s]")
        if not (math.isfinite(start_time) and start_time >= 0):
            raise FmuError(f"{self.fmu_path}: start_time = {start_time!r} must be >= 0 [s]")
        self.step_size = float(step_size)
        self.start_time = float(start_time)

        self._parameter_refs = {}
        for pname, value in parameters.items():
            variable = self._variable(pname, ("parameter",), "parameter")
            if variable.variability not in ("fixed", "tunable"):
                raise FmuError(f"{self.fmu_path}: parameter {pname!r} has variability "
                               f"{variable.variability!r}; only fixed or tunable ones can be set")
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                    value):
                raise FmuError(f"{self.fmu_path}: parameter {pname!r} = {value!r} must be a "
                               "finite number")
            self._parameter_refs[variable.valueReference] = float(value)

        self._input_ports = []
        input_refs = []
        for port, port_map in inputs.items():
            input_refs += self._port_references(port, port_map, "input")
            handle = self.DeclareVectorInputPort(port, len(port_map.variables))
            self._input_ports.append(handle)
        self._output_names = []
        output_refs = []
        for port, port_map in outputs.items():
            output_refs += self._port_references(port, port_map, "output")
            self._output_names += list(port_map.variables)
        self.input_maps, self.output_maps = inputs, outputs

        instance_name = name or md.modelName or "fmu"
        library = _Instance(self.fmu_path, self._holder.folder, md, instance_name)
        self._holder.library = library
        library.prepare_fast_calls(input_refs, output_refs)
        self._instance = library
        self._instance.instantiate(self._parameter_refs, self.start_time)
        self._input_start = self._start_values(inputs)
        if self._input_start.size:
            self._instance.set_inputs(self._input_start)
        initial_outputs = self._read_outputs(self.start_time)
        blob = self._instance.get_state() if self.can_save_state else None
        self._initial_snapshot = _Snapshot(next(_snapshot_keys), 0, self.start_time, blob)
        self._live_key = self._initial_snapshot.key

        self.set_name(instance_name)
        self._output_slices = []
        offset = 0
        for port, port_map in outputs.items():
            n = len(port_map.variables)
            group = self.DeclareDiscreteState(initial_outputs[offset:offset + n])
            self.DeclareStateOutputPort(port, group)
            self._output_slices.append((group, offset, offset + n))
            offset += n
        self._snapshot_index = self.DeclareAbstractState(AbstractValue.Make(
            self._initial_snapshot))
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.step_size, self.start_time,
                                                    self._update)

    def _start_values(self, inputs) -> np.ndarray:
        values = []
        for port_map in inputs.values():
            for name in port_map.variables:
                start = self._variables[name].start
                values.append(float(start) if start is not None else 0.0)
        return np.array(values, dtype=float)

    @classmethod
    def from_contract(cls, fmu_path, contract: Contract | str,
                      parameters: Mapping[str, float] | None = None,
                      step_size: float | None = None, start_time: float = 0.0,
                      name: str | None = None, use_inputs: bool = True) -> FmuBlock:
        """A block with the ports of an interface contract (fmu/contracts, docs/fmu-interfaces.md).

        Required ports must be complete; an optional port is used when the FMU has all its
        variables (inputs only when ``use_inputs``) and refused when it has some but not all.
        """
        if not isinstance(contract, Contract):
            contract = load_contract(contract)
        path = Path(fmu_path).resolve()
        names = _variable_names(path)
        inputs, outputs = {}, {}
        for port in contract.ports:
            present = [v for v in port.port_map.variables if v in names]
            if port.required and len(present) < len(port.port_map.variables):
                missing = [v for v in port.port_map.variables if v not in names]
                raise FmuError(f"{path}: variable {missing[0]!r} (port {port.name!r}, required "
                               f"by the {contract.name} contract) not found in the FMU")
            if not port.required and 0 < len(present) < len(port.port_map.variables):
                missing = [v for v in port.port_map.variables if v not in names]
                raise FmuError(f"{path}: optional port {port.name!r} of the {contract.name} "
                               f"contract is incomplete: variable {missing[0]!r} not found")
            if len(present) == len(port.port_map.variables):
                if port.direction == "output":
                    outputs[port.name] = port.port_map
                elif use_inputs:
                    inputs[port.name] = port.port_map
        block = cls(path, outputs=outputs, inputs=inputs, parameters=parameters,
                    step_size=step_size, start_time=start_time, name=name)
        block.contract = contract
        return block

    # -- running --------------------------------------------------------------------------

    def _fail(self, message: str) -> FmuError:
        """Free the broken instance (a new simulation re-instantiates) and make the error."""
        instance = self._instance
        tail = ""
        if instance is not None:
            if instance.messages:
                tail = "; FMU log: " + " | ".join(instance.messages[-5:])
            instance.free()
        self._live_key = None
        return FmuError(f"{self.fmu_path}: {message}{tail}")

    def _read_outputs(self, t: float) -> np.ndarray:
        try:
            values = self._instance.get_outputs()
        except Exception as error:
            raise self._fail(f"reading the outputs at t = {t:.9g} s failed: {error}") from None
        if not np.isfinite(values).all():
            bad = int(np.flatnonzero(~np.isfinite(values))[0])
            raise self._fail(f"output variable {self._output_names[bad]!r} is "
                             f"{float(values[bad])!r} at t = {t:.9g} s; stopping the simulation")
        return values

    def _bring_to(self, snapshot: _Snapshot, t: float) -> None:
        """Make the live instance hold the state of `snapshot` (see the module docstring)."""
        if abs(snapshot.time - t) > _TIME_TOLERANCE * (1.0 + abs(t)):
            raise FmuError(f"{self.fmu_path}: the context is at t = {t:.9g} s but its FMU state "
                           f"is at t = {snapshot.time:.9g} s (communication points are "
                           f"t0 + k h with t0 = {self.start_time} s, h = {self.step_size} s)")
        instance = self._instance
        if instance is None:
            raise FmuError(f"{self.fmu_path}: the block was closed; build a new one")
        if instance.component is None:  # freed after a failure: a fresh instance
            instance.instantiate(self._parameter_refs, self.start_time)
            if self._input_start.size:
                instance.set_inputs(self._input_start)
            self._live_key = self._initial_snapshot.key
        if snapshot.key == self._live_key:
            return
        if snapshot.blob is not None:
            try:
                instance.set_state(snapshot.blob)
            except Exception as error:
                raise self._fail(f"restoring the FMU state at t = {t:.9g} s failed: "
                                 f"{error}") from None
        elif snapshot.step == 0:
            instance.free()
            instance.instantiate(self._parameter_refs, self.start_time)
            if self._input_start.size:
                instance.set_inputs(self._input_start)
        else:
            raise FmuError(f"{self.fmu_path}: the FMU cannot get and set its state, and this "
                           f"context (t = {t:.9g} s, step {snapshot.step}) was not produced by "
                           "the live instance (a cloned or stored context); only a fresh "
                           "context from the initial state can be simulated")
        self._live_key = snapshot.key

    def _update(self, context, state):
        t = context.get_time()
        snapshot = context.get_abstract_state(self._snapshot_index).get_value()
        self._bring_to(snapshot, t)
        instance = self._instance
        if self._input_ports:
            values = np.concatenate([port.Eval(context) for port in self._input_ports])
            if not np.isfinite(values).all():
                bad = int(np.flatnonzero(~np.isfinite(values))[0])
                names = [n for m in self.input_maps.values() for n in m.variables]
                raise self._fail(f"input variable {names[bad]!r} is {float(values[bad])!r} at "
                                 f"t = {t:.9g} s; stopping the simulation")
            try:
                instance.set_inputs(values)
            except Exception as error:
                raise self._fail(f"setting the inputs at t = {t:.9g} s failed: {error}") from None
        outputs = self._read_outputs(t)
        status = instance.do_step(t, self.step_size)
        if status > 1:
            label = _STATUS[status] if status < len(_STATUS) else f"status {status}"
            function = "fmi2DoStep" if self.fmi_version == 2 else "fmi3DoStep"
            raise self._fail(f"{function}(t = {t:.9g} s, h = {self.step_size:.9g} s) returned "
                             f"{label}; stopping the simulation")
        blob = None
        if self.can_save_state:
            try:
                blob = instance.get_state()
            except Exception as error:
                raise self._fail(f"saving the FMU state at t = {t:.9g} s failed: "
                                 f"{error}") from None
        new = _Snapshot(next(_snapshot_keys), snapshot.step + 1, t + self.step_size, blob)
        self._live_key = new.key
        for group, start, end in self._output_slices:
            state.get_mutable_discrete_state(group).SetFromVector(outputs[start:end])
        state.get_mutable_abstract_state(self._snapshot_index).set_value(new)

    def close(self) -> None:
        """Terminate and free the FMU, unload its library, delete its folder (idempotent)."""
        self._instance = None
        self._finalizer()

    @property
    def closed(self) -> bool:
        return not self._finalizer.alive


def _variable_names(path: Path) -> set[str]:
    """The variable names of an FMU's model description (read without extracting)."""
    import fmpy

    try:
        md = fmpy.read_model_description(str(path), validate=False)
    except Exception as error:
        raise FmuError(f"{path}: cannot read modelDescription.xml: {error}") from None
    return {v.name for v in md.modelVariables}

