"""The crane and arm scenarios run end to end (short durations) and write their results,
with native twins and with the project's FMUs in their place."""

from __future__ import annotations

import json

import pytest

from fmu.project_fmus import build_arm_fmu, build_crane_fmu
from scenarios import arm_jerk, crane_travel, winch


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scenario_fmus")
    return build_crane_fmu(folder / "crane.fmu", 3), build_arm_fmu(folder / "arm.fmu", 2)


@pytest.mark.parametrize("module, extra", [
    (crane_travel, ["--start", "0.5", "--distance", "1.0"]),
    (arm_jerk, ["--jerk-start", "0.5", "--moves-end", "1.5"]),
    (winch, ["--winch-starts", "0.5", "1.5", "--l1-targets", "5.8", "6.0"]),
])
@pytest.mark.parametrize("use_fmus", [False, True])
def test_scenario_writes_results(module, extra, use_fmus, fmus, tmp_path):
    crane, arm = (str(fmus[0]), str(fmus[1])) if use_fmus else ("native", "native")
    argv = ["--duration", "2.0", "--out", str(tmp_path), "--crane", crane, "--arm", arm, *extra]
    assert module.main(argv) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["crane"] == crane and summary["arm"] == arm
    runs = 3 if module is winch else 2  # winch: passive, fixed and scheduled gains
    assert list(tmp_path.glob("*.png")) and len(list(tmp_path.glob("*.csv"))) == runs
    if module is winch:
        assert set(summary["controllers"]) == {"off", "proposed", "scheduled"}
