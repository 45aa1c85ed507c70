"""Stability sweep: many closed-loop cases (grid axes and/or random draws), one verdict each.

    sam-damping sweep DESCRIPTION.toml --out results/sweep/published [--resume]
                      [--workers N | --scheduler tcp://host:8786] [--engine batch|drake]

A sweep description (TOML or YAML; unknown keys are rejected, every value is checked before
any work starts):

    duration = 30.0          # [s] simulated time per case
    threshold_deg = 0.5      # [deg] swing below which a case counts as settled
    final_window = 2.0       # [s] the swing must stay below the threshold over the final window
    seed = 0                 # sweep seed: IMU noise and random draws of case i use (seed, i)
    chunk_size = 2048        # cases per result chunk (the unit of work and of --resume)
    samples = 1              # random draws per grid point
    [base]                   # a closed-loop configuration as for `simulate` (plant, imu,
    [base.controller]        # controller sections); what the axes leave alone comes from here
    Kv = 54.0
    [grid]                   # axes: {start, stop, step} (stop included when hit) or {values}
    l1 = { start = 4.0, stop = 10.0, step = 1.0 }
    joint1_x_deg = { values = [2.0, 9.0] }
    [random]                 # distributions: {distribution = "uniform", low, high} or
    m2 = { distribution = "normal", mean = 55.0, std = 2.0 }   # {"normal", mean, std}

Axis names are those of AXES (plant, controller, IMU parameters and initial joint angles and
rates). Case i is grid point i // samples with random draw i % samples; its random values and
its IMU noise seed are pure functions of (seed, i), so a chunk gives the same rows whichever
worker runs it, and the same seed gives the same table.

Each case runs the closed loop of diagrams.closed_loop (3-D plant, sampled IMU with noise, the
discrete IMU-only controller at the IMU rate, RK3 at the IMU period) on the batch engine
(drake_systems.batch; `--engine drake` runs the Drake diagram itself, slowly) and gets a
verdict: converged, not_settled, diverged or chart_limit, with settling time, peak wrench and
control energy (drake_systems.batch's docstring has the definitions).

Results go to OUT/chunks/chunk-NNNNNN.parquet, one file per finished chunk (written
atomically), so an interrupted sweep loses only the chunks in flight and `--resume` runs the
missing ones. At the end: OUT/summary.json (shares, worst cases), OUT/worst_cases.csv and maps
of the settling time over pairs of grid axes (OUT/maps/*.png).

Parallelism: Dask distributed. Without --scheduler an embedded LocalCluster with --workers
processes (default: all cores), one thread each; with --scheduler the same tasks go to that
cluster. A task is (description, chunk index): workers get parameters only and build the
rest themselves. `--workers 0` runs in this process (no Dask).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import itertools
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.special import ndtri

from diagrams.config import (
    ClosedLoopConfig,
    apply_gains_file,
    config_from_dict,
    read_table_file,
)
from drake_systems.validation import ConfigError

# Sweepable parameters: name -> (where it goes, must be > 0, unit).
AXES: dict[str, tuple[str, bool, str]] = {
    "m1": ("plant", True, "kg"), "m2": ("plant", True, "kg"), "l1": ("plant", True, "m"),
    "l2": ("plant", True, "m"), "g": ("plant", True, "m/s^2"),
    "joint1_damping": ("plant", False, "N m s/rad"),
    "joint2_damping": ("plant", False, "N m s/rad"),
    "hook_spin_damping": ("plant", False, "N m s/rad"),
    "hook_axial_inertia": ("plant", True, "kg m^2"),
    "platform_size_x": ("plant", False, "m"), "platform_size_y": ("plant", False, "m"),
    "platform_size_z": ("plant", False, "m"),
    "Kv": ("controller", False, "N s/m"), "Kw": ("controller", False, "N m s/rad"),
    "cutoff_hz": ("controller", True, "Hz"),
    "controller_l1": ("controller", True, "m"), "controller_l2": ("controller", True, "m"),
    "k_yaw": ("controller", False, "N m/rad"), "d_yaw": ("controller", False, "N m s/rad"),
    "max_force": ("controller", True, "N"), "max_torque": ("controller", True, "N m"),
    "rate_hz": ("imu", True, "Hz"), "gyro_noise_density_deg": ("imu", False, "deg/s/sqrt(Hz)"),
    "gyro_bias_x": ("imu", None, "rad/s"), "gyro_bias_y": ("imu", None, "rad/s"),
    "gyro_bias_z": ("imu", None, "rad/s"),
    "joint1_x_deg": ("initial", None, "deg"), "joint1_y_deg": ("initial", None, "deg"),
    "joint2_roll_deg": ("initial", None, "deg"), "joint2_pitch_deg": ("initial", None, "deg"),
    "joint2_yaw_deg": ("initial", None, "deg"),
    "joint1_x_rate": ("initial", None, "rad/s"), "joint1_y_rate": ("initial", None, "rad/s"),
    "joint2_x_rate": ("initial", None, "rad/s"), "joint2_y_rate": ("initial", None, "rad/s"),
    "joint2_z_rate": ("initial", None, "rad/s"),
}
_TOP_KEYS = {"name", "duration", "threshold_deg", "final_window", "seed", "chunk_size",
             "samples", "base", "grid", "random"}


@dataclass
class SweepDescription:
    """A validated sweep (see the module docstring)."""

    name: str = "sweep"
    duration: float = 30.0  # [s]
    threshold_deg: float = 0.5  # [deg]
    final_window: float = 2.0  # [s]
    seed: int = 0
    chunk_size: int = 2048  # cases per chunk
    samples: int = 1  # random draws per grid point
    base: dict = field(default_factory=dict)  # ClosedLoopConfig sections
    grid: dict[str, list[float]] = field(default_factory=dict)  # axis -> values
    random: dict[str, dict] = field(default_factory=dict)  # axis -> distribution

    @property
    def grid_size(self) -> int:
        return int(np.prod([len(v) for v in self.grid.values()])) if self.grid else 1

    @property
    def n_cases(self) -> int:
        return self.grid_size * self.samples

    @property
    def n_chunks(self) -> int:
        return -(-self.n_cases // self.chunk_size)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def digest(self) -> str:
        text = json.dumps(self.to_dict(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def base_config(self) -> ClosedLoopConfig:
        config = config_from_dict(ClosedLoopConfig, self.base, "base")
        apply_gains_file(config)
        return config.validate()


def _number(name: str, value, *, positive=False, nonnegative=False, integer=False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{name} = {value!r} is not allowed: it must be a finite number")
    if integer and not isinstance(value, int):
        raise ConfigError(f"{name} = {value!r} is not allowed: it must be an integer")
    if positive and value <= 0:
        raise ConfigError(f"{name} = {value!r} is not allowed: it must be > 0")
    if nonnegative and value < 0:
        raise ConfigError(f"{name} = {value!r} is not allowed: it must be >= 0")
    return value


def _check_axis_value(name: str, where: str, value: float) -> None:
    positive = AXES[name][1]
    unit = AXES[name][2]
    if positive is True and value <= 0:
        raise ConfigError(f"{where} = {value!r} is not allowed: {name} must be > 0 [{unit}]")
    if positive is False and value < 0:
        raise ConfigError(f"{where} = {value!r} is not allowed: {name} must be >= 0 [{unit}]")


def _grid_axis(name: str, spec) -> list[float]:
    where = f"grid.{name}"
    if name not in AXES:
        raise ConfigError(f"unknown axis {where!r}; allowed: {', '.join(AXES)}")
    if isinstance(spec, list):
        spec = {"values": spec}
    if not isinstance(spec, dict):
        raise ConfigError(f"{where} = {spec!r} is not allowed: give {{start, stop, step}} or "
                          "{values}")
    keys = set(spec)
    if keys == {"values"}:
        values = [float(_number(f"{where}.values[{i}]", v)) for i, v in enumerate(spec["values"])]
    elif keys == {"start", "stop", "step"}:
        start = _number(f"{where}.start", spec["start"])
        stop = _number(f"{where}.stop", spec["stop"])
        step = _number(f"{where}.step", spec["step"])
        if step <= 0:
            raise ConfigError(f"{where}.step = {step!r} is not allowed: it must be > 0")
        if stop < start:
            raise ConfigError(f"{where}: stop = {stop!r} < start = {start!r} gives an empty axis")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        values = [start + i * step for i in range(count)]
    else:
        unknown = keys - {"values", "start", "stop", "step"}
        if unknown:
            raise ConfigError(f"unknown key '{where}.{sorted(unknown)[0]}'; allowed: start, "
                              "stop, step or values")
        raise ConfigError(f"{where}: give either start, stop and step, or values")
    if not values:
        raise ConfigError(f"{where} is empty: an axis needs at least one value")
    for i, value in enumerate(values):
        _check_axis_value(name, f"{where}[{i}]", value)
    return values


def _random_axis(name: str, spec) -> dict:
    where = f"random.{name}"
    if name not in AXES:
        raise ConfigError(f"unknown axis {where!r}; allowed: {', '.join(AXES)}")
    if not isinstance(spec, dict) or "distribution" not in spec:
        raise ConfigError(f"{where} = {spec!r}: give a table with a distribution")
    kind = spec["distribution"]
    allowed = {"uniform": {"low", "high"}, "normal": {"mean", "std"}}
    if kind not in allowed:
        raise ConfigError(f"{where}.distribution = {kind!r} is not allowed: uniform or normal")
    keys = set(spec) - {"distribution"}
    if keys != allowed[kind]:
        extra = keys - allowed[kind]
        if extra:
            raise ConfigError(f"unknown key '{where}.{sorted(extra)[0]}'; a {kind} "
                              f"distribution takes {', '.join(sorted(allowed[kind]))}")
        raise ConfigError(f"{where}: a {kind} distribution needs "
                          f"{', '.join(sorted(allowed[kind]))}")
    values = {k: float(_number(f"{where}.{k}", spec[k])) for k in allowed[kind]}
    if kind == "uniform":
        if values["high"] < values["low"]:
            raise ConfigError(f"{where}: high = {values['high']!r} < low = {values['low']!r}")
        _check_axis_value(name, f"{where}.low", values["low"])
    else:
        if values["std"] < 0:
            raise ConfigError(f"{where}.std = {values['std']!r} is not allowed: it must be >= 0")
        # a normal draw of a positive quantity must stay positive (6 sigma)
        _check_axis_value(name, f"{where}.mean - 6 std", values["mean"] - 6 * values["std"])
    return {"distribution": kind, **values}


def parse_description(data: dict, where: str = "sweep") -> SweepDescription:
    """Check a sweep description (plain data) completely and return it."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: the top level must be a table")
    for key in data:
        if key not in _TOP_KEYS:
            raise ConfigError(f"unknown key {key!r}; allowed: {', '.join(sorted(_TOP_KEYS))}")
    d = SweepDescription()
    d.name = str(data.get("name", d.name))
    d.duration = float(_number("duration", data.get("duration", d.duration), positive=True))
    d.threshold_deg = float(_number("threshold_deg", data.get("threshold_deg", d.threshold_deg),
                                    positive=True))
    d.final_window = float(_number("final_window", data.get("final_window", d.final_window),
                                   nonnegative=True))
    d.seed = int(_number("seed", data.get("seed", d.seed), nonnegative=True, integer=True))
    d.chunk_size = int(_number("chunk_size", data.get("chunk_size", d.chunk_size), positive=True,
                               integer=True))
    d.samples = int(_number("samples", data.get("samples", d.samples), positive=True,
                            integer=True))
    base = data.get("base", {})
    if not isinstance(base, dict):
        raise ConfigError("base must be a table (closed-loop configuration sections)")
    d.base = base
    grid = data.get("grid", {})
    random = data.get("random", {})
    if not isinstance(grid, dict) or not isinstance(random, dict):
        raise ConfigError("grid and random must be tables of axes")
    d.grid = {name: _grid_axis(name, spec) for name, spec in grid.items()}
    d.random = {name: _random_axis(name, spec) for name, spec in random.items()}
    both = set(d.grid) & set(d.random)
    if both:
        raise ConfigError(f"axis {sorted(both)[0]!r} is both in grid and in random")
    if d.random and "samples" not in data:
        raise ConfigError("random axes need samples (draws per grid point)")
    if d.final_window > d.duration:
        raise ConfigError(f"final_window = {d.final_window!r} is longer than duration = "
                          f"{d.duration!r}")
    base_config = d.base_config()  # checks the base configuration
    if base_config.push.impulse != 0.0:
        raise ConfigError("base.push is not supported by the sweep: cases start from their "
                          "initial conditions")
    # Every case's closed loop must be valid: check the extremes of each axis.
    _check_extremes(d, base_config)
    return d


