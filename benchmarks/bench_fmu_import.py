"""Real-time factor of the arm_jerk closed loop with native crane and arm twins against the
project's crane and arm FMUs (FMI 2.0 and FMI 3.0), measured side by side in one run.

    python benchmarks/bench_fmu_import.py [--duration 20] [--repeats 3]

Each variant is built once and simulated `repeats` times; the median wall time gives the
real-time factor (simulated seconds per wall-clock second). Aim: the FMU runs at most 1.5x
slower than the native one.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from diagrams.closed_loop import build_closed_loop, make_simulator
from diagrams.config import ClosedLoopConfig
from fmu.project_fmus import build_arm_fmu, build_crane_fmu


def arm_jerk_config(crane: str, arm: str, duration: float) -> ClosedLoopConfig:
    config = ClosedLoopConfig()
    config.simulation.duration = duration
    config.crane.source, config.arm.source = crane, arm
    config.crane.parameters = {"l1_start": config.plant.l1}
    config.arm.parameters = {"jerk_start": 2.0, "moves_end": duration}
    return config.validate()


def median_wall_time(config: ClosedLoopConfig, repeats: int) -> float:
    closed_loop = build_closed_loop(config)
    times = []
    for _ in range(repeats):
        simulator = make_simulator(closed_loop)
        start = time.perf_counter()
        simulator.AdvanceTo(config.simulation.duration)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s]")
    parser.add_argument("--repeats", type=int, default=3, help="runs per variant (median)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-fmu-") as folder:
        folder = Path(folder)
        variants = {"native twins": ("native", "native")}
        for version in (2, 3):
            variants[f"FMI {version}.0 FMUs"] = (
                str(build_crane_fmu(folder / f"crane{version}.fmu", version)),
                str(build_arm_fmu(folder / f"arm{version}.fmu", version)))
        rows = {}
        for name, (crane, arm) in variants.items():
            rows[name] = median_wall_time(arm_jerk_config(crane, arm, args.duration),
                                          args.repeats)
    native = rows["native twins"]
    print(f"arm_jerk, {args.duration:g} s simulated, median of {args.repeats} runs")
    print(f"{'variant':<16} {'wall [s]':>9} {'RTF':>7} {'time / native':>14}")
    for name, wall in rows.items():
        print(f"{name:<16} {wall:9.3f} {args.duration / wall:7.2f} {wall / native:14.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
