"""Gain schedule: fixed gains (designed at l1 = 6 m) against gains scheduled on the chain length.

For each chain length (default 4 m and 10 m) the 3-D closed loop of `diagrams.closed_loop`
is released from a deflected chain (joint 1 about y, default 5 deg) twice: with the fixed
gains of the l1 = 6 m design and with the scheduled gains at that l1 (the output of
`drake_systems.scheduled_gains` at a constant l1, designed by `synthesis.schedule`). Both use
the model-rule cut-off of the plant's l1 and know l1. Prints and writes (summary.json) the
gains, the settling time (platform tilt below 5 % of its first peak), peak force and torque,
and the cost and settling time of the linearised planar loop for the same gains.

    python -m scenarios.gain_schedule [--l1 4 10] [--duration 60]
"""

from __future__ import annotations

import argparse
import copy
import sys

from diagrams.config import ClosedLoopConfig
from drake_systems.scheduled_gains import check_schedule_table, gains_at
from scenarios import results
from scenarios.common import report_errors, run


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m scenarios.gain_schedule", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sigma", type=float, default=5e-6, help="effort weight of the designs")
    p.add_argument("--l1", type=float, nargs="+", default=[4.0, 10.0],
                   help="chain lengths to compare [m] (4 10)")
    p.add_argument("--joint1-deg", type=float, default=5.0,
                   help="initial chain angle about the world y axis [deg] (5)")
    p.add_argument("--duration", type=float, default=60.0, help="simulated time [s] (60)")
    p.add_argument("--schedule", metavar="GAINS.json",
                   help="a gains file with a schedule (sam-damping synth schedule --output); "
                        "default: design one now")
    p.add_argument("--continuous", action="store_true",
                   help="continuous controller and noise-free IMU (default: discrete, 400 Hz)")
    p.add_argument("--out", metavar="DIR", help="results folder")
    return p


def _schedule_and_fixed(args):
    from synthesis.planar import design_planar, sam_parameters
    from synthesis.results import load_gains
    from synthesis.schedule import design_schedule

    if args.schedule:
        gains = load_gains(args.schedule)
        if "schedule" not in gains:
            raise SystemExit(f"{args.schedule} has no schedule table")
        return check_schedule_table(gains["schedule"]), (gains["Kv"], gains["Kw"])
    schedule, _ = design_schedule(args.sigma)
    nominal = design_planar(args.sigma, sam_parameters(l1=6.0))
    return check_schedule_table(schedule.table()), (nominal.Kv, nominal.Kw)


@report_errors
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    import numpy as np

    from synthesis.schedule import GainSchedule, compare_fixed_and_scheduled

    table, fixed = _schedule_and_fixed(args)
    out = results.output_dir("gain_schedule", args.out)
    summary = {"sigma": args.sigma, "fixed_gains": {"Kv": fixed[0], "Kw": fixed[1]},
               "schedule": {key: value.tolist() for key, value in table.items()}, "runs": []}
    schedule = GainSchedule(sigma=args.sigma, l1=table["l1"], Kv=table["Kv"], Kw=table["Kw"],
                            cutoff_hz=table["cutoff_hz"], cost=np.full(table["l1"].size, np.nan))
    linear = {row["l1"]: row for row in compare_fixed_and_scheduled(schedule, fixed, args.l1)}
    print(f"{'l1 [m]':>7} {'gains':>10} {'Kv':>8} {'Kw':>8} {'T_s 3-D [s]':>12} "
          f"{'T_s lin [s]':>12} {'cost lin':>9} {'peak F [N]':>11} {'peak T [N m]':>12}")
    for l1 in args.l1:
        Kv_s, Kw_s, _ = gains_at(table, l1)
        for name, (Kv, Kw) in (("fixed", fixed), ("scheduled", (Kv_s, Kw_s))):
            config = ClosedLoopConfig()
            config.plant.l1 = float(l1)
            config.controller.Kv, config.controller.Kw = float(Kv), float(Kw)
            config.controller.discrete = not args.continuous
            config.initial.joint1_deg = [0.0, args.joint1_deg]
            config.simulation.duration = args.duration
            config = copy.deepcopy(config).validate()
            trajectories, seconds = run(config, out, f"l1_{l1:g}_{name}", csv_every=10)
            metrics = results.swing_metrics(trajectories)
            row = linear[float(l1)]
            entry = {"l1": float(l1), "gains": name, "Kv": float(Kv), "Kw": float(Kw),
                     "cutoff_hz": config.cutoff_hz(), "wall_seconds": seconds, **metrics,
                     "linear_cost": row[f"{name}_cost"],
                     "linear_settling_time_s": row[f"{name}_settling_s"]}
            summary["runs"].append(entry)
            settling = metrics["settling_time_s"]
            settling_text = "not settled" if settling is None else f"{settling:.2f}"
            print(f"{l1:7.2f} {name:>10} {Kv:8.3f} {Kw:8.3f} {settling_text:>12} "
                  f"{entry['linear_settling_time_s']:12.2f} {entry['linear_cost']:9.4f} "
                  f"{metrics['peak_force_N']:11.2f} {metrics['peak_torque_Nm']:12.2f}")
    results.write_json(out / "summary.json", summary)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
