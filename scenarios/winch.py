"""Winch: the chain length changes from 6 m to 4 m and then to 10 m during the run while the
platform swings: the passive system, the proposed controller with fixed gains (designed at
6 m) and with gains scheduled on the chain length (a schedule over 4..10 m designed by
`synthesis.schedule` at --sigma, or the schedule of a --gains file). Both controllers read
the current chain length from the winch. The crane is the native twin or a crane FMU
(--crane), an arm may ride along (--arm). Writes CSV, PNG and summary.json, and prints the
summary."""

from __future__ import annotations

import argparse
import copy

from scenarios import results
from scenarios.common import add_common_arguments, config_from_args, report_errors
from scenarios.crane_arm_runs import add_crane_arm_arguments, apply_crane_arm, run_controllers


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sam-damping simulate winch", description=__doc__)
    winch = p.add_argument_group("winch")
    winch.add_argument("--l1-targets", type=float, nargs=2, default=[4.0, 10.0],
                       metavar=("FIRST", "SECOND"), help="chain lengths [m] (4 10)")
    winch.add_argument("--winch-starts", type=float, nargs=2, default=[10.0, 40.0],
                       metavar=("FIRST", "SECOND"), help="winch move starts [s] (10 40)")
    winch.add_argument("--swing-deg", type=float, default=5.0,
                       help="initial swing of the chain [deg] (5)")
    winch.add_argument("--push-at", type=float, default=60.0,
                       help="a 30 N s push along x at this time [s], after the second winch "
                            "move (60); the summary's settling times count from it")
    winch.add_argument("--sigma", type=float, default=5e-6,
                       help="effort weight of the scheduled design (5e-6), unless --gains "
                            "holds a schedule")
    add_crane_arm_arguments(p, crane="native", arm="none")
    add_common_arguments(p, duration=90.0)
    return p


@report_errors
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    config = config_from_args(args, duration=90.0)
    config.initial.joint1_deg = [args.swing_deg, 0.0]
    apply_crane_arm(config, args, {"winch_start_1": args.winch_starts[0],
                                   "l1_target_1": args.l1_targets[0],
                                   "winch_start_2": args.winch_starts[1],
                                   "l1_target_2": args.l1_targets[1]}, {"jerk_start": 1e9})
    out = results.output_dir("winch", args.out)
    print(f"winch: l1 {config.plant.l1:g} -> {args.l1_targets[0]:g} m at "
          f"{args.winch_starts[0]:g} s -> {args.l1_targets[1]:g} m at {args.winch_starts[1]:g} s, "
          f"crane {args.crane}")
    onset = 0.0
    if args.push_at < config.simulation.duration:  # else no push: settling from the start
        config.push.impulse, config.push.start = 30.0, args.push_at
        onset = args.push_at
    config.controller.l1_from_winch = True
    scheduled = copy.deepcopy(config)
    if scheduled.controller.schedule is None:
        from synthesis.schedule import design_schedule

        scheduled.controller.schedule = design_schedule(args.sigma)[0].table()
    scheduled.controller.scheduled = True
    scheduled.controller.kind = "proposed"
    variants = {"scheduled": ("proposed, scheduled gains", scheduled.validate())}
    run_controllers("winch", config, ("off", "proposed"), out, onset=onset,
                    csv_every=args.csv_every, html=args.html, variants=variants,
                    title="winch 6 -> 4 -> 10 m: fixed and scheduled gains")
    return 0
