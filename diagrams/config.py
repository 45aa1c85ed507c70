"""Configuration of a closed-loop run: plain dataclasses with SI defaults, loadable from TOML
or YAML with unknown keys rejected and every value checked.

A file holds any subset of the sections below; what it leaves out keeps its default:

    [plant]       m1, m2, l1, l2, g, joint damping, hook inertia, [plant.platform] box size
    [imu]         rate_hz, gyro_noise_density_deg, gyro_bias, seed
    [controller]  kind (off|proposed|ideal), discrete, Kv, Kw, cutoff_hz or nu_slow_hz and
                  nu_fast_hz, l1, l2, yaw hold gains, saturation, gains_file
    [push]        impulse, direction_deg, start, duration
    [initial]     joint1_deg, joint2_deg, joint1_rate, joint2_rate
    [simulation]  duration, integrator, accuracy, max_step, log_period
    [crane]       source (none|native|PATH.fmu), parameters, step_size (diagrams/crane_arm.py)
    [arm]         source (none|native|PATH.fmu), parameters, step_size
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from diagrams.crane_arm import ArmConfig, CraneConfig
from drake_systems.controllers import DEFAULT_KV, DEFAULT_KW, DampingGains
from drake_systems.low_pass_filter import check_cutoff_below_nyquist
from drake_systems.parameters import (
    SamParameters,
    cutoff_from_modes_hz,
    mode_frequencies_hz,
)
from drake_systems.validation import (
    ConfigError,
    check_finite,
    check_nonnegative,
    check_positive,
)

CONTROLLER_KINDS = ("off", "proposed", "ideal")
# runge_kutta2 and runge_kutta3 take fixed steps of max_step; the others control their error.
INTEGRATORS = ("runge_kutta3", "runge_kutta2", "runge_kutta5", "radau3", "implicit_euler")


@dataclass
class ImuConfig:
    rate_hz: float = 400.0  # [Hz] sample rate of the IMU and of the discrete controller
    gyro_noise_density_deg: float = 0.009  # [deg/s/sqrt(Hz)] one-sided PSD = density^2
    gyro_bias: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # [rad/s]
    seed: int = 0  # noise seed

    def validate(self, prefix: str = "imu") -> None:
        check_positive(f"{prefix}.rate_hz", self.rate_hz)
        check_nonnegative(f"{prefix}.gyro_noise_density_deg", self.gyro_noise_density_deg)
        if len(self.gyro_bias) != 3:
            raise ConfigError(f"{prefix}.gyro_bias = {self.gyro_bias!r} is not allowed: it "
                              "must have 3 components [rad/s]")
        for axis, value in zip("xyz", self.gyro_bias, strict=True):
            check_finite(f"{prefix}.gyro_bias.{axis}", value)
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ConfigError(f"{prefix}.seed = {self.seed!r} is not allowed: it must be an "
                              "integer >= 0")


@dataclass
class ControllerConfig:
    kind: str = "proposed"  # off | proposed (IMU-only) | ideal (knows v_b)
    discrete: bool = True  # sampled at the IMU rate (False: continuous, as linearised)
    Kv: float = DEFAULT_KV  # [N s/m]
    Kw: float = DEFAULT_KW  # [N m s/rad]
    cutoff_hz: float | None = None  # [Hz] low-pass cut-off; None: SPEC's rule
    nu_slow_hz: float | None = None  # [Hz] measured slow mode (for the rule), optional
    nu_fast_hz: float | None = None  # [Hz] measured fast mode (for the rule), optional
    l1: float | None = None  # [m] chain length the controller assumes; None: the plant's
    l2: float | None = None  # [m] link 2 length the controller assumes; None: the plant's
    k_yaw: float = 100.0  # [N m/rad] yaw hold stiffness
    d_yaw: float = 60.0  # [N m s/rad] yaw hold damping
    yaw_ref: float = 0.0  # [rad] yaw set point
    max_force: float = math.inf  # [N] |F| saturation (inf: none)
    max_torque: float = math.inf  # [N m] |T| saturation (inf: none)
    gains_file: str | None = None  # synthesis result JSON with Kv, Kw (and cutoff_hz)
    l1_from_winch: bool = False  # the law uses the current chain length (the crane's winch)
    scheduled: bool = False  # Kv, Kw, cut-off follow `schedule` at the current chain length
    schedule: dict | None = None  # table {l1 [m], Kv, Kw, cutoff_hz [Hz]}: lists; or the file's
    fmu: str | None = None  # an exported controller FMU in place of the native discrete one

    def validate(self, prefix: str = "controller") -> None:
        if self.kind not in CONTROLLER_KINDS:
            raise ConfigError(f"{prefix}.kind = {self.kind!r} is not allowed: it must be one "
                              f"of {', '.join(CONTROLLER_KINDS)}")
        if not isinstance(self.discrete, bool):
            raise ConfigError(f"{prefix}.discrete = {self.discrete!r} must be true or false")
        for name in ("cutoff_hz", "nu_slow_hz", "nu_fast_hz", "l1", "l2"):
            value = getattr(self, name)
            if value is not None:
                check_positive(f"{prefix}.{name}", value)
        if (self.nu_slow_hz is None) != (self.nu_fast_hz is None):
            raise ConfigError(f"{prefix}.nu_slow_hz and {prefix}.nu_fast_hz go together: "
                              f"got {self.nu_slow_hz!r} and {self.nu_fast_hz!r}")
        if self.cutoff_hz is not None and self.nu_slow_hz is not None:
            raise ConfigError(f"give either {prefix}.cutoff_hz or the two mode frequencies, "
                              "not both")
        for name in ("l1_from_winch", "scheduled"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{prefix}.{name} = {getattr(self, name)!r} must be true or "
                                  "false")
        if self.schedule is not None:
            from drake_systems.scheduled_gains import check_schedule_table

            try:
                check_schedule_table(self.schedule)
            except ConfigError as error:
                raise ConfigError(f"{prefix}.{error}") from None
        if self.scheduled and self.schedule is None:
            raise ConfigError(f"{prefix}.scheduled = true needs a gain schedule: "
                              f"{prefix}.schedule, or a gains_file written by "
                              "'sam-damping synth schedule'")
        native_only = (self.scheduled or self.l1_from_winch)
        if self.fmu is not None:
            if not str(self.fmu).endswith(".fmu"):
                raise ConfigError(f"{prefix}.fmu = {self.fmu!r} is not allowed: it must be a "
                                  ".fmu file (sam-damping export-fmu controller)")
            if self.kind != "proposed" or not self.discrete or native_only:
                raise ConfigError(f"{prefix}.fmu replaces the native discrete controller: it "
                                  "needs kind = 'proposed', discrete = true, and no schedule "
                                  "or l1 input")


@dataclass
class PushConfig:
    impulse: float = 0.0  # [N s] impulse of a horizontal force pulse on the platform
    direction_deg: float = 0.0  # [deg] direction in B's x-y plane, from Bx towards By
    start: float = 1.0  # [s]
    duration: float = 0.2  # [s] (constant force impulse/duration during it)

    def validate(self, prefix: str = "push") -> None:
        check_nonnegative(f"{prefix}.impulse", self.impulse)
        check_finite(f"{prefix}.direction_deg", self.direction_deg)
        check_nonnegative(f"{prefix}.start", self.start)
        check_positive(f"{prefix}.duration", self.duration)


@dataclass
class InitialConfig:
    joint1_deg: list[float] = field(default_factory=lambda: [0.0, 0.0])  # [deg] about Wx, Wy
    joint2_deg: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # [deg] r, p, y
    joint1_rate: list[float] = field(default_factory=lambda: [0.0, 0.0])  # [rad/s]
    joint2_rate: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])  # [rad/s]

    def validate(self, prefix: str = "initial") -> None:
        for name, size in (("joint1_deg", 2), ("joint2_deg", 3), ("joint1_rate", 2),
                           ("joint2_rate", 3)):
            values = getattr(self, name)
            if len(values) != size:
                raise ConfigError(f"{prefix}.{name} = {values!r} is not allowed: it must have "
                                  f"{size} components")
            for i, value in enumerate(values):
                check_finite(f"{prefix}.{name}[{i}]", value)
        roll, pitch, _ = self.joint2_deg
        if abs(pitch) >= 89.0 or abs(roll) >= 179.0:
            raise ConfigError(f"{prefix}.joint2_deg = {self.joint2_deg!r} is not allowed: the "
                              "pitch must lie within (-89, 89) deg (the chart's singularity)")
        for i, value in enumerate(self.joint1_deg):
            if abs(value) >= 89.0:
                raise ConfigError(f"{prefix}.joint1_deg[{i}] = {value!r} is not allowed: it "
                                  "must lie within (-89, 89) deg")


@dataclass
class SimulationConfig:
    duration: float = 60.0  # [s]
    integrator: str = "runge_kutta3"  # Drake integrator name (see INTEGRATORS)
    accuracy: float = 1e-5  # relative accuracy of error-controlled integrators
    max_step: float | None = None  # [s] (fixed step of RK2/RK3); None: the IMU period
    log_period: float | None = None  # [s] sample period of the loggers; None: IMU period

    def validate(self, prefix: str = "simulation") -> None:
        check_positive(f"{prefix}.duration", self.duration)
        if self.integrator not in INTEGRATORS:
            raise ConfigError(f"{prefix}.integrator = {self.integrator!r} is not allowed: it "
                              f"must be one of {', '.join(INTEGRATORS)}")
        check_positive(f"{prefix}.accuracy", self.accuracy)
        if self.max_step is not None:
            check_positive(f"{prefix}.max_step", self.max_step)
        if self.log_period is not None:
            check_positive(f"{prefix}.log_period", self.log_period)


@dataclass
class ClosedLoopConfig:
    plant: SamParameters = field(default_factory=SamParameters)
    imu: ImuConfig = field(default_factory=ImuConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    push: PushConfig = field(default_factory=PushConfig)
    initial: InitialConfig = field(default_factory=InitialConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    crane: CraneConfig = field(default_factory=CraneConfig)  # see diagrams/crane_arm.py
    arm: ArmConfig = field(default_factory=ArmConfig)  # see diagrams/crane_arm.py

    def validate(self) -> ClosedLoopConfig:
        self.plant.validate("plant")
        self.imu.validate("imu")
        self.controller.validate("controller")
        self.push.validate("push")
        self.initial.validate("initial")
        self.simulation.validate("simulation")
        self.crane.validate("crane")
        self.arm.validate("arm")
        check_cutoff_below_nyquist(self.cutoff_hz(), self.imu.rate_hz, "controller.cutoff_hz")
        self.gains()
        return self

    def cutoff_hz(self) -> float:
        """The filter cut-off [Hz]: given, from the measured modes, or from the model rule."""
        c = self.controller
        if c.cutoff_hz is not None:
            return float(c.cutoff_hz)
        if c.nu_slow_hz is not None:
            return cutoff_from_modes_hz(c.nu_slow_hz, c.nu_fast_hz)
        p = self.plant
        return cutoff_from_modes_hz(*mode_frequencies_hz(p.m1, p.m2, p.l1, p.l2, p.g))

    def gains(self) -> DampingGains:
        c = self.controller
        return DampingGains(
            Kv=c.Kv, Kw=c.Kw, l1=c.l1 if c.l1 is not None else self.plant.l1,
            l2=c.l2 if c.l2 is not None else self.plant.l2, k_yaw=c.k_yaw, d_yaw=c.d_yaw,
            yaw_ref=c.yaw_ref, max_force=c.max_force, max_torque=c.max_torque,
        ).validate("controller")


def _convert(value, annotation, name: str):
    """Check and convert one value read from a file against a field's type annotation."""
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if dataclasses.is_dataclass(annotation):
        if not isinstance(value, dict):
            raise ConfigError(f"{name} = {value!r} is not allowed: it must be a table")
        return config_from_dict(annotation, value, name)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        return _convert(value, inner[0], name)
    if origin is list:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{name} = {value!r} is not allowed: it must be a list")
        return [_convert(v, args[0], f"{name}[{i}]") for i, v in enumerate(value)]
    if annotation is float:
        if isinstance(value, str) and value.lower() in ("inf", "+inf", "infinity"):
            return math.inf
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{name} = {value!r} is not allowed: it must be a number")
        return float(value)
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name} = {value!r} is not allowed: it must be an integer")
        return value
    if annotation is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name} = {value!r} is not allowed: it must be true or false")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name} = {value!r} is not allowed: it must be a string")
        return value
    return value


