"""Design the SAM damping gains Kv, Kw by output-feedback LQR (iterative LMIs, SPEC section 5).

  sam-damping synth --sigma 5e-6 [--cutoff-hz X] [--l1 6] [--m1 ..] [--m2 ..] [--l2 ..] --json
      one design; --json prints one JSON object (Kv, Kw, cost, iterations, seconds, solver,
      cutoff_hz, closed-loop poles and damping ratios); --output FILE writes a gains file
      that the scenarios load (schema in synthesis.results).
  sam-damping synth sweep [--points 30] [--csv PATH] [--plot PATH] [plant options]
      sigma sweep from 1e-6 to 8e-5: CSV table and PNG plot of Kv, Kw and cost.
  sam-damping synth schedule [--sigma ..] [--l1-min 4] [--l1-max 10] [--step 0.5] [--output F]
      gain schedule over the chain length l1; writes a gains file with a schedule table.
  sam-damping synth discrete [--sigma ..] [--rates-hz 400 50]
      design on the sampled loop (zero-order hold, discrete filter) at the given rates.
  sam-damping synth robust [--sigma ..] [--payload-kg 10]
      one (Kv, Kw) with a common-P guaranteed cost over l1 in 4..10 m and both masses.

Without --cutoff-hz the low-pass cut-off follows SPEC's rule from the model's two mode
frequencies (half-way between them). Units: m, kg, Hz; Kv in N s/m, Kw in N m s/rad.
"""

from __future__ import annotations

import argparse
import json
import sys

from drake_systems.validation import ConfigError
from synthesis.lyapunov import SynthesisError

DEFAULT_SIGMA = 5e-6


def _add_plant_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("plant (defaults: the nominal SAM of SPEC section 1)")
    group.add_argument("--l1", type=float, help="chain length, crane tip to hook [m] (6)")
    group.add_argument("--l2", type=float, help="hook to platform centre of mass [m] (2.2)")
    group.add_argument("--m1", type=float, help="hook mass [kg] (18.5)")
    group.add_argument("--m2", type=float, help="platform mass with arm [kg] (55)")
    group.add_argument("--joint-damping", type=float,
                       help="viscous damping of both joints [N m s/rad] (0.5)")
    group.add_argument("--cutoff-hz", type=float,
                       help="low-pass cut-off [Hz]; default: SPEC's rule from the model")


def _params(args):
    from synthesis.planar import sam_parameters

    return sam_parameters(l1=args.l1, l2=args.l2, m1=args.m1, m2=args.m2,
                          joint1_damping=args.joint_damping, joint2_damping=args.joint_damping)


def _design_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sam-damping synth", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sigma", type=float, default=DEFAULT_SIGMA,
                        help=f"effort weight, R = sigma diag(1, 10) (default {DEFAULT_SIGMA:g})")
    parser.add_argument("--structure", choices=("diagonal", "full"), default="diagonal",
                        help="structure of K (default diagonal: K = diag(Kv, Kw))")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--output", metavar="FILE",
                        help="write a gains file (JSON, schema in synthesis.results)")
    parser.add_argument("--no-check", action="store_true",
                        help="skip the independent direct-minimisation check")
    _add_plant_options(parser)
    return parser


def _design(argv: list[str]) -> int:
    args = _design_parser().parse_args(argv)
    from synthesis.planar import design_planar
    from synthesis.results import gains_record, save_gains

    design = design_planar(args.sigma, _params(args), args.cutoff_hz, structure=args.structure,
                           check=not args.no_check)
    record = design.to_dict()
    if args.structure == "full":
        record["K"] = design.result.K.tolist()
    if args.output:
        save_gains(args.output, gains_record(record))
    if args.json:
        print(json.dumps(record))
    else:
        print(f"sigma = {design.sigma:g}, cut-off = {design.cutoff_hz:.4f} Hz, "
              f"l1 = {design.params.l1:g} m")
        print(f"Kv = {design.Kv:.6g} N s/m, Kw = {design.Kw:.6g} N m s/rad, "
              f"cost trace(P) = {design.cost:.8g}")
        print(f"{design.result.iterations} ILMI iterations, {design.result.solve_seconds:.3f} s, "
              f"{design.result.solver} {design.result.solver_status}; direct check cost "
              f"{design.result.direct_cost}")
        for pole, zeta in zip(design.result.closed_loop_poles, design.result.damping_ratios,
                              strict=True):
            print(f"  pole {pole.real:+.4f} {pole.imag:+.4f}j 1/s, damping ratio {zeta:.3f}")
        if args.output:
            print(f"wrote {args.output}")
    return 0