def _check_extremes(d: SweepDescription, base: ClosedLoopConfig) -> None:
    low = {name: min(values) for name, values in d.grid.items()}
    high = {name: max(values) for name, values in d.grid.items()}
    for name, spec in d.random.items():
        if spec["distribution"] == "uniform":
            low[name], high[name] = spec["low"], spec["high"]
        else:
            low[name] = spec["mean"] - 4 * spec["std"]
            high[name] = spec["mean"] + 4 * spec["std"]
    for values in (low, high):
        try:
            case_config(d, {k: np.float64(v) for k, v in values.items()}, base).validate()
        except ConfigError as error:
            raise ConfigError(f"an extreme case of the sweep is not a valid closed loop: "
                              f"{error}") from None


def load_description(path: str | Path) -> SweepDescription:
    path = Path(path)
    data = read_table_file(path, "sweep descriptions")
    try:
        return parse_description(data)
    except ConfigError as error:
        raise ConfigError(f"{path}: {error}") from None


# ----------------------------------------------------------------------------------------
# Cases.

def case_seed(seed: int, case: int) -> int:
    """The IMU noise seed of case `case` of a sweep with seed `seed`."""
    return int(np.random.SeedSequence([int(seed), int(case)]).generate_state(1)[0])


def case_values(d: SweepDescription, start: int, stop: int) -> dict[str, np.ndarray]:
    """The axis values of cases start..stop-1 (grid in row-major order, then random draws)."""
    cases = np.arange(start, stop, dtype=np.int64)
    point = cases // d.samples
    values: dict[str, np.ndarray] = {"case": cases}
    sizes = [len(v) for v in d.grid.values()]
    rest = point.copy()
    strides = np.cumprod([1] + sizes[::-1])[::-1][1:] if sizes else []
    for (name, axis), stride in zip(d.grid.items(), strides, strict=True):
        index = rest // stride
        rest = rest % stride
        values[name] = np.asarray(axis)[index]
    if d.random:
        draws = np.empty((len(cases), len(d.random)))
        for row, case in enumerate(cases):
            generator = np.random.Generator(np.random.PCG64([d.seed, int(case), 1]))
            draws[row] = generator.random(len(d.random))

        for column, (name, spec) in enumerate(d.random.items()):
            uniform = draws[:, column]
            if spec["distribution"] == "uniform":
                values[name] = spec["low"] + (spec["high"] - spec["low"]) * uniform
            else:
                values[name] = spec["mean"] + spec["std"] * ndtri(uniform)
    values["imu_seed"] = np.array([case_seed(d.seed, c) for c in cases], dtype=np.int64)
    return values


