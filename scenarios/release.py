"""Release: lift the platform (both joints deflected) and let it swing freely with the
controller off. Plots the measured platform angular velocity and its power spectrum, finds the
two peak frequencies in the spectrum and prints them beside the model formula's (point masses)
and the linearised 3-D model's (with the platform's inertia), with the filter cut-off that
SPEC's rule gives from the measured peaks (to pass to the other scenarios as --cutoff-hz)."""

from __future__ import annotations

import argparse

import matplotlib.pyplot as plt
import numpy as np
from scipy import signal

from diagrams.config import config_to_dict
from diagrams.linearization import linearize_sam, oscillation_frequencies_hz
from drake_systems.parameters import cutoff_from_modes_hz, mode_frequencies_hz
from scenarios import results
from scenarios.common import (
    add_common_arguments,
    config_from_args,
    report_errors,
    run,
    with_controller,
)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sam-damping simulate release", description=__doc__)
    lift = p.add_argument_group("release")
    lift.add_argument("--joint1-deg", type=float,
                      help="initial chain angle about the world y axis [deg] (default 8; a "
                           "--config file's [initial] is used when this is not given)")
    lift.add_argument("--joint2-deg", type=float,
                      help="initial link-2 angle relative to the chain, about y [deg] "
                           "(default 12, or the config's)")
    add_common_arguments(p, duration=180.0)
    return p


def spectrum_peaks(time: np.ndarray, w: np.ndarray, *, count: int = 2, low_hz: float = 0.02,
                   high_hz: float = 5.0):
    """One-sided PSD of the horizontal rates and its `count` highest peaks [Hz].

    The PSD (Welch, Hann window, segments of half the record) is the sum over the x and y
    rates, (rad/s)^2/Hz. Each peak's frequency is refined by a parabola through the three bins
    around it.
    """
    rate = 1.0 / np.median(np.diff(time))
    segment = min(len(time), 2 ** int(np.log2(len(time) / 2)))
    frequency, psd = signal.welch(w[:, :2], fs=rate, nperseg=segment, axis=0)
    psd = psd.sum(axis=1)
    band = (frequency >= low_hz) & (frequency <= high_hz)
    indices, _ = signal.find_peaks(np.where(band, psd, 0.0))
    best = sorted(indices, key=lambda i: psd[i], reverse=True)[:count]
    peaks = []
    step = frequency[1] - frequency[0]
    for i in sorted(best):
        a, b, c = np.log(psd[i - 1:i + 2])
        offset = 0.5 * (a - c) / (a - 2 * b + c)
        peaks.append(float(frequency[i] + offset * step))
    return frequency, psd, peaks


@report_errors
def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    config = config_from_args(args, duration=180.0)
    lifted = any(config.initial.joint1_deg) or any(config.initial.joint2_deg)
    if args.joint1_deg is not None or args.joint2_deg is not None or not lifted:
        config.initial.joint1_deg = [0.0, 8.0 if args.joint1_deg is None else args.joint1_deg]
        config.initial.joint2_deg = [0.0, 12.0 if args.joint2_deg is None else args.joint2_deg,
                                     0.0]
    config = with_controller(config, "off")
    out = results.output_dir("release", args.out)
    trajectories, seconds = run(config, out, "release", csv_every=args.csv_every)
    frequency, psd, peaks = spectrum_peaks(trajectories.time, trajectories["imu_w"])
    p = config.plant
    formula = mode_frequencies_hz(p.m1, p.m2, p.l1, p.l2, p.g)
    model = oscillation_frequencies_hz(linearize_sam(p).A)

    figure, axes = plt.subplots(2, 1, figsize=(10, 8))
    w = trajectories["imu_w"]
    axes[0].plot(trajectories.time, np.degrees(w[:, 0]), label="w_x", lw=0.8)
    axes[0].plot(trajectories.time, np.degrees(w[:, 1]), label="w_y", lw=0.8)
    axes[0].set_xlabel("time [s]")
    axes[0].set_ylabel("measured w_WB_B [deg/s]")
    axes[0].set_title(f"free swing after release, l1 = {p.l1:g} m (controller off)")
    axes[0].legend(loc="upper right")
    axes[1].semilogy(frequency, psd, color="k", lw=0.8, label="PSD of w_x + w_y")
    for f in peaks:
        axes[1].axvline(f, color="tab:red", ls="--", lw=0.8)
    for f in formula:
        axes[1].axvline(f, color="tab:blue", ls=":", lw=1.0)
    axes[1].set_xlim(0, 2.0)
    axes[1].set_xlabel("frequency [Hz]")
    axes[1].set_ylabel("PSD [(rad/s)^2/Hz]")
    axes[1].legend(["PSD", "spectrum peaks", "model formula (point masses)"], loc="upper right")
    for axis in axes:
        axis.grid(True, alpha=0.3)
    figure.tight_layout()
    figure.savefig(out / "release.png", dpi=110)
    plt.close(figure)

    summary = {
        "scenario": "release",
        "spectrum_peaks_hz": peaks,
        "formula_point_mass_hz": list(formula),
        "linearised_3d_model_hz": list(model),
        "cutoff_from_spectrum_hz": cutoff_from_modes_hz(*peaks) if len(peaks) == 2 else None,
        "frequency_resolution_hz": float(frequency[1] - frequency[0]),
        "wall_time_s": seconds,
        "config": config_to_dict(config),
    }
    results.write_json(out / "summary.json", summary)
    print(f"release: chain {config.initial.joint1_deg} deg, link 2 "
          f"{config.initial.joint2_deg} deg, "
          f"l1 = {p.l1:g} m, {config.simulation.duration:g} s of free swing")
    print(f"{'mode':<6}{'spectrum [Hz]':>15}{'formula [Hz]':>15}{'3-D model [Hz]':>17}")
    for name, i in (("slow", 0), ("fast", 1)):
        measured = f"{peaks[i]:.4f}" if i < len(peaks) else "-"
        print(f"{name:<6}{measured:>15}{formula[i]:>15.4f}{model[i]:>17.4f}")
    if summary["cutoff_from_spectrum_hz"] is not None:
        print(f"cut-off from the spectrum (SPEC rule): {summary['cutoff_from_spectrum_hz']:.4f} Hz"
              f" (pass as --nu-slow-hz {peaks[0]:.4f} --nu-fast-hz {peaks[1]:.4f})")
    print(f"results in {out}")
    if args.html:
        from scenarios.visualize import save_html

        save_html(config, trajectories, out / "release.html")
    return 0