def _sweep(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="sam-damping synth sweep",
        description="Sigma sweep of the SAM gain design: CSV table and PNG plot of Kv, Kw and "
                    "the cost trace(P) against sigma (log-spaced).")
    parser.add_argument("--points", type=int, default=30, help="number of sigma values (30)")
    parser.add_argument("--sigma-min", type=float, default=1e-6, help="smallest sigma (1e-6)")
    parser.add_argument("--sigma-max", type=float, default=8e-5, help="largest sigma (8e-5)")
    parser.add_argument("--csv", default="results/synthesis/sigma_sweep.csv", help="CSV path")
    parser.add_argument("--plot", default="results/synthesis/sigma_sweep.png", help="PNG path")
    parser.add_argument("--no-check", action="store_true",
                        help="skip the independent direct-minimisation check")
    _add_plant_options(parser)
    args = parser.parse_args(argv)
    from synthesis.sweep import plot_sweep, sigma_grid, sigma_sweep, write_csv

    designs = sigma_sweep(sigma_grid(args.points, args.sigma_min, args.sigma_max), _params(args),
                          args.cutoff_hz, check=not args.no_check)
    write_csv(args.csv, designs)
    plot_sweep(args.plot, designs)
    print(f"{'sigma':>10} {'Kv [N s/m]':>12} {'Kw [N m s/rad]':>15} {'cost':>12} {'iter':>5}")
    for d in designs:
        print(f"{d.sigma:10.3g} {d.Kv:12.5g} {d.Kw:15.5g} {d.cost:12.8g} "
              f"{d.result.iterations:5d}")
    print(f"wrote {args.csv} and {args.plot}")
    return 0


def _schedule(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="sam-damping synth schedule",
        description="Gain schedule over the chain length l1: designs on an l1 grid (each with "
                    "the model-rule cut-off at its l1), the table, and fixed (l1 = 6 m design) "
                    "vs scheduled gains at the given chain lengths (cost, linear settling time).")
    parser.add_argument("--sigma", type=float, default=DEFAULT_SIGMA, help="effort weight")
    parser.add_argument("--l1-min", type=float, default=4.0, help="shortest chain [m] (4)")
    parser.add_argument("--l1-max", type=float, default=10.0, help="longest chain [m] (10)")
    parser.add_argument("--step", type=float, default=0.5, help="grid step [m] (0.5)")
    parser.add_argument("--compare-l1", type=float, nargs="+", default=[4.0, 10.0],
                        help="chain lengths of the fixed-vs-scheduled comparison [m]")
    parser.add_argument("--output", metavar="FILE",
                        help="write a gains file with the schedule table")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    from synthesis.planar import design_planar, sam_parameters
    from synthesis.results import gains_record, save_gains
    from synthesis.schedule import compare_fixed_and_scheduled, design_schedule, l1_grid

    schedule, _ = design_schedule(args.sigma, l1_grid(args.l1_min, args.l1_max, args.step))
    nominal = design_planar(args.sigma, sam_parameters(l1=6.0))
    rows = compare_fixed_and_scheduled(schedule, (nominal.Kv, nominal.Kw), args.compare_l1)
    if args.output:
        save_gains(args.output, gains_record(nominal.to_dict(), schedule.table()))
    if args.json:
        print(json.dumps({"sigma": args.sigma, "schedule": schedule.table(),
                          "cost": schedule.cost.tolist(), "comparison": rows}))
        return 0
    print(f"gain schedule, sigma = {args.sigma:g}")
    print(f"{'l1 [m]':>7} {'Kv':>9} {'Kw':>9} {'cutoff_hz':>10} {'cost':>10}")
    for l1, Kv, Kw, cutoff, cost in zip(schedule.l1, schedule.Kv, schedule.Kw,
                                        schedule.cutoff_hz, schedule.cost, strict=True):
        print(f"{l1:7.2f} {Kv:9.4f} {Kw:9.4f} {cutoff:10.4f} {cost:10.5f}")
    print("\nfixed (l1 = 6 m design) vs scheduled gains, linearised closed loop, 5 deg swing")
    print(f"{'l1 [m]':>7} {'fixed cost':>11} {'sched cost':>11} {'fixed T_s [s]':>14} "
          f"{'sched T_s [s]':>14}")
    for row in rows:
        print(f"{row['l1']:7.2f} {row['fixed_cost']:11.5f} {row['scheduled_cost']:11.5f} "
              f"{row['fixed_settling_s']:14.2f} {row['scheduled_settling_s']:14.2f}")
    if args.output:
        print(f"wrote {args.output}")
    return 0