def case_config(d: SweepDescription, values: dict, base: ClosedLoopConfig | None = None
                ) -> ClosedLoopConfig:
    """The closed-loop configuration of one case (values: axis -> number)."""
    config = dataclasses.replace(base or d.base_config())
    config = ClosedLoopConfig(**{f.name: dataclasses.replace(getattr(config, f.name))
                                 for f in dataclasses.fields(config)})
    config.plant.platform = dataclasses.replace(config.plant.platform)
    config.initial.joint1_deg = list(config.initial.joint1_deg)
    config.initial.joint2_deg = list(config.initial.joint2_deg)
    config.initial.joint1_rate = list(config.initial.joint1_rate)
    config.initial.joint2_rate = list(config.initial.joint2_rate)
    config.imu.gyro_bias = list(config.imu.gyro_bias)
    config.simulation.duration = d.duration
    for name, value in values.items():
        if name in ("case", "imu_seed"):
            continue
        value = float(value)
        if name.startswith("platform_size_"):
            setattr(config.plant.platform, name.removeprefix("platform_"), value)
        elif AXES[name][0] == "plant":
            setattr(config.plant, name, value)
        elif name in ("controller_l1", "controller_l2"):
            setattr(config.controller, name.removeprefix("controller_"), value)
        elif AXES[name][0] == "controller":
            setattr(config.controller, name, value)
        elif name.startswith("gyro_bias_"):
            config.imu.gyro_bias["xyz".index(name[-1])] = value
        elif AXES[name][0] == "imu":
            setattr(config.imu, name, value)
        else:
            joint, what = name.split("_", 1)[0], name.split("_", 1)[1]
            if name.endswith("_deg"):
                slot = {"joint1_x_deg": 0, "joint1_y_deg": 1, "joint2_roll_deg": 0,
                        "joint2_pitch_deg": 1, "joint2_yaw_deg": 2}[name]
                getattr(config.initial, f"{joint}_deg")[slot] = value
            else:
                slot = "xyz".index(what[0])
                getattr(config.initial, f"{joint}_rate")[slot] = value
    if "imu_seed" in values:
        config.imu.seed = int(values["imu_seed"])
    return config


