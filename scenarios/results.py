"""Results of a scenario run: the output folder, CSV time series, metrics, plots, summary.

Metrics (per controller), all computed from the logged signals:
- swing angle: the angle of the platform's z axis (link 2) from its rest direction [deg],
  from the IMU/AHRS orientation q_WB (exact: the AHRS passes the orientation through without
  noise). The rest direction is the vertical, or, where the arm has moved the platform's
  centre of mass and the platform comes to rest tilted, the mean direction of the last
  `final_window` seconds (`rest_direction`): the swing is measured about where the platform
  settles;
- settling time: from the disturbance onset to the last time the swing angle exceeds 5% of
  its first peak amplitude [s] (None when it still does at the end of the run); the first
  peak is the first local maximum after the onset that reaches 20% of the largest swing
  after it (noise ripples do not count);
- peak |F| [N] and |T| [N m] of the propeller wrench;
- control energy: integral of F.F [N^2 s] and of T.T [N^2 m^2 s] (trapezoidal rule);
- final amplitude: the largest swing angle over the last `final_window` seconds [deg].
"""

from __future__ import annotations

import csv
import datetime
import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from diagrams.closed_loop import Trajectories  # noqa: E402


def output_dir(scenario: str, out: str | None) -> Path:
    """`out`, or results/<scenario>/<UTC timestamp>/; created."""
    if out is None:
        stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%dT%H%M%S.%fZ")
        path = Path("results") / scenario / stamp
    else:
        path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    return path


def platform_z_axis(trajectories: Trajectories) -> np.ndarray:
    """The platform's z axis in W (unit vectors, one row per sample), from the logged q_WB."""
    qw, qx, qy, qz = trajectories["imu_q"].T
    return np.column_stack([2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx),
                            1 - 2 * (qx * qx + qy * qy)])


def rest_direction(trajectories: Trajectories, final_window: float = 5.0,
                   tilt_threshold_deg: float = 0.5) -> np.ndarray:
    """Where the platform's z axis rests: the vertical, unless its mean over the last
    `final_window` seconds is tilted by more than `tilt_threshold_deg` (the arm has moved the
    centre of mass), then that mean."""
    t = trajectories.time
    mean = platform_z_axis(trajectories)[t >= t[-1] - final_window].mean(axis=0)
    mean /= np.linalg.norm(mean)
    if np.degrees(np.arccos(np.clip(mean[2], -1.0, 1.0))) <= tilt_threshold_deg:
        return np.array([0.0, 0.0, 1.0])
    return mean


def swing_angle_deg(trajectories: Trajectories, reference: np.ndarray | None = None
                    ) -> np.ndarray:
    """Angle of the platform z axis from `reference` (default: the vertical) [deg]."""
    reference = np.array([0.0, 0.0, 1.0]) if reference is None else reference
    cos_angle = platform_z_axis(trajectories) @ reference
    return np.degrees(np.arccos(np.clip(cos_angle, -1.0, 1.0)))


def first_peak(values: np.ndarray, *, significance: float = 0.2) -> int | None:
    """Index of the first local maximum of a sampled signal that reaches `significance` times
    its largest value (so that sensor-noise ripples before the swing builds up do not count);
    None if there is none."""
    peaks = np.flatnonzero((values[1:-1] >= values[:-2]) & (values[1:-1] > values[2:])) + 1
    peaks = peaks[values[peaks] >= significance * values.max()] if len(peaks) else peaks
    return int(peaks[0]) if len(peaks) else None


