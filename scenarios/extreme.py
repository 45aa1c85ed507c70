"""Extreme: every joint angle starts at 45 deg (both swing angles of the chain, roll and pitch
of link 2) with the proposed IMU-only controller; shows every state converging and prints, per
state, its initial value, its largest value over the last 10 s and whether it converged."""

from __future__ import annotations

import argparse

import matplotlib.pyplot as plt
import numpy as np

from diagrams.config import config_to_dict
from drake_systems.sam_plant import STATE_NAMES
from scenarios import results
from scenarios.common import (
    add_common_arguments,
    config_from_args,
    report_errors,
    run,
    with_controller,
)

ANGLE_TOLERANCE_DEG = 0.5  # [deg] a joint angle has converged when it stays below this
RATE_TOLERANCE_DEG_S = 0.5  # [deg/s] likewise for a joint rate


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sam-damping simulate extreme", description=__doc__)
    p.add_argument("--angle-deg", type=float, default=45.0,
                   help="initial value of every joint angle [deg] (default 45)")
    p.add_argument("--controller", choices=("proposed", "ideal", "off"), default="proposed",
                   help="controller (default proposed)")
    add_common_arguments(p, duration=90.0)
    return p


@report_errors
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    config = config_from_args(args, duration=90.0)
    a = args.angle_deg
    config.initial.joint1_deg = [a, a]
    config.initial.joint2_deg = [a, a, 0.0]
    config = with_controller(config, args.controller)
    out = results.output_dir("extreme", args.out)
    trajectories, seconds = run(config, out, "extreme", csv_every=args.csv_every)
    t = trajectories.time
    state = trajectories["state"]
    last = t >= t[-1] - 10.0
    rows = []
    # The angles hook_spin and joint2_yaw have no restoring force of their own: the hook
    # spins freely, and the yaw hold brings back the platform's yaw, which is (at rest) their
    # sum. Their angles are shown, not judged; their rates are judged like all others.
    judged = [i for i, name in enumerate(STATE_NAMES) if name not in ("hook_spin", "joint2_yaw")]
    converged_all = True
    for i, name in enumerate(STATE_NAMES):
        scale = np.degrees(1.0)
        tolerance = ANGLE_TOLERANCE_DEG if i < 6 else RATE_TOLERANCE_DEG_S
        final = float(np.abs(state[last, i]).max() * scale)
        ok = final < tolerance if i in judged else None
        converged_all &= ok is not False
        rows.append({"state": name, "initial": float(state[0, i] * scale), "final_max": final,
                     "converged": ok})
    metrics = results.swing_metrics(trajectories, onset=0.0)
    metrics["all_swing_states_converged"] = converged_all
    metrics["wall_time_s"] = seconds
    results.write_json(out / "summary.json", {"scenario": "extreme", "states": rows,
                                              "controller": metrics,
                                              "config": config_to_dict(config)})
    figure, axes = plt.subplots(2, 1, figsize=(10, 8), sharex=True)
    for i, name in enumerate(STATE_NAMES[:6]):
        axes[0].plot(t, np.degrees(state[:, i]), label=name)
        axes[1].plot(t, np.degrees(state[:, 6 + i]), label=STATE_NAMES[6 + i])
    axes[0].set_ylabel("joint angle [deg]")
    axes[1].set_ylabel("joint rate [deg/s]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title(f"all joint angles from {a:g} deg, {args.controller} controller")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.legend(loc="upper right", ncol=2, fontsize=8)
    figure.tight_layout()
    figure.savefig(out / "extreme.png", dpi=110)
    plt.close(figure)
    print(f"extreme: every joint angle from {a:g} deg, {args.controller} controller, "
          f"{config.simulation.duration:g} s")
    print(f"{'state':<18}{'initial':>12}{'max |.| last 10 s':>20}  converged")
    for row in rows:
        unit = "deg" if not row["state"].startswith("d") else "deg/s"
        verdict = {True: "yes", False: "NO", None: "(not judged)"}[row["converged"]]
        print(f"{row['state']:<18}{row['initial']:>12.3f}{row['final_max']:>14.4f} {unit:<5}"
              f"  {verdict}")
    print("every swing state converged" if converged_all else "NOT every swing state converged")
    print(f"results in {out}")
    if args.html:
        from scenarios.visualize import save_html

        save_html(config, trajectories, out / "extreme.html")
    return 0 if converged_all else 1