def config_from_dict(cls, data: dict, prefix: str = ""):
    """Build dataclass `cls` from a nested dict, rejecting unknown keys by their full name."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in data.items():
        full = f"{prefix}.{key}" if prefix else str(key)
        if key not in names:
            raise ConfigError(f"unknown key {full!r}; allowed here: {', '.join(sorted(names))}")
        kwargs[key] = _convert(value, hints[key], full)
    return cls(**kwargs)


def read_table_file(path: Path, what: str) -> dict:
    """The top-level table of a .toml, .yaml or .yml file (`what` names the files in errors)."""
    text = Path(path).read_text()
    if path.suffix == ".toml":
        data = tomllib.loads(text)
    elif path.suffix in (".yaml", ".yml"):
        data = yaml.safe_load(text) or {}
    else:
        raise ConfigError(f"{path}: {what} must end in .toml, .yaml or .yml")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a table")
    return data


def load_config(path: str | Path) -> ClosedLoopConfig:
    """Read a ClosedLoopConfig from a .toml, .yaml or .yml file and validate it."""
    path = Path(path)
    data = read_table_file(path, "configuration files")
    try:
        config = config_from_dict(ClosedLoopConfig, data)
        apply_gains_file(config)
        return config.validate()
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None


def apply_gains_file(config: ClosedLoopConfig) -> None:
    """Take Kv, Kw and cutoff_hz from controller.gains_file (a synthesis result), if one is set.

    The file's schema is synthesis.results'; a cut-off given as measured mode frequencies in
    the configuration is kept.
    """
    path = config.controller.gains_file
    if path is None:
        return
    from synthesis.results import load_gains

    try:
        gains = load_gains(path)
    except OSError as error:
        raise ConfigError(f"controller.gains_file = {path!r} cannot be read: {error}") from None
    config.controller.Kv = gains["Kv"]
    config.controller.Kw = gains["Kw"]
    if gains.get("cutoff_hz") is not None and config.controller.nu_slow_hz is None:
        config.controller.cutoff_hz = gains["cutoff_hz"]
    if gains.get("schedule") is not None and config.controller.schedule is None:
        config.controller.schedule = gains["schedule"]


def config_to_dict(config) -> dict:
    """The configuration as plain data (for summary.json)."""
    return dataclasses.asdict(config)
