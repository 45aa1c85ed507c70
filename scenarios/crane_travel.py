"""Crane travel: the crane moves the suspension point several metres (trapezoidal speed
profile with acceleration limits) and stops; the passive system against the proposed IMU-only
controller. The crane is the native twin or a crane FMU (--crane), an arm may ride along
(--arm). Writes time series (CSV), plots (PNG) and summary.json, and prints the summary."""

from __future__ import annotations

import argparse

from scenarios import results
from scenarios.common import add_common_arguments, config_from_args, report_errors
from scenarios.crane_arm_runs import add_crane_arm_arguments, apply_crane_arm, run_controllers


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sam-damping simulate crane_travel", description=__doc__)
    travel = p.add_argument_group("travel")
    travel.add_argument("--distance", type=float, default=5.0, help="travel along Wx [m] (5)")
    travel.add_argument("--start", type=float, default=5.0, help="travel start [s] (5)")
    travel.add_argument("--max-speed", type=float, default=0.5, help="[m/s] (0.5)")
    travel.add_argument("--max-acceleration", type=float, default=0.25, help="[m/s2] (0.25)")
    add_crane_arm_arguments(p, crane="native", arm="none")
    add_common_arguments(p, duration=60.0)
    return p


@report_errors
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    config = config_from_args(args, duration=60.0)
    apply_crane_arm(config, args, {"travel_x": args.distance, "travel_start": args.start,
                                   "travel_max_speed": args.max_speed,
                                   "travel_max_acceleration": args.max_acceleration},
                    {"jerk_start": 1e9})
    out = results.output_dir("crane_travel", args.out)
    print(f"crane_travel: {args.distance:g} m from t = {args.start:g} s, crane {args.crane}, "
          f"arm {args.arm}")
    run_controllers("crane_travel", config, ("off", "proposed"), out, onset=args.start,
                    csv_every=args.csv_every, html=args.html,
                    title=f"crane travel {args.distance:g} m, l1 = {config.plant.l1:g} m")
    return 0