def case_arrays(d: SweepDescription, values: dict, base: ClosedLoopConfig):
    """Parameter vectors (n, N_PARAMETERS), initial states (n, 12) and IMU configs of cases."""
    from drake_systems.batch import parameter_vector
    from drake_systems.parameters import tau_from_cutoff

    n = len(values["case"])
    names = [k for k in values if k not in ("case", "imu_seed")]
    P, X0, imu = [], np.zeros((n, 12)), []
    for i in range(n):
        config = case_config(d, {k: values[k][i] for k in names}, base)
        config.validate()
        tau = tau_from_cutoff(config.cutoff_hz())
        P.append(parameter_vector(config.plant, config.gains(), tau, config.imu.rate_hz,
                                  config.imu.gyro_bias))
        init = config.initial
        X0[i, [0, 1]] = np.radians(init.joint1_deg)
        X0[i, 3:6] = np.radians(init.joint2_deg)
        X0[i, [6, 7]] = init.joint1_rate
        X0[i, 9:12] = init.joint2_rate
        imu.append((config.imu.rate_hz, math.radians(config.imu.gyro_noise_density_deg)))
    return np.array(P), X0, imu


RESULT_COLUMNS = ("status", "settling_time_s", "final_swing_deg", "max_swing_deg",
                  "peak_force_N", "peak_torque_Nm", "force_energy_N2s", "torque_energy_N2m2s",
                  "end_time_s")


