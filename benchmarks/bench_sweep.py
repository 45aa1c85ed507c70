"""Sweep throughput: cases per second per core, batch engine vs the Drake diagram, side by side.

    python benchmarks/bench_sweep.py [--cases 64] [--drake-cases 4] [--repeats 3]

Both engines run the same cases: a strided sample of the published literal grid
(scenarios/sweeps/published.toml: 30 s per case at 400 Hz). Each measurement is the whole
per-case cost of a sweep worker in one process (one core): building the case's parameters,
drawing its IMU noise, simulating and deciding the verdict (Drake: building the diagram,
simulating it, reading the verdict off the logs). Prints the medians over the repeats, the
ratio, whether the two engines agreed on the common cases, the machine load while measuring,
and the projected wall time of the literal 1.36 M-case grid on this machine's cores.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

from scenarios import sweep

PUBLISHED = Path(sweep.__file__).with_name("sweeps") / "published.toml"


def _sample(d: sweep.SweepDescription, n: int) -> dict:
    """n cases spread over the grid (stride coprime with its size)."""
    stride = d.n_cases // n + 1
    while np.gcd(stride, d.n_cases) != 1:
        stride += 1
    cases = (np.arange(n, dtype=np.int64) * stride) % d.n_cases
    rows = [sweep.case_values(d, int(c), int(c) + 1) for c in cases]
    return {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}


def _time_batch(d, values, base) -> tuple[float, float, np.ndarray]:
    """(wall time, CPU time of this process, results)."""
    wall, cpu = time.perf_counter(), time.process_time()
    results = sweep._run_batch(d, values, base)
    return time.perf_counter() - wall, time.process_time() - cpu, results


def _time_drake(d, values, base, n) -> tuple[float, float, np.ndarray]:
    wall, cpu = time.perf_counter(), time.process_time()
    results = np.array([sweep.run_case_drake(d, {k: v[i] for k, v in values.items()}, base)
                        for i in range(n)])
    return time.perf_counter() - wall, time.process_time() - cpu, results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", type=int, default=64, help="cases for the batch engine")
    parser.add_argument("--drake-cases", type=int, default=4, help="cases for Drake")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cores", type=int, default=os.cpu_count(),
                        help="cores for the projection (default: this machine's)")
    args = parser.parse_args(argv)
    d = sweep.load_description(PUBLISHED)
    base = d.base_config()
    values = _sample(d, args.cases)
    _time_batch(d, {k: v[:8] for k, v in values.items()}, base)  # compile / load the cache
    load_before = os.getloadavg()[0]
    rates = {"batch": ([], []), "drake": ([], [])}  # (per wall second, per CPU second)
    for _ in range(args.repeats):
        wall, cpu, batch_results = _time_batch(d, values, base)
        rates["batch"][0].append(args.cases / wall)
        rates["batch"][1].append(args.cases / cpu)
        wall, cpu, drake_results = _time_drake(d, values, base, args.drake_cases)
        rates["drake"][0].append(args.drake_cases / wall)
        rates["drake"][1].append(args.drake_cases / cpu)
    load_after = os.getloadavg()[0]
    median = {k: (statistics.median(w), statistics.median(c)) for k, (w, c) in rates.items()}
    # Per core: cases per CPU second of the one process (the wall-clock rate is lower when
    # other processes share the core; both are printed).
    batch_rate = median["batch"][1]
    drake_rate = median["drake"][1]
    common = batch_results[:args.drake_cases]
    same_status = bool(np.array_equal(common[:, 0], drake_results[:, 0]))
    settling_gap = float(np.nanmax(np.abs(common[:, 1] - drake_results[:, 1])))
    print(f"sweep benchmark: the published grid's 30 s cases at 400 Hz "
          f"({args.repeats} repeats, medians)")
    print(f"{'engine':<8} {'cases':>6} {'cases/s per core (CPU)':>24} {'(wall)':>8} "
          f"{'CPU s per case':>15}")
    for name, n in (("batch", args.cases), ("drake", args.drake_cases)):
        wall_rate, cpu_rate = median[name]
        print(f"{name:<8} {n:>6} {cpu_rate:>24.2f} {wall_rate:>8.2f} {1 / cpu_rate:>15.4f}")
    print(f"ratio batch / drake: {batch_rate / drake_rate:.0f}")
    print(f"agreement on the {args.drake_cases} common cases: same verdicts {same_status}, "
          f"largest settling-time difference {settling_gap:.2e} s")
    print(f"load average during the run: {load_before:.2f} -> {load_after:.2f} "
          f"({os.cpu_count()} cores)")
    total = d.n_cases
    batch_wall = total / (batch_rate * args.cores)
    drake_wall = total / (drake_rate * args.cores)
    print(f"projected literal grid ({total} cases) on {args.cores} cores: batch "
          f"{batch_wall / 60:.1f} min, drake {drake_wall / 3600:.1f} h "
          f"(aim: under 60 min, i.e. >= {total / 3600 / args.cores:.0f} cases/s per core)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
