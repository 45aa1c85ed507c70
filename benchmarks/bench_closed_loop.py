"""Real-time factor of the 60 s push scenario: the 3-D plant with the discrete 400 Hz IMU and
controller, beside the same loop with the continuous controller, measured side by side in one
run (interleaved repeats, medians). Aim: >= 40x real time for the discrete loop.

    python benchmarks/bench_closed_loop.py [--repeats 5] [--duration 60]
"""

from __future__ import annotations

import argparse
import statistics
import time

from diagrams.closed_loop import build_closed_loop, make_simulator, simulate
from diagrams.config import ClosedLoopConfig

VARIANTS = {
    "discrete 400 Hz, RK3 (default)": dict(discrete=True, integrator="runge_kutta3"),
    "discrete 400 Hz, RK2": dict(discrete=True, integrator="runge_kutta2"),
    "continuous controller, RK3": dict(discrete=False, integrator="runge_kutta3"),
}


def config_for(variant: dict, duration: float) -> ClosedLoopConfig:
    config = ClosedLoopConfig()
    config.controller.kind = "proposed"
    config.controller.discrete = variant["discrete"]
    config.simulation.integrator = variant["integrator"]
    config.simulation.duration = duration
    config.push.impulse = 30.0
    return config


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--duration", type=float, default=60.0, help="simulated time [s]")
    args = parser.parse_args(argv)
    loops = {name: build_closed_loop(config_for(v, args.duration))
             for name, v in VARIANTS.items()}
    seconds: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for _ in range(args.repeats):
        for name, closed_loop in loops.items():  # interleaved: the machine's noise is shared
            simulator = make_simulator(closed_loop)
            start = time.perf_counter()
            simulate(closed_loop, simulator=simulator)
            seconds[name].append(time.perf_counter() - start)
    reference = statistics.median(seconds[next(iter(VARIANTS))])
    print(f"{args.duration:g} s push scenario, {args.repeats} interleaved repeats, medians")
    print(f"{'variant':<34}{'wall [s]':>10}{'real-time factor':>18}{'time / default':>16}")
    for name, values in seconds.items():
        median = statistics.median(values)
        print(f"{name:<34}{median:>10.3f}{args.duration / median:>17.1f}x"
              f"{median / reference:>16.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