def run_chunk(description: dict, chunk: int, engine: str = "batch") -> dict[str, np.ndarray]:
    """Run chunk `chunk` of a sweep (given as plain data): the worker's task. Returns columns:
    case, the axis values, imu_seed, then the verdict columns (RESULT_COLUMNS)."""
    d = parse_description(description)
    start = chunk * d.chunk_size
    stop = min(d.n_cases, start + d.chunk_size)
    values = case_values(d, start, stop)
    base = d.base_config()
    if engine == "drake":
        results = np.array([run_case_drake(d, {k: v[i] for k, v in values.items()}, base)
                            for i in range(stop - start)])
    elif engine == "batch":
        results = _run_batch(d, values, base)
    else:
        raise ValueError(f"engine = {engine!r}: batch or drake")
    table = dict(values)
    for j, name in enumerate(RESULT_COLUMNS):
        table[name] = results[:, j]
    table["status"] = results[:, 0].astype(np.int64)
    return table


def _run_batch(d: SweepDescription, values: dict, base: ClosedLoopConfig) -> np.ndarray:
    from drake_systems.batch import LANES, N_RESULTS, gyro_noise, simulate_lanes

    P, X0, imu = case_arrays(d, values, base)
    n = len(P)
    results = np.empty((n, N_RESULTS))
    steps = np.array([int(round(d.duration * rate)) for rate, _ in imu])
    for n_steps in np.unique(steps):  # lanes share a step count
        members = np.flatnonzero(steps == n_steps)
        for first in range(0, len(members), LANES):
            group = members[first:first + LANES]
            noise = np.empty((len(group), n_steps + 1, 3))
            for row, i in enumerate(group):
                rate, density = imu[i]
                noise[row] = gyro_noise(int(values["imu_seed"][i]), n_steps + 1, density, rate)
            out = np.empty((len(group), N_RESULTS))
            simulate_lanes(P[group], X0[group], noise, int(n_steps), d.threshold_deg,
                           d.final_window, out)
            results[group] = out
    return results


def run_case_drake(d: SweepDescription, values: dict, base: ClosedLoopConfig | None = None
                   ) -> np.ndarray:
    """One case on the Drake diagram (the reference), with the batch engine's verdict rules
    applied to its logs (drake_systems.batch's docstring)."""
    from diagrams.closed_loop import SimulationFault, build_closed_loop, simulate

    config = case_config(d, values, base)
    closed_loop = build_closed_loop(config)
    try:
        logs = simulate(closed_loop)
    except SimulationFault as fault:
        logs = fault.logs
    return verdict_from_logs(closed_loop, logs, d.threshold_deg, d.final_window, d.duration)


