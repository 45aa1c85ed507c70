"""The README's commands exist and the quick ones run as written."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from scenarios.cli import COMMANDS
from scenarios.cli import main as cli
from scenarios.simulate import SCENARIOS

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_commands() -> list[list[str]]:
    commands = []
    for line in README.read_text().splitlines():
        match = re.match(r"^\s{4}(sam-damping .*?)(\s+#.*)?$", line)
        if match:
            for part in match.group(1).split("&&"):
                words = shlex.split(part.strip())
                if words and words[0] == "sam-damping":
                    commands.append(words[1:])
    return commands


def test_every_readme_command_names_a_real_subcommand():
    commands = readme_commands()
    assert len(commands) > 10
    for argv in commands:
        if argv[0] == "--help":
            continue
        assert argv[0] in COMMANDS, argv
        if argv[0] == "simulate":
            assert argv[1] in SCENARIOS, argv


def test_the_two_set_up_commands_are_in_the_readme_and_in_ci():
    text = README.read_text()
    install_and_run = "python -m pip install -e . && sam-damping simulate push"
    install_and_test = 'python -m pip install -e ".[test]" && python -m pytest -n 2'
    assert install_and_run in text and install_and_test in text
    ci = (README.parent / ".ci" / "run").read_text()
    assert install_and_test in ci


def test_readme_gain_design_and_export_run_as_written(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli(["synth", "--sigma", "5e-6", "--json"]) == 0
    design = json.loads(capsys.readouterr().out)
    assert 40.0 < design["Kv"] < 70.0 and 50.0 < design["Kw"] < 100.0
    assert cli(["synth", "--sigma", "5e-6", "--output", "gains.json"]) == 0
    assert cli(["simulate", "push", "--gains", "gains.json", "--duration", "1",
                "--controllers", "proposed", "--out", "push"]) == 0
    summary = json.loads((tmp_path / "push" / "summary.json").read_text())
    assert summary["config"]["controller"]["Kv"] == pytest.approx(design["Kv"])
    assert cli(["export-fmu", "controller", "--fmi", "3", "--gains", "gains.json",
                "-o", "controller.fmu"]) == 0
    assert (tmp_path / "controller.fmu").stat().st_size > 10_000
