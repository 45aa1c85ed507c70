"""The crane and the arm in the closed loop: native Drake twin or FMU, chosen by configuration.

    [crane]  source = "none" | "native" | "path/to/crane.fmu", parameters = {...}, step_size
    [arm]    source = "none" | "native" | "path/to/arm.fmu",   parameters = {...}, step_size

A source other than "none" switches the plant to the one with crane inputs
(drake_systems/crane_plant.py). The crane's outputs feed the plant's ``a_WS_W`` and
``winch``; the arm's ``arm_wrench_B`` its ``arm_wrench_B``, and the arm gets the platform's
true orientation (``q_WB``) and, if its FMU has that input, angular velocity (``w_WB_B``).
With no crane the suspension point stands still at the plant's l1; with no arm its wrench
is zero. Native twins and FMUs have the same ports (the interface contracts in
fmu/contracts, docs/fmu-interfaces.md), so nothing else changes when one replaces the other.

``parameters`` are the crane profile / arm trajectory parameters: field names of
`CraneProfile` / `ArmParameters` for the native twins, FMU parameter names for an FMU (the
block checks them). ``step_size`` is the FMU's communication step and the twin's sample
period [s]; None: the IMU period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer

from drake_systems.arm import Arm, ArmParameters
from drake_systems.crane import Crane, CraneProfile
from drake_systems.crane_plant import crane_state_names
from drake_systems.validation import ConfigError, check_finite, check_positive

SOURCES = ("none", "native")


def _check_source(prefix: str, source: str) -> None:
    if not isinstance(source, str) or not (source in SOURCES or source.endswith(".fmu")):
        raise ConfigError(f"{prefix}.source = {source!r} is not allowed: it must be none, "
                          "native or the path of an .fmu file")
    if source.endswith(".fmu") and not Path(source).is_file():
        raise ConfigError(f"{prefix}.source = {source!r}: no such FMU file")


def _check_parameters(prefix: str, source: str, parameters: dict, fields: tuple[str, ...]):
    if not isinstance(parameters, dict):
        raise ConfigError(f"{prefix}.parameters = {parameters!r} must be a table of numbers")
    for key, value in parameters.items():
        check_finite(f"{prefix}.parameters.{key}", value)
        if source == "native" and key not in fields:
            full = f"{prefix}.parameters.{key}"
            raise ConfigError(f"unknown key {full!r}; allowed here: "
                              f"{', '.join(fields)}")


@dataclass
class CraneConfig:
    source: str = "none"  # none | native | path of a crane FMU
    parameters: dict[str, float] = field(default_factory=dict)  # profile (CraneProfile fields)
    step_size: float | None = None  # [s] FMU step / twin period; None: the IMU period

    def validate(self, prefix: str = "crane") -> None:
        _check_source(prefix, self.source)
        _check_parameters(prefix, self.source, self.parameters, CraneProfile.names())
        if self.step_size is not None:
            check_positive(f"{prefix}.step_size", self.step_size)


@dataclass
class ArmConfig:
    source: str = "none"  # none | native | path of an arm FMU
    parameters: dict[str, float] = field(default_factory=dict)  # trajectory (ArmParameters)
    step_size: float | None = None  # [s] FMU step / twin period; None: the IMU period

    def validate(self, prefix: str = "arm") -> None:
        _check_source(prefix, self.source)
        _check_parameters(prefix, self.source, self.parameters, ArmParameters.names())
        if self.step_size is not None:
            check_positive(f"{prefix}.step_size", self.step_size)


def uses_crane_inputs(config) -> bool:
    """Whether the closed loop of `config` needs the plant with crane inputs."""
    crane = getattr(config, "crane", None)
    arm = getattr(config, "arm", None)
    return (crane is not None and crane.source != "none") or (
        arm is not None and arm.source != "none")


def plant_state_names_and_units(sam) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Names and units of the plant's state entries (both plant variants)."""
    names = crane_state_names(sam.plant)
    units = tuple(("m" if n == "chain_length" else "m/s" if n == "dchain_length"
                   else "rad/s" if n.startswith("d") else "rad") for n in names)
    return names, units


def crane_profile(config) -> CraneProfile:
    """The native crane's profile: defaults, l1_start = plant.l1, then the parameters."""
    values = {"l1_start": config.plant.l1, "l1_target_1": config.plant.l1,
              "l1_target_2": config.plant.l1}
    values.update(config.crane.parameters)
    if "l1_target_1" not in config.crane.parameters:
        values["l1_target_1"] = values["l1_start"]
    if "l1_target_2" not in config.crane.parameters:
        values["l1_target_2"] = values["l1_target_1"]
    return CraneProfile(**values).validate("crane.parameters")


