"""The scenario scripts as a user runs them: files written, summaries, the release spectrum."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from diagrams.linearization import linearize_sam, oscillation_frequencies_hz
from drake_systems.parameters import SamParameters
from scenarios import extreme, push, release
from scenarios.cli import main as cli_main


def test_push_writes_csv_plots_and_summary(tmp_path, capsys):
    assert push.main(["--duration", "4", "--impulse", "20", "--out", str(tmp_path),
                      "--csv-every", "4"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary["controllers"]) == {"off", "proposed", "ideal"}
    for metrics in summary["controllers"].values():
        for key in ("settling_time_s", "peak_force_N", "peak_torque_Nm", "force_energy_N2s",
                    "torque_energy_N2m2s", "final_amplitude_deg"):
            assert key in metrics
    assert summary["controllers"]["off"]["peak_force_N"] == 0.0
    assert summary["controllers"]["proposed"]["peak_force_N"] > 0.0
    assert (tmp_path / "push.png").stat().st_size > 10_000
    with open(tmp_path / "proposed.csv") as handle:
        rows = list(csv.reader(handle))
    assert rows[0][0] == "time [s]" and "wrench.F_x [N]" in rows[0]
    assert len(rows) - 1 == pytest.approx(4.0 * 400 / 4, abs=2)
    printed = capsys.readouterr().out
    assert "proposed (IMU only)" in printed and "settling" in printed


def test_cli_runs_a_scenario_and_rejects_bad_values(tmp_path, capsys):
    assert cli_main(["simulate", "push", "--duration", "1", "--controllers", "proposed",
                     "--out", str(tmp_path)]) == 0
    assert cli_main(["simulate", "push", "--duration", "1", "--Kv", "-1",
                     "--out", str(tmp_path)]) == 2
    assert "controller.Kv = -1.0" in capsys.readouterr().err
    assert cli_main(["simulate", "nosuch"]) == 2


def test_help_of_every_command_works():
    for argv in (["--help"], ["simulate", "--help"]):
        assert cli_main(argv) == 0
    for module in (push, release, extreme):
        with pytest.raises(SystemExit) as stop:
            module.main(["--help"])
        assert stop.value.code == 0


def test_console_script_is_installed():
    result = subprocess.run([sys.executable, "-m", "scenarios.cli", "--help"],
                            capture_output=True, text=True, check=True)
    assert "simulate" in result.stdout


@pytest.mark.slow
def test_release_spectrum_peaks_are_the_model_frequencies(tmp_path):
    """A small free swing (2 deg) for 240 s: the two spectral peaks lie within one frequency
    bin of the linearised 3-D model's mode frequencies."""
    assert release.main(["--duration", "240", "--joint1-deg", "2", "--joint2-deg", "2",
                         "--out", str(tmp_path), "--csv-every", "8"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    model = oscillation_frequencies_hz(linearize_sam(SamParameters()).A)
    resolution = summary["frequency_resolution_hz"]
    np.testing.assert_allclose(summary["spectrum_peaks_hz"], model, atol=resolution)
    assert (tmp_path / "release.png").exists()


@pytest.mark.slow
def test_extreme_start_converges(tmp_path, capsys):
    assert extreme.main(["--duration", "60", "--out", str(tmp_path), "--csv-every", "8"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["controller"]["all_swing_states_converged"] is True
    assert "every swing state converged" in capsys.readouterr().out


def test_html_recording_is_self_contained(tmp_path):
    assert push.main(["--duration", "2", "--controllers", "proposed", "--html",
                      "--out", str(tmp_path)]) == 0
    html = (tmp_path / "push.html").read_text()
    assert "<html" in html.lower() and "animation" in html
    # The viewer's code is inlined: no script is loaded from elsewhere.
    assert '<script src="http' not in html and "<script src='http" not in html


def test_crane_scenario_html_replays_the_crane_plant(tmp_path):
    from scenarios import crane_travel

    assert crane_travel.main(["--duration", "2", "--start", "0.5", "--distance", "1.0",
                              "--html", "--out", str(tmp_path)]) == 0
    assert "animation" in (tmp_path / "crane_travel.html").read_text()


def test_a_config_files_push_is_kept_unless_an_option_overrides_it(tmp_path):
    config = tmp_path / "push.toml"
    config.write_text("[push]\nimpulse = 12.0\ndirection_deg = 90.0\n")
    assert push.main(["--config", str(config), "--duration", "1", "--controllers", "off",
                      "--out", str(tmp_path / "a")]) == 0
    kept = json.loads((tmp_path / "a" / "summary.json").read_text())["config"]["push"]
    assert (kept["impulse"], kept["direction_deg"]) == (12.0, 90.0)
    assert push.main(["--config", str(config), "--impulse", "5", "--duration", "1",
                      "--controllers", "off", "--out", str(tmp_path / "b")]) == 0
    changed = json.loads((tmp_path / "b" / "summary.json").read_text())["config"]["push"]
    assert (changed["impulse"], changed["direction_deg"]) == (5.0, 90.0)
