"""Push: the platform hangs at rest and gets a horizontal force pulse of a given impulse and
direction; the passive system, the proposed IMU-only controller and the ideal controller (which
knows the platform velocity) run on the same push. Writes time series (CSV), plots (PNG) and
summary.json, and prints the summary table."""

from __future__ import annotations

import argparse
import sys

from diagrams.config import config_to_dict
from scenarios import results
from scenarios.common import (
    add_common_arguments,
    config_from_args,
    label,
    report_errors,
    run,
    with_controller,
)

CONTROLLERS = ("off", "proposed", "ideal")
DEFAULT_IMPULSE = 30.0  # [N s]


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sam-damping simulate push", description=__doc__)
    push = p.add_argument_group("push")
    push.add_argument("--impulse", type=float,
                      help=f"impulse [N s] (default {DEFAULT_IMPULSE:g}, or the config's)")
    push.add_argument("--direction-deg", type=float,
                      help="direction in the platform's x-y plane from x towards y [deg] "
                           "(default 0, or the config's)")
    push.add_argument("--start", type=float, help="push start [s] (default 1, or the config's)")
    push.add_argument("--push-duration", type=float,
                      help="push duration [s] (default 0.2, or the config's)")
    p.add_argument("--controllers", default=",".join(CONTROLLERS),
                   help="comma-separated subset of off,proposed,ideal (default all three)")
    add_common_arguments(p, duration=60.0)
    return p


@report_errors
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    config = config_from_args(args, duration=60.0)
    if config.push.impulse == 0.0 and args.impulse is None:
        config.push.impulse = DEFAULT_IMPULSE  # a push scenario pushes
    for name, value in (("impulse", args.impulse), ("direction_deg", args.direction_deg),
                        ("start", args.start), ("duration", args.push_duration)):
        if value is not None:
            setattr(config.push, name, value)
    config.validate()
    kinds = [k.strip() for k in args.controllers.split(",") if k.strip()]
    for kind in kinds:
        if kind not in CONTROLLERS:
            print(f"error: --controllers: {kind!r} is not one of {', '.join(CONTROLLERS)}",
                  file=sys.stderr)
            return 2
    out = results.output_dir("push", args.out)
    runs, summary = {}, {}
    for kind in kinds:
        trajectories, seconds = run(with_controller(config, kind), out, kind,
                                    csv_every=args.csv_every)
        runs[label(kind)] = trajectories
        metrics = results.swing_metrics(trajectories, onset=config.push.start)
        metrics["wall_time_s"] = seconds
        metrics["real_time_factor"] = config.simulation.duration / seconds
        summary[kind] = metrics
    results.plot_runs(out / "push.png", runs,
                      f"push of {config.push.impulse:g} N s at {config.push.direction_deg:g} deg, "
                      f"l1 = {config.plant.l1:g} m")
    results.write_json(out / "summary.json", {
        "scenario": "push", "controllers": summary, "cutoff_hz": config.cutoff_hz(),
        "config": config_to_dict(config)})
    if args.html:
        from scenarios.visualize import save_html

        save_html(config, runs[label(kinds[-1] if "proposed" not in kinds else "proposed")],
                  out / "push.html")
    print(f"push: {config.push.impulse:g} N s at {config.push.direction_deg:g} deg, "
          f"Kv = {config.controller.Kv:g} N s/m, Kw = {config.controller.Kw:g} N m s/rad, "
          f"cut-off {config.cutoff_hz():.4f} Hz")
    print(results.format_table({label(k): v for k, v in summary.items()}))
    print(f"results in {out}")
    return 0