def verdict_from_logs(closed_loop, logs, threshold_deg: float, final_window: float,
                      duration: float) -> np.ndarray:
    """The verdict (RESULT_COLUMNS) of a Drake run from its logged state and wrench."""
    from drake_systems.batch import (
        CHART_LIMIT,
        CHART_LIMIT_DEG,
        CONVERGED,
        DIVERGED,
        NOT_SETTLED,
        TURNED_OVER_DEG,
    )

    plant = closed_loop.sam.plant
    context = plant.CreateDefaultContext()
    platform = plant.GetBodyByName("platform")
    chain = plant.GetBodyByName("chain")
    t = logs.time
    state = logs["state"]
    h = 1.0 / closed_loop.config.imu.rate_hz
    n_steps = int(round(duration / h))
    swing = np.empty(len(t))
    status = CONVERGED
    end = len(t)
    for k in range(len(t)):
        plant.SetPositions(context, state[k, :6])
        cos_b = platform.EvalPoseInWorld(context).rotation().matrix()[2, 2]
        cos_c = chain.EvalPoseInWorld(context).rotation().matrix()[2, 2]
        c = min(cos_b, cos_c)
        swing[k] = math.degrees(math.acos(min(1.0, c)))
        if not np.isfinite(state[k]).all() or swing[k] > TURNED_OVER_DEG:
            status, end = DIVERGED, k
            break
        if max(abs(state[k, 1]), abs(state[k, 4])) > math.radians(CHART_LIMIT_DEG):
            status, end = CHART_LIMIT, k
            break
    if end == len(t) and len(t) < n_steps + 1:  # stopped early by a non-finite value
        status = DIVERGED
    swing = swing[:end]
    wrench = logs["wrench"][1:end + 1] if status == CONVERGED else logs["wrench"][1:end]
    force2 = np.sum(wrench[:, :3] ** 2, axis=1)
    torque2 = np.sum(wrench[:, 3:] ** 2, axis=1)
    above = np.flatnonzero(swing > threshold_deg)
    first_final = max(0, n_steps - int(round(final_window / h)))
    final = swing[first_final:] if status < DIVERGED else np.array([0.0])
    if status < DIVERGED:
        status = CONVERGED if final.max() <= threshold_deg else NOT_SETTLED
    if status >= DIVERGED or (len(above) and above[-1] >= n_steps):
        settling = math.nan
    else:
        settling = 0.0 if len(above) == 0 else (above[-1] + 1) * h
    return np.array([status, settling, final.max(), swing.max() if len(swing) else 0.0,
                     math.sqrt(force2.max()) if len(force2) else 0.0,
                     math.sqrt(torque2.max()) if len(torque2) else 0.0,
                     h * force2.sum(), h * torque2.sum(), t[end - 1] if end else 0.0])


# ----------------------------------------------------------------------------------------
# Results on disk.

def chunk_path(out: Path, chunk: int) -> Path:
    return out / "chunks" / f"chunk-{chunk:06d}.parquet"


def write_chunk(out: Path, chunk: int, table: dict[str, np.ndarray]) -> Path:
    """Write one chunk atomically (a temporary file renamed into place)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = chunk_path(out, chunk)
    temporary = path.with_suffix(".tmp")
    pq.write_table(pa.table({k: np.asarray(v) for k, v in table.items()}), temporary)
    os.replace(temporary, path)
    return path


def finished_chunks(out: Path) -> set[int]:
    return {int(p.stem.split("-")[1]) for p in (out / "chunks").glob("chunk-*.parquet")}


def read_results(out: Path):
    """All finished rows, sorted by case, as a dict of numpy columns."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((out / "chunks").glob("chunk-*.parquet"))
    if not files:
        return {}
    table = pa.concat_tables([pq.read_table(f) for f in files])
    columns = {name: table.column(name).to_numpy() for name in table.column_names}
    order = np.argsort(columns["case"], kind="stable")
    return {name: values[order] for name, values in columns.items()}


def _prepare_out(out: Path, d: SweepDescription, engine: str, resume: bool) -> None:
    meta_path = out / "sweep.json"
    meta = {"description": d.to_dict(), "digest": d.digest(), "engine": engine,
            "n_cases": d.n_cases, "n_chunks": d.n_chunks}
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        if not resume:
            raise ConfigError(f"{out} already holds a sweep: pass --resume to finish it or "
                              "choose another --out")
        if old["digest"] != meta["digest"] or old["engine"] != engine:
            raise ConfigError(f"{out} holds a different sweep (description or engine "
                              "changed): cannot resume it with this one")
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    meta_path.write_text(json.dumps(meta, indent=2, default=str) + "\n")


# ----------------------------------------------------------------------------------------
# Running.

def chunk_order(n_chunks: int) -> list[int]:
    """The order chunks run in: strided over the whole sweep (i * stride mod n, the stride
    coprime with n near n / golden ratio), so that a sweep stopped part-way has sampled all
    of it, not just its first grid rows. The results do not depend on it."""
    stride = max(1, round(n_chunks / 1.618))
    while math.gcd(stride, n_chunks) != 1:
        stride += 1
    return [(i * stride) % n_chunks for i in range(n_chunks)]