def _discrete(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="sam-damping synth discrete",
        description="Design on the sampled loop (plant held by a zero-order hold, discrete "
                    "filter a = exp(-h/tau), exact sampled-data cost) and compare gains and "
                    "cost with the continuous design.")
    parser.add_argument("--sigma", type=float, default=DEFAULT_SIGMA, help="effort weight")
    parser.add_argument("--rates-hz", type=float, nargs="+", default=[400.0, 50.0],
                        help="controller rates [Hz] (400 50)")
    parser.add_argument("--delay-samples", type=int, choices=(0, 1), default=0,
                        help="1: the law uses the previous sample (one period of latency)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    _add_plant_options(parser)
    args = parser.parse_args(argv)
    from synthesis.discrete import discrete_comparison

    rows = discrete_comparison(args.sigma, args.rates_hz, _params(args), args.cutoff_hz,
                               delay_samples=args.delay_samples)
    if args.json:
        print(json.dumps({"sigma": args.sigma, "delay_samples": args.delay_samples,
                          "designs": [{k: (None if v == float("inf") else v)
                                       for k, v in row.items()} for row in rows]}))
        return 0
    print(f"sigma = {args.sigma:g}, delay = {args.delay_samples} sample(s)")
    print(f"{'rate [Hz]':>10} {'Kv':>9} {'Kw':>9} {'cost':>10} {'dKv':>8} {'dKw':>8} "
          f"{'dcost':>8} {'cont. gains cost':>17}")
    for row in rows:
        rate = "continuous" if row["rate_hz"] == float("inf") else f"{row['rate_hz']:g}"
        changes = (f"{row['Kv_change']:8.2%} {row['Kw_change']:8.2%} {row['cost_change']:8.2%}"
                   if "Kv_change" in row else f"{'':8} {'':8} {'':8}")
        print(f"{rate:>10} {row['Kv']:9.4f} {row['Kw']:9.4f} {row['cost']:10.5f} {changes} "
              f"{row['continuous_gains_cost']:17.5f}")
    return 0


def _robust(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="sam-damping synth robust",
        description="One fixed (Kv, Kw) minimising a common-P guaranteed cost over l1 in 4..10 m "
                    "and the platform mass with and without payload; compared (worst-case true "
                    "cost on a dense grid) with the l1 = 6 m design and the gain schedule.")
    parser.add_argument("--sigma", type=float, default=DEFAULT_SIGMA, help="effort weight")
    parser.add_argument("--payload-kg", type=float, default=10.0, help="payload mass [kg] (10)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    from synthesis.robust import robust_comparison

    report = robust_comparison(args.sigma, payload_kg=args.payload_kg)
    if args.json:
        print(json.dumps(report))
        return 0
    print(f"sigma = {args.sigma:g}, payload {args.payload_kg:g} kg, design points l1 = "
          f"{report['design_l1']} m x m2 in {{55, {55 + args.payload_kg:g}}} kg")
    print(f"{'gains':>10} {'Kv':>9} {'Kw':>9} {'guaranteed bound':>17} {'worst true cost':>16}")
    for name in ("robust", "nominal"):
        entry = report[name]
        print(f"{name:>10} {entry['Kv']:9.4f} {entry['Kw']:9.4f} {entry['bound']:17.4f} "
              f"{report['worst_case_cost'][name]:16.5f}")
    print(f"{'schedule':>10} {'(l1)':>9} {'(l1)':>9} {'':>17} "
          f"{report['worst_case_cost']['schedule']:16.5f}")
    violation = report["max_certificate_violation"]
    print(f"largest eigenvalue of the robust certificate's Lyapunov inequality on the check "
          f"grid: {violation:.3g} ({violation / report['robust']['bound']:.1e} of the bound; "
          "<= 0 certifies, the design points are checked to 1e-6 relative)")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    handlers = {"sweep": _sweep, "schedule": _schedule, "discrete": _discrete,
                "robust": _robust}
    try:
        if argv and argv[0] in handlers:
            return handlers[argv[0]](argv[1:])
        return _design(argv)
    except (ConfigError, SynthesisError) as error:
        print(f"sam-damping synth: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