def swing_metrics(trajectories: Trajectories, onset: float = 0.0,
                  final_window: float = 5.0) -> dict:
    """The metrics of the module docstring for one run."""
    t = trajectories.time
    angle = swing_angle_deg(trajectories, rest_direction(trajectories, final_window))
    after = t >= onset
    t_after, angle_after = t[after], angle[after]
    peak_index = first_peak(angle_after)
    first_peak_deg = float(angle_after[peak_index]) if peak_index is not None else float(
        angle_after.max())
    threshold = 0.05 * first_peak_deg
    above = np.flatnonzero(angle_after > threshold)
    if first_peak_deg == 0.0 or len(above) == 0:
        settling = 0.0
    elif above[-1] == len(angle_after) - 1:
        settling = None
    else:
        settling = float(t_after[above[-1] + 1] - onset)
    wrench = trajectories["wrench"]
    force, torque = wrench[:, :3], wrench[:, 3:]
    final = t >= t[-1] - final_window
    return {
        "settling_time_s": settling,
        "first_peak_deg": first_peak_deg,
        "peak_force_N": float(np.linalg.norm(force, axis=1).max()),
        "peak_torque_Nm": float(np.linalg.norm(torque, axis=1).max()),
        "force_energy_N2s": float(np.trapezoid(np.sum(force**2, axis=1), t)),
        "torque_energy_N2m2s": float(np.trapezoid(np.sum(torque**2, axis=1), t)),
        "final_amplitude_deg": float(angle[final].max()),
    }


def write_csv(path: Path, trajectories: Trajectories, *, every: int = 1) -> Path:
    """One column per named signal, units in the header: `time [s]`, `state.joint1_x [rad]`."""
    header = ["time [s]"]
    columns = [trajectories.time[::every]]
    for key, data in trajectories.channels.items():
        header += [f"{name} [{unit}]" for name, unit in
                   zip(trajectories.names[key], trajectories.units[key], strict=True)]
        columns += [data[::every, i] for i in range(data.shape[1])]
    table = np.column_stack(columns)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        for row in table:
            writer.writerow([repr(float(x)) for x in row])
    return path


def _json_ready(value):
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, np.floating | np.integer):
        return _json_ready(value.item())
    return value


def write_json(path: Path, data: dict) -> Path:
    """`data` as JSON (non-finite floats as strings, numpy scalars as numbers)."""
    path.write_text(json.dumps(_json_ready(data), indent=2) + "\n")
    return path


def format_table(per_controller: dict[str, dict]) -> str:
    """The summary as a small fixed-width table, one row per controller."""
    columns = (("settling [s]", "settling_time_s", "{:.1f}"),
               ("1st peak [deg]", "first_peak_deg", "{:.3f}"),
               ("peak |F| [N]", "peak_force_N", "{:.1f}"),
               ("peak |T| [N m]", "peak_torque_Nm", "{:.1f}"),
               ("int F.F [N^2 s]", "force_energy_N2s", "{:.4g}"),
               ("int T.T [N^2 m^2 s]", "torque_energy_N2m2s", "{:.4g}"),
               ("final [deg]", "final_amplitude_deg", "{:.4f}"))
    name_width = max(len("controller"), *(len(k) for k in per_controller))
    header = "controller".ljust(name_width) + "  " + "  ".join(c[0] for c in columns)
    lines = [header, "-" * len(header)]
    for name, metrics in per_controller.items():
        cells = []
        for title, key, fmt in columns:
            value = metrics.get(key)
            text = "not settled" if value is None else fmt.format(value)
            cells.append(text.rjust(len(title)))
        lines.append(name.ljust(name_width) + "  " + "  ".join(cells))
    return "\n".join(lines)


def plot_runs(path: Path, runs: dict[str, Trajectories], title: str) -> Path:
    """Swing angle, platform rates and propeller wrench of several runs, one figure."""
    figure, axes = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    for name, trajectories in runs.items():
        t = trajectories.time
        axes[0].plot(t, swing_angle_deg(trajectories, rest_direction(trajectories)),
                     label=name)
        w = trajectories["imu_w"]
        axes[1].plot(t, np.degrees(np.hypot(w[:, 0], w[:, 1])), label=name)
        wrench = trajectories["wrench"]
        axes[2].plot(t, np.linalg.norm(wrench[:, :3], axis=1), label=name)
        axes[3].plot(t, np.linalg.norm(wrench[:, 3:], axis=1), label=name)
    axes[0].set_ylabel("swing angle from rest [deg]")
    axes[1].set_ylabel("|w_xy| measured [deg/s]")
    axes[2].set_ylabel("|F| [N]")
    axes[3].set_ylabel("|T| [N m]")
    axes[3].set_xlabel("time [s]")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.legend(loc="upper right")
    axes[0].set_title(title)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