def add_crane_and_arm(builder, config, sam, plant, log, period: float) -> dict:
    """Add the crane and arm of `config` to a closed-loop builder and connect them.

    `plant` is the plant diagram inside `builder` (with crane inputs), `log(name, port,
    names, units)` adds a logger. Returns the added systems by name ("crane", "arm").
    """
    from fmu.block import FmuBlock

    systems = {}
    crane_config, arm_config = config.crane, config.arm
    crane_step = crane_config.step_size or period
    if crane_config.source == "native":
        crane = Crane(crane_profile(config), period=crane_step)
    elif crane_config.source.endswith(".fmu"):
        crane = FmuBlock.from_contract(crane_config.source, "crane",
                                       parameters=crane_config.parameters, step_size=crane_step,
                                       name="crane_fmu")
        if crane.HasInputPort("f_S_W"):  # the chain's pull on the crane tip
            builder.Connect(plant.GetOutputPort("f_S_W"), crane.GetInputPort("f_S_W"))
    else:
        crane = None
    if crane is not None:
        builder.AddNamedSystem("crane", crane)
        _check_initial_length(crane, config)
        builder.Connect(crane.GetOutputPort("a_WS_W"), plant.GetInputPort("a_WS_W"))
        builder.Connect(crane.GetOutputPort("winch"), plant.GetInputPort("winch"))
        log("crane_p", crane.GetOutputPort("p_WS_W"), ("x", "y", "z"), ("m",) * 3)
        log("crane_a", crane.GetOutputPort("a_WS_W"), ("x", "y", "z"), ("m/s2",) * 3)
        log("winch", crane.GetOutputPort("winch"), ("l1", "l1_dot"), ("m", "m/s"))
        systems["crane"] = crane
    else:
        still = builder.AddNamedSystem("crane", ConstantVectorSource(np.zeros(3)))
        length = builder.AddNamedSystem("winch", ConstantVectorSource([config.plant.l1, 0.0]))
        builder.Connect(still.get_output_port(), plant.GetInputPort("a_WS_W"))
        builder.Connect(length.get_output_port(), plant.GetInputPort("winch"))

    arm_step = arm_config.step_size or period
    if arm_config.source == "native":
        arm = Arm(ArmParameters(**arm_config.parameters).validate("arm.parameters"),
                  period=arm_step)
    elif arm_config.source.endswith(".fmu"):
        arm = FmuBlock.from_contract(arm_config.source, "arm", parameters=arm_config.parameters,
                                     step_size=arm_step, name="arm_fmu")
    else:
        arm = None
    if arm is not None:
        builder.AddNamedSystem("arm", arm)
        if arm.HasInputPort("q_WB"):
            split = builder.AddNamedSystem("platform_pose_split", Demultiplexer([4, 3]))
            builder.Connect(plant.GetOutputPort("platform_pose"), split.get_input_port())
            builder.Connect(split.get_output_port(0), arm.GetInputPort("q_WB"))
        if arm.HasInputPort("w_WB_B"):
            builder.Connect(plant.GetOutputPort("w_WB_B"), arm.GetInputPort("w_WB_B"))
        builder.Connect(arm.GetOutputPort("arm_wrench_B"), plant.GetInputPort("arm_wrench_B"))
        log("arm", arm.GetOutputPort("arm_wrench_B"),
            ("F_x", "F_y", "F_z", "T_x", "T_y", "T_z"), ("N",) * 3 + ("N m",) * 3)
        systems["arm"] = arm
    else:
        zero = builder.AddNamedSystem("arm", ConstantVectorSource(np.zeros(6)))
        builder.Connect(zero.get_output_port(), plant.GetInputPort("arm_wrench_B"))
    return systems


def _check_initial_length(crane, config) -> None:
    """The crane's chain length at t = 0 must be the plant's l1 (the initial chain state)."""
    context = crane.CreateDefaultContext()
    l1 = float(crane.GetOutputPort("winch").Eval(context)[0])
    if not math.isclose(l1, config.plant.l1, abs_tol=1e-6):
        raise ConfigError(f"crane: the chain length at t = 0 is {l1!r} m but plant.l1 = "
                          f"{config.plant.l1!r} m; set one to the other (for the project's "
                          "crane: crane.parameters.l1_start)")


def close_fmus(systems: dict) -> None:
    """Terminate and free the FMUs among `systems` (FmuBlock.close)."""
    for system in systems.values():
        close = getattr(system, "close", None)
        if callable(close):
            close()


__all__ = ["ArmConfig", "CraneConfig", "add_crane_and_arm", "close_fmus", "crane_profile",
           "plant_state_names_and_units", "uses_crane_inputs"]