def run_sweep(d: SweepDescription, out: Path, *, engine: str = "batch", workers: int | None = None,
              scheduler: str | None = None, resume: bool = False, max_chunks: int | None = None,
              progress: bool = True) -> dict:
    """Run the missing chunks of a sweep into `out` and write the summary when complete.
    max_chunks stops after that many new chunks (an interruption, for tests)."""
    out.mkdir(parents=True, exist_ok=True)
    _prepare_out(out, d, engine, resume)
    done = finished_chunks(out)
    todo = [c for c in chunk_order(d.n_chunks) if c not in done]
    if max_chunks is not None:
        todo = todo[:max_chunks]
    done_cases = sum(min(d.chunk_size, d.n_cases - c * d.chunk_size) for c in done)
    bar = _progress(d.n_cases, done_cases, progress)
    description = d.to_dict()
    started = time.perf_counter()
    ran_cases = 0
    workers = os.cpu_count() if workers is None else workers
    if scheduler is None and workers == 0:
        for chunk in todo:
            table = run_chunk(description, chunk, engine)
            write_chunk(out, chunk, table)
            ran_cases += len(table["case"])
            bar.update(len(table["case"]))
    else:
        ran_cases = _run_dask(description, todo, engine, out, workers, scheduler, bar)
    bar.close()
    elapsed = time.perf_counter() - started
    complete = len(finished_chunks(out)) == d.n_chunks
    report = {"complete": complete, "ran_cases": ran_cases, "elapsed_s": elapsed,
              "cases_per_s": ran_cases / elapsed if elapsed > 0 else math.nan}
    if complete:
        report["summary"] = write_summary(out, d)
    return report


def _run_dask(description, todo, engine, out, workers, scheduler, bar) -> int:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster)
    else:
        client = Client(scheduler)
    ran = 0
    try:
        n_workers = max(1, len(client.scheduler_info()["workers"]))
        pending = iter(todo)
        in_flight = as_completed()
        for chunk in itertools.islice(pending, 2 * n_workers):
            in_flight.add(client.submit(run_chunk, description, chunk, engine, key=f"chunk-{chunk}"
                                        f"-{time.time_ns()}", pure=False))
        for future in in_flight:
            table = future.result()
            chunk = int(table["case"][0]) // description["chunk_size"]
            write_chunk(out, chunk, table)
            ran += len(table["case"])
            bar.update(len(table["case"]))
            future.release()
            for chunk in itertools.islice(pending, 1):
                in_flight.add(client.submit(run_chunk, description, chunk, engine,
                                            key=f"chunk-{chunk}-{time.time_ns()}", pure=False))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return ran


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="case", unit_scale=True, smoothing=0.05,
                file=sys.stderr, desc="sweep")


# ----------------------------------------------------------------------------------------
# Summary.

