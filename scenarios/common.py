"""Arguments, configuration and running shared by the scenario scripts."""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

from diagrams.closed_loop import (
    SimulationFault,
    Trajectories,
    build_closed_loop,
    make_simulator,
    simulate,
)
from diagrams.config import ClosedLoopConfig, apply_gains_file, load_config
from diagrams.crane_arm import close_fmus
from drake_systems.validation import ConfigError
from scenarios import results

CONTROLLER_LABELS = {"off": "passive", "proposed": "proposed (IMU only)",
                     "ideal": "ideal (knows v_b)"}


def add_common_arguments(parser: argparse.ArgumentParser, *, duration: float) -> None:
    group = parser.add_argument_group("run")
    group.add_argument("--config", metavar="FILE",
                       help="TOML or YAML configuration (sections plant, imu, controller, push, "
                            "initial, simulation); command-line options override it")
    group.add_argument("--duration", type=float, default=None,
                       help=f"simulated time [s] (default {duration:g})")
    group.add_argument("--out", metavar="DIR",
                       help="results folder (default results/<scenario>/<timestamp>/)")
    group.add_argument("--html", action="store_true",
                       help="also save a Meshcat recording of the run as a self-contained HTML "
                            "page")
    group.add_argument("--csv-every", type=int, default=1, metavar="N",
                       help="write every N-th logged sample to the CSV (default 1: all, at the "
                            "IMU rate)")
    gains = parser.add_argument_group("controller")
    gains.add_argument("--gains", metavar="RESULT.json",
                       help="gains from a synthesis result file (Kv, Kw, cutoff_hz)")
    gains.add_argument("--Kv", type=float, help="force gain [N s/m]")
    gains.add_argument("--Kw", type=float, help="torque gain [N m s/rad]")
    gains.add_argument("--cutoff-hz", type=float,
                       help="low-pass cut-off [Hz] (default: SPEC's rule, half-way between the "
                            "model's two mode frequencies)")
    gains.add_argument("--nu-slow-hz", type=float,
                       help="measured slow-mode frequency [Hz] (with --nu-fast-hz: cut-off "
                            "half-way between them)")
    gains.add_argument("--nu-fast-hz", type=float, help="measured fast-mode frequency [Hz]")
    gains.add_argument("--continuous", action="store_true",
                       help="continuous controller and noise-free IMU instead of the discrete "
                            "one at the IMU rate")
    plant = parser.add_argument_group("plant and IMU")
    plant.add_argument("--l1", type=float, help="chain length [m] (default 6)")
    plant.add_argument("--rate-hz", type=float, help="IMU and controller rate [Hz] (default 400)")
    plant.add_argument("--seed", type=int, help="IMU noise seed (default 0)")


def config_from_args(args, *, duration: float) -> ClosedLoopConfig:
    """The configuration: file (if any), then the command-line overrides, validated."""
    config = load_config(args.config) if args.config else ClosedLoopConfig()
    config.simulation.duration = args.duration if args.duration is not None else (
        config.simulation.duration if args.config else duration)
    c = config.controller
    if args.gains:
        c.gains_file = args.gains
        apply_gains_file(config)
    if args.Kv is not None:
        c.Kv = args.Kv
    if args.Kw is not None:
        c.Kw = args.Kw
    if args.cutoff_hz is not None:
        c.cutoff_hz, c.nu_slow_hz, c.nu_fast_hz = args.cutoff_hz, None, None
    if args.nu_slow_hz is not None or args.nu_fast_hz is not None:
        c.cutoff_hz, c.nu_slow_hz, c.nu_fast_hz = None, args.nu_slow_hz, args.nu_fast_hz
    if args.continuous:
        c.discrete = False
    if args.l1 is not None:
        config.plant.l1 = args.l1
    if args.rate_hz is not None:
        config.imu.rate_hz = args.rate_hz
    if args.seed is not None:
        config.imu.seed = args.seed
    return config.validate()


def with_controller(config: ClosedLoopConfig, kind: str) -> ClosedLoopConfig:
    variant = copy.deepcopy(config)
    variant.controller.kind = kind
    return variant.validate()


def run(config: ClosedLoopConfig, out: Path, name: str, *, csv_every: int = 1):
    """Simulate one configuration; write its CSV (also what was computed before a fault).

    Returns (trajectories, wall-clock seconds). A fault is re-raised after the partial CSV
    is written.
    """
    closed_loop = build_closed_loop(config)
    try:
        simulator = make_simulator(closed_loop)
        start = time.perf_counter()
        try:
            trajectories = simulate(closed_loop, simulator=simulator)
        except SimulationFault as fault:
            path = results.write_csv(out / f"{name}_partial.csv", fault.logs, every=csv_every)
            raise SimulationFault(f"{name}: {fault} (signals up to then in {path})", fault.time,
                                  fault.logs) from fault
        seconds = time.perf_counter() - start
    finally:
        close_fmus(closed_loop.systems)  # terminate and free the FMUs of the run, if any
    results.write_csv(out / f"{name}.csv", trajectories, every=csv_every)
    return trajectories, seconds


def report_errors(function):
    """Turn configuration errors and simulation faults into a message and exit status 2/1."""

    def wrapper(argv=None):
        try:
            return function(argv)
        except ConfigError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
        except SimulationFault as fault:
            print(f"error: {fault}", file=sys.stderr)
            return 1

    wrapper.__doc__ = function.__doc__
    wrapper.__name__ = function.__name__
    return wrapper


def label(kind: str) -> str:
    return CONTROLLER_LABELS[kind]


__all__ = ["Trajectories", "add_common_arguments", "config_from_args", "label", "report_errors",
           "run", "with_controller"]
