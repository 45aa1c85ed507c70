"""Benchmark of the SAM gain synthesis: ILMI against the direct minimisation, side by side.

Times (medians over repeats, in one run on one machine):
  - one synthesis at several sigma: the ILMI (no check), the direct BFGS minimisation of
    trace(P) from the same stabilising start gain, and the direct check (BFGS from the ILMI
    answer, what `check=True` adds);
  - the 30-point sigma sweep (1e-6..8e-5) for the ILMI and the direct method, both warm
    started from the neighbouring point.
It also reports, for every sweep point, the relative gap of each method to the best cost any
method found, and the table (sigma, Kv, Kw, cost) at sigma = 1e-6, 5e-6, 2e-5, 8e-5 for the
model-rule cut-off. Aims (issue 3): one ILMI synthesis < 1 s for sigma >= 5e-6, the ILMI sweep
< 20 s, every point within 1e-5 relative of the best cost.

    python benchmarks/bench_synthesis.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from synthesis.check import direct_minimize
from synthesis.ilmi import ilmi_output_feedback, stabilising_start
from synthesis.lyapunov import structure_mask
from synthesis.planar import planar_model, planar_weights
from synthesis.sweep import sigma_grid

TABLE_SIGMAS = (1e-6, 5e-6, 2e-5, 8e-5)


def _median_seconds(function, repeats: int) -> tuple[float, object]:
    times, value = [], None
    for _ in range(repeats):
        started = time.perf_counter()
        value = function()
        times.append(time.perf_counter() - started)
    return statistics.median(times), value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5, help="repeats per timing (5)")
    parser.add_argument("--points", type=int, default=30, help="sweep points (30)")
    args = parser.parse_args(argv)

    model, cutoff_hz = planar_model()
    A, B, C = model.A, model.B, model.C
    mask = structure_mask("diagonal", 2, 2)
    print(f"SAM nominal plant (Drake linearisation), model-rule cut-off {cutoff_hz:.4f} Hz; "
          f"medians of {args.repeats} runs\n")

    started = time.perf_counter()
    Q, R = planar_weights(TABLE_SIGMAS[0])
    ilmi_output_feedback(A, B, C, Q, R, check=False)
    print(f"first ILMI call incl. cvxpy compilation: {time.perf_counter() - started:.3f} s\n")

    print("one synthesis [s]")
    print(f"{'sigma':>8} {'ILMI':>8} {'iter':>5} {'direct':>8} {'check':>8} {'ILMI/direct':>12}")
    single_times = {}
    for sigma in TABLE_SIGMAS:
        Q, R = planar_weights(sigma)
        lmi_time, lmi = _median_seconds(
            lambda Q=Q, R=R: ilmi_output_feedback(A, B, C, Q, R, check=False), args.repeats)
        K_start, _ = stabilising_start(A, B, C, Q, R, mask)
        direct_time, _ = _median_seconds(
            lambda Q=Q, R=R, K=K_start: direct_minimize(A, B, C, Q, R, K, mask), args.repeats)
        check_time, _ = _median_seconds(
            lambda Q=Q, R=R, K=lmi.K: direct_minimize(A, B, C, Q, R, K, mask), args.repeats)
        single_times[sigma] = lmi_time
        print(f"{sigma:8.0e} {lmi_time:8.3f} {lmi.iterations:5d} {direct_time:8.3f} "
              f"{check_time:8.3f} {lmi_time / direct_time:12.1f}")

    sigmas = sigma_grid(args.points)

    def lmi_sweep():
        results, K0 = {}, None
        for sigma in sigmas[::-1]:
            Q, R = planar_weights(sigma)
            result = ilmi_output_feedback(A, B, C, Q, R, K0=K0, check=False)
            results[sigma] = result
            K0 = result.K
        return results

    def direct_sweep():
        results, K0 = {}, None
        for sigma in sigmas[::-1]:
            Q, R = planar_weights(sigma)
            if K0 is None:
                K0, _ = stabilising_start(A, B, C, Q, R, mask)
            K, cost, _ = direct_minimize(A, B, C, Q, R, K0, mask)
            results[sigma] = (K, cost)
            K0 = K
        return results

    sweep_repeats = max(1, args.repeats // 2)
    lmi_sweep_time, lmi_results = _median_seconds(lmi_sweep, sweep_repeats)
    direct_sweep_time, direct_results = _median_seconds(direct_sweep, sweep_repeats)
    gaps_lmi, gaps_direct = [], []
    for sigma in sigmas:
        best = min(lmi_results[sigma].cost, direct_results[sigma][1])
        gaps_lmi.append(lmi_results[sigma].cost / best - 1.0)
        gaps_direct.append(direct_results[sigma][1] / best - 1.0)
    print(f"\n{args.points}-point sigma sweep [s] (medians of {sweep_repeats})")
    print(f"{'ILMI':>8} {'direct':>8} {'ILMI/direct':>12}")
    print(f"{lmi_sweep_time:8.3f} {direct_sweep_time:8.3f} "
          f"{lmi_sweep_time / direct_sweep_time:12.1f}")
    print(f"max relative gap to the best cost of any method: ILMI {max(gaps_lmi):.2e}, "
          f"direct {max(gaps_direct):.2e}")

    print("\nSAM gains, model-rule cut-off "
          f"{cutoff_hz:.4f} Hz (l1 = 6 m, m1 = 18.5 kg, m2 = 55 kg, l2 = 2.2 m)")
    print(f"{'sigma':>8} {'Kv [N s/m]':>12} {'Kw [N m s/rad]':>15} {'cost':>12}")
    for sigma in TABLE_SIGMAS:
        Q, R = planar_weights(sigma)
        result = ilmi_output_feedback(A, B, C, Q, R)
        print(f"{sigma:8.0e} {result.Kv:12.4f} {result.Kw:15.4f} {result.cost:12.6f}")
    aims = [
        ("one ILMI synthesis < 1 s for sigma >= 5e-6",
         max(t for sigma, t in single_times.items() if sigma >= 5e-6) < 1.0),
        ("ILMI sweep < 20 s", lmi_sweep_time < 20.0),
        ("every sweep point within 1e-5 of the best", max(gaps_lmi) <= 1e-5),
    ]
    print()
    for text, ok in aims:
        print(f"aim: {text}: {'met' if ok else 'MISSED'}")
    return 0


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    sys.exit(main())