def write_summary(out: Path, d: SweepDescription, max_maps: int = 12, worst: int = 20) -> dict:
    """summary.json, worst_cases.csv and settling-time maps over pairs of grid axes."""
    from drake_systems.batch import STATUS_NAMES

    table = read_results(out)
    status = table["status"]
    n = len(status)
    counts = {name: int(np.sum(status == i)) for i, name in enumerate(STATUS_NAMES)}
    settling = table["settling_time_s"]
    converged = status == 0
    order = np.lexsort((-np.nan_to_num(settling, nan=np.inf), -(status != 0).astype(int)))
    axes = [k for k in table if k in AXES]
    worst_rows = [{"case": int(table["case"][i]), "status": STATUS_NAMES[int(status[i])],
                   **{k: float(table[k][i]) for k in axes},
                   **{k: float(table[k][i]) for k in RESULT_COLUMNS[1:]}}
                  for i in order[:worst]]
    summary = {
        "name": d.name, "cases": n, "counts": counts,
        "share_converged": counts["converged"] / n if n else math.nan,
        "all_converged": counts["converged"] == n,
        "settling_time_s": {
            "max": float(np.nanmax(settling[converged])) if converged.any() else None,
            "median": float(np.nanmedian(settling[converged])) if converged.any() else None},
        "peak_force_N_max": float(table["peak_force_N"].max()),
        "peak_torque_Nm_max": float(table["peak_torque_Nm"].max()),
        "worst_cases": worst_rows,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    _write_worst_csv(out / "worst_cases.csv", worst_rows)
    summary["maps"] = [str(p) for p in _settling_maps(out, d, table, max_maps)]
    return summary


def _write_worst_csv(path: Path, rows: list[dict]) -> None:
    import csv

    if not rows:
        path.write_text("")
        return
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _settling_maps(out: Path, d: SweepDescription, table: dict, max_maps: int) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = [name for name, values in d.grid.items() if len(values) > 1]
    pairs = list(itertools.combinations(axes, 2))[:max_maps]
    if not pairs:
        return []
    (out / "maps").mkdir(exist_ok=True)
    # a case that did not settle counts as the full duration
    settling = np.where(table["status"] == 0, table["settling_time_s"], d.duration)
    paths = []
    for x_name, y_name in pairs:
        xs, ys = np.asarray(d.grid[x_name]), np.asarray(d.grid[y_name])
        ix = np.searchsorted(xs, table[x_name])
        iy = np.searchsorted(ys, table[y_name])
        cell = iy * len(xs) + ix
        worst = np.full(len(xs) * len(ys), np.nan)
        median = np.full(len(xs) * len(ys), np.nan)
        order = np.argsort(cell, kind="stable")
        cells, starts = np.unique(cell[order], return_index=True)
        for c, group in zip(cells, np.split(settling[order], starts[1:]), strict=True):
            worst[c], median[c] = group.max(), np.median(group)
        failed = np.bincount(cell, weights=table["status"] != 0, minlength=len(xs) * len(ys))
        figure, panels = plt.subplots(1, 2, figsize=(11, 4.5))
        for panel, values, what in ((panels[0], worst, "worst"), (panels[1], median, "median")):
            mesh = panel.pcolormesh(xs, ys, values.reshape(len(ys), len(xs)), shading="nearest",
                                    cmap="viridis")
            figure.colorbar(mesh, ax=panel, label=f"{what} settling time [s]")
            for c in np.flatnonzero(failed):
                panel.text(xs[c % len(xs)], ys[c // len(xs)], str(int(failed[c])), color="red",
                           ha="center", va="center")
            panel.set_xlabel(f"{x_name} [{AXES[x_name][2]}]")
            panel.set_ylabel(f"{y_name} [{AXES[y_name][2]}]")
            panel.set_title(f"{what} over the other axes")
        figure.suptitle(f"{d.name}: settling time to {d.threshold_deg:g} deg (red: number of "
                        f"cases not converged; those count as {d.duration:g} s)")
        figure.tight_layout()
        path = out / "maps" / f"settling_{x_name}__{y_name}.png"
        figure.savefig(path, dpi=90)
        plt.close(figure)
        paths.append(path)
    return paths


# ----------------------------------------------------------------------------------------

def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="sam-damping sweep", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("description", help="sweep description (.toml, .yaml)")
    parser.add_argument("--out", required=True, help="output folder")
    parser.add_argument("--resume", action="store_true", help="finish an interrupted sweep")
    parser.add_argument("--engine", choices=("batch", "drake"), default="batch")
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes of the embedded cluster (default: all cores; "
                             "0: run in this process)")
    parser.add_argument("--scheduler", default=None, help="address of a Dask scheduler")
    parser.add_argument("--max-chunks", type=int, default=None,
                        help="stop after this many new chunks (resume later)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        description = load_description(args.description)
    except ConfigError as error:
        print(f"sam-damping sweep: {error}", file=sys.stderr)
        return 2
    out = Path(args.out)
    try:
        report = run_sweep(description, out, engine=args.engine, workers=args.workers,
                           scheduler=args.scheduler, resume=args.resume,
                           max_chunks=args.max_chunks, progress=not args.no_progress)
    except ConfigError as error:
        print(f"sam-damping sweep: {error}", file=sys.stderr)
        return 2
    print(f"{report['ran_cases']} cases in {report['elapsed_s']:.1f} s "
          f"({report['cases_per_s']:.1f} cases/s)")
    if not report["complete"]:
        print(f"incomplete: {len(finished_chunks(out))} of {description.n_chunks} chunks; "
              "run again with --resume")
        return 0
    summary = report["summary"]
    print(f"{summary['cases']} cases: " + ", ".join(f"{k} {v}" for k, v in
                                                   summary["counts"].items()))
    print(f"share converged {summary['share_converged']:.6f}; all converged: "
          f"{summary['all_converged']}; summary in {out / 'summary.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
