"""`sam-damping export-fmu controller ...` writes an FMU whose start values are the gains asked
for: options over the gains file over the defaults."""

from __future__ import annotations

import json
import sys

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from drake_systems.controllers import DampingGains
from fmu.controller_reference import ControllerParameters
from fmu.export_cli import main


def _start_values(path) -> dict[str, float]:
    md = read_model_description(str(path))
    return {v.name: float(v.start) for v in md.modelVariables if v.start is not None}


def _gains_file(tmp_path, **extra):
    record = {"format": "sam-damping-gains", "version": 1, "Kv": 54.5, "Kw": 72.25,
              "cutoff_hz": 0.5, "plant": {"m1": 18.5, "m2": 55.0, "l1": 5.0, "l2": 2.2},
              **extra}
    path = tmp_path / "gains.json"
    path.write_text(json.dumps(record))
    return path


def test_help_exits_cleanly_and_names_the_options(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    for option in ("--fmi", "--gains", "--Kv", "--Kw", "--rate-hz", "-o"):
        assert option in text


def test_defaults_when_no_gains_given(tmp_path):
    out = tmp_path / "c.fmu"
    assert main(["controller", "--fmi", "2", "--no-win64", "-o", str(out)]) == 0
    start = _start_values(out)
    defaults = ControllerParameters()
    assert start["Kv"] == defaults.Kv == DampingGains().Kv
    assert start["Kw"] == defaults.Kw == DampingGains().Kw
    assert start["cutoff_hz"] == defaults.cutoff_hz
    assert abs(defaults.cutoff_hz - 0.4706) < 1e-4
    assert start["sample_period"] == 1.0 / 400.0
    assert validate_fmu(str(out)) == []


def test_gains_file_sets_start_values_and_options_override_it(tmp_path, capsys):
    out = tmp_path / "c.fmu"
    gains = _gains_file(tmp_path)
    assert main(["controller", "--fmi", "3", "--gains", str(gains), "--Kw", "80",
                 "--rate-hz", "200", "--max-force", "300", "--no-win64", "-o", str(out)]) == 0
    start = _start_values(out)
    assert start["Kv"] == 54.5  # from the file
    assert start["Kw"] == 80.0  # option wins over the file
    assert start["cutoff_hz"] == 0.5
    assert start["l1"] == 5.0  # the plant the gains were designed for
    assert start["max_force"] == 300.0
    assert start["sample_period"] == 1.0 / 200.0
    assert str(out) in capsys.readouterr().out


def test_gains_file_read_as_plain_json_without_the_synthesis_package(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "synthesis.results", None)  # import fails
    path = tmp_path / "plain.json"
    path.write_text(json.dumps({"Kv": 61.0, "Kw": 71.0}))
    out = tmp_path / "c.fmu"
    assert main(["controller", "--fmi", "2", "--gains", str(path), "--no-win64",
                 "-o", str(out)]) == 0
    start = _start_values(out)
    assert (start["Kv"], start["Kw"]) == (61.0, 71.0)
    assert start["cutoff_hz"] == ControllerParameters().cutoff_hz


@pytest.mark.parametrize("arguments", [
    ["--Kv", "-1"],
    ["--cutoff-hz", "300"],  # above the Nyquist frequency of 400 Hz
    ["--max-torque", "0"],
])
def test_bad_values_exit_with_code_2_and_a_message(tmp_path, capsys, arguments):
    out = tmp_path / "c.fmu"
    assert main(["controller", "--fmi", "3", "-o", str(out), *arguments]) == 2
    assert "not allowed" in capsys.readouterr().err
    assert not out.exists()


def test_bad_gains_file_exits_with_code_2(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"format": "sam-damping-gains", "version": 1, "Kv": 54.0}))
    assert main(["controller", "--fmi", "2", "--gains", str(path), "-o",
                 str(tmp_path / "c.fmu")]) == 2
    assert "Kw" in capsys.readouterr().err


def test_top_level_command_dispatches_here(tmp_path):
    from scenarios.cli import main as sam_damping

    out = tmp_path / "c.fmu"
    assert sam_damping(["export-fmu", "controller", "--fmi", "3", "--no-win64",
                        "-o", str(out)]) == 0
    assert validate_fmu(str(out)) == []
