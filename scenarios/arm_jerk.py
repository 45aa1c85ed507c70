"""Arm jerk: the arm makes jerky point-to-point moves from t = 10 s (the published
comparison); the proposed IMU-only controller against the ideal one that knows the platform
velocity. The arm is the native twin or an arm FMU (--arm), the crane stands still (native
twin or a crane FMU, --crane). Writes CSV, PNG and summary.json, and prints the summary."""

from __future__ import annotations

import argparse

from scenarios import results
from scenarios.common import add_common_arguments, config_from_args, report_errors
from scenarios.crane_arm_runs import add_crane_arm_arguments, apply_crane_arm, run_controllers


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sam-damping simulate arm_jerk", description=__doc__)
    jerk = p.add_argument_group("arm moves")
    jerk.add_argument("--jerk-start", type=float, default=10.0, help="first move [s] (10)")
    jerk.add_argument("--moves-end", type=float, default=16.0,
                      help="no move starts at or after this time [s] (16)")
    jerk.add_argument("--move-duration", type=float, default=0.5, help="one move [s] (0.5)")
    p.add_argument("--controllers", default="proposed,ideal",
                   help="comma-separated subset of off,proposed,ideal (default proposed,ideal)")
    add_crane_arm_arguments(p, crane="native", arm="native")
    add_common_arguments(p, duration=40.0)
    return p


@report_errors
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    config = config_from_args(args, duration=40.0)
    arm = args.arm if args.arm != "none" else "native"
    args.arm = arm
    apply_crane_arm(config, args, {}, {"jerk_start": args.jerk_start,
                                       "moves_end": args.moves_end,
                                       "move_duration": args.move_duration})
    kinds = [k.strip() for k in args.controllers.split(",") if k.strip()]
    out = results.output_dir("arm_jerk", args.out)
    print(f"arm_jerk: moves from t = {args.jerk_start:g} s to {args.moves_end:g} s, "
          f"arm {args.arm}, crane {args.crane}")
    run_controllers("arm_jerk", config, kinds, out, onset=args.jerk_start,
                    csv_every=args.csv_every, html=args.html,
                    title=f"arm jerks from t = {args.jerk_start:g} s ({args.arm})")
    return 0
