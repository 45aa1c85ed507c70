"""What the crane and arm scenarios (crane_travel, arm_jerk, winch) share: the --crane and
--arm options, and running a set of controllers on one configuration."""

from __future__ import annotations

import argparse

from diagrams.config import ClosedLoopConfig, config_to_dict
from scenarios import results
from scenarios.common import label, run, with_controller


def add_crane_arm_arguments(parser: argparse.ArgumentParser, *, crane: str, arm: str) -> None:
    group = parser.add_argument_group("crane and arm (native twin or FMU)")
    group.add_argument("--crane", default=crane, metavar="native|PATH.fmu",
                       help=f"the crane: the native Drake twin or a crane FMU (default {crane})")
    group.add_argument("--arm", default=arm, metavar="none|native|PATH.fmu",
                       help=f"the arm: none, the native twin or an arm FMU (default {arm})")


def apply_crane_arm(config: ClosedLoopConfig, args, crane_parameters: dict,
                    arm_parameters: dict) -> ClosedLoopConfig:
    """Set the crane and arm sources and their profile parameters (l1_start = plant.l1)."""
    config.crane.source = args.crane
    config.arm.source = args.arm
    config.crane.parameters = {"l1_start": config.plant.l1, **crane_parameters}
    config.arm.parameters = dict(arm_parameters)
    return config.validate()


def run_controllers(scenario: str, config: ClosedLoopConfig, kinds, out, *, onset: float,
                    csv_every: int = 1, title: str = "", variants: dict | None = None,
                    html: bool = False) -> dict:
    """Run each controller kind, write CSV per run, the plot and summary.json; return metrics.

    variants: more runs, name -> (label, configuration), after the kinds. html: also a
    Meshcat recording of the proposed controller's run (else the last run's).
    """
    runs, summary, labels = {}, {}, {}
    todo = [(kind, label(kind), with_controller(config, kind)) for kind in kinds]
    todo += [(name, text, variant) for name, (text, variant) in (variants or {}).items()]
    for kind, text, variant in todo:
        trajectories, seconds = run(variant, out, kind, csv_every=csv_every)
        labels[kind] = text
        runs[text] = trajectories
        metrics = results.swing_metrics(trajectories, onset=onset)
        metrics["wall_time_s"] = seconds
        metrics["real_time_factor"] = config.simulation.duration / seconds
        summary[kind] = metrics
    results.plot_runs(out / f"{scenario}.png", runs, title)
    if html:
        from scenarios.visualize import save_html

        shown = "proposed" if "proposed" in labels else kind
        save_html(next(v for k, _, v in todo if k == shown), runs[labels[shown]],
                  out / f"{scenario}.html")
    results.write_json(out / "summary.json", {
        "scenario": scenario, "crane": config.crane.source, "arm": config.arm.source,
        "controllers": summary, "cutoff_hz": config.cutoff_hz(),
        "config": config_to_dict(config)})
    print(results.format_table({labels[k]: v for k, v in summary.items()}))
    print(f"results in {out}")
    return summary
