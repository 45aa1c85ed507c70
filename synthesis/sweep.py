"""Sigma sweep of the SAM design: Kv, Kw and cost against the trade-off weight sigma.

sigma weighs propeller effort against damping (R = sigma diag(1, 10)); SPEC section 5 asks
for 1e-6 <= sigma <= 8e-5. The sweep runs from the largest sigma down, each design warm
started from its neighbour's gain (the ILMI converges slowest at small sigma).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from drake_systems.parameters import SamParameters
from drake_systems.validation import ConfigError, check_positive
from synthesis.planar import SIGMA_RANGE, PlanarDesign, design_planar, planar_model

CSV_COLUMNS = ("sigma", "Kv", "Kw", "cost", "direct_check_cost", "iterations", "seconds",
               "cutoff_hz", "min_damping_ratio")


def sigma_grid(count: int = 30, low: float = SIGMA_RANGE[0],
               high: float = SIGMA_RANGE[1]) -> np.ndarray:
    """count log-spaced sigma values from low to high (both included)."""
    check_positive("sigma low", low)
    check_positive("sigma high", high)
    if high <= low:
        raise ConfigError(f"sigma range [{low!r}, {high!r}] is empty: high must exceed low")
    if not isinstance(count, int) or count < 2:
        raise ConfigError(f"count = {count!r} is not allowed: it must be an integer >= 2")
    return np.logspace(np.log10(low), np.log10(high), count)


def sigma_sweep(sigmas, params: SamParameters | None = None, cutoff_hz: float | None = None,
                *, check: bool = True) -> list[PlanarDesign]:
    """One design per sigma (returned in increasing sigma), all on one linearisation."""
    model, cutoff_hz = planar_model(params, cutoff_hz)
    params = params or SamParameters()
    designs = []
    K0 = None
    for sigma in sorted((float(s) for s in sigmas), reverse=True):
        design = design_planar(sigma, params, cutoff_hz, K0=K0, check=check, model=model)
        K0 = design.result.K
        designs.append(design)
    return designs[::-1]


def sweep_rows(designs: list[PlanarDesign]) -> list[dict]:
    """The CSV rows (CSV_COLUMNS) of a sweep."""
    rows = []
    for design in designs:
        result = design.result
        rows.append({
            "sigma": design.sigma, "Kv": design.Kv, "Kw": design.Kw, "cost": design.cost,
            "direct_check_cost": result.direct_cost if result.direct_cost is not None else "",
            "iterations": result.iterations, "seconds": result.solve_seconds,
            "cutoff_hz": design.cutoff_hz,
            "min_damping_ratio": float(np.min(result.damping_ratios)),
        })
    return rows


def write_csv(path: str | Path, designs: list[PlanarDesign]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=CSV_COLUMNS)
        writer.writeheader()
        for row in sweep_rows(designs):
            writer.writerow({key: (f"{value:.10g}" if isinstance(value, float) else value)
                             for key, value in row.items()})
    return path


def plot_sweep(path: str | Path, designs: list[PlanarDesign]) -> Path:
    """PNG with Kv and Kw (top) and the cost trace(P) (bottom) against sigma (log axes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sigma = np.array([d.sigma for d in designs])
    figure, (gains_axis, cost_axis) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    gains_axis.loglog(sigma, [d.Kv for d in designs], "o-", label="Kv [N s/m]")
    gains_axis.loglog(sigma, [d.Kw for d in designs], "s-", label="Kw [N m s/rad]")
    gains_axis.set_ylabel("gain")
    gains_axis.legend()
    gains_axis.grid(True, which="both", alpha=0.3)
    cutoff = designs[0].cutoff_hz
    gains_axis.set_title(f"Output-feedback LQR of the SAM (ILMI), cut-off {cutoff:.3f} Hz, "
                         f"l1 = {designs[0].params.l1:g} m")
    cost_axis.semilogx(sigma, [d.cost for d in designs], "o-", color="C2")
    cost_axis.set_xlabel("sigma (R = sigma diag(1, 10))")
    cost_axis.set_ylabel("cost trace(P)")
    cost_axis.grid(True, which="both", alpha=0.3)
    figure.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path
