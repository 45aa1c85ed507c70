"""The stability sweep: batch verdicts equal the Drake diagram's, resume equals an
uninterrupted run, the same seed gives the same table, bad descriptions fail before work."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from drake_systems.validation import ConfigError
from scenarios import sweep

SMALL = {
    "name": "small",
    "duration": 6.0,
    "threshold_deg": 2.0,
    "final_window": 1.0,
    "chunk_size": 3,
    "grid": {
        "l1": {"start": 4.0, "stop": 10.0, "step": 6.0},
        "joint1_x_deg": {"values": [2.0, 30.0]},
        "joint2_pitch_deg": {"values": [9.0, 44.0]},
        "joint2_x_rate": {"values": [0.0, 1.0]},
    },
}


def _table(out: Path) -> dict:
    return sweep.read_results(out)


def _assert_tables_equal(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_small_grid_batch_and_drake_give_the_same_verdicts(tmp_path):
    """16 cases (l1 4 and 10 m, small and large angles and rates, 6 s) through the batch
    engine and through the Drake diagram: the same status per case, settling times equal to
    within one IMU period (2.5 ms; they agree exactly in practice), swing, peak wrench and
    control energy to 1e-6 relative."""
    d = sweep.parse_description(SMALL)
    sweep.run_sweep(d, tmp_path / "batch", workers=0, progress=False)
    sweep.run_sweep(d, tmp_path / "drake", engine="drake", workers=0, progress=False)
    a, b = _table(tmp_path / "batch"), _table(tmp_path / "drake")
    np.testing.assert_array_equal(a["case"], np.arange(16))
    np.testing.assert_array_equal(a["status"], b["status"])
    assert len(set(a["status"])) > 1  # both verdicts occur: the comparison means something
    np.testing.assert_array_equal(np.isnan(a["settling_time_s"]), np.isnan(b["settling_time_s"]))
    np.testing.assert_allclose(a["settling_time_s"], b["settling_time_s"], atol=2.5e-3)
    for key in ("final_swing_deg", "max_swing_deg", "peak_force_N", "peak_torque_Nm",
                "force_energy_N2s", "torque_energy_N2m2s", "end_time_s"):
        np.testing.assert_allclose(a[key], b[key], rtol=1e-6, atol=1e-9, err_msg=key)


def test_interrupt_and_resume_equals_an_uninterrupted_run(tmp_path):
    """Stopped after 2 of 6 chunks (and a half-written temporary file left behind), then
    resumed: the final table equals an uninterrupted run's, each case once."""
    d = sweep.parse_description(SMALL)
    whole = tmp_path / "whole"
    sweep.run_sweep(d, whole, workers=0, progress=False)
    parts = tmp_path / "parts"
    report = sweep.run_sweep(d, parts, workers=0, progress=False, max_chunks=2)
    assert not report["complete"] and len(sweep.finished_chunks(parts)) == 2
    first = report["ran_cases"]
    (parts / "chunks" / "chunk-000005.tmp").write_bytes(b"interrupted")
    with pytest.raises(ConfigError, match="--resume"):
        sweep.run_sweep(d, parts, workers=0, progress=False)
    report = sweep.run_sweep(d, parts, workers=0, progress=False, resume=True)
    assert report["complete"] and report["ran_cases"] == 16 - first
    table = _table(parts)
    assert len(np.unique(table["case"])) == len(table["case"]) == 16
    _assert_tables_equal(table, _table(whole))
    summary = json.loads((parts / "summary.json").read_text())
    assert summary["cases"] == 16


def test_resume_refuses_a_changed_description(tmp_path):
    d = sweep.parse_description(SMALL)
    sweep.run_sweep(d, tmp_path, workers=0, progress=False, max_chunks=1)
    other = sweep.parse_description({**SMALL, "seed": 1})
    with pytest.raises(ConfigError, match="different sweep"):
        sweep.run_sweep(other, tmp_path, workers=0, progress=False, resume=True)


def test_same_seed_same_table_other_seed_other_noise(tmp_path):
    """Random axes and IMU noise are functions of (seed, case): the same seed reproduces the
    table bit for bit; another seed draws other masses and other noise."""
    data = {**SMALL, "samples": 2, "grid": {"l1": {"values": [6.0]}},
            "random": {"m2": {"distribution": "normal", "mean": 55.0, "std": 3.0},
                       "joint1_x_deg": {"distribution": "uniform", "low": 2.0, "high": 30.0}}}
    d = sweep.parse_description(data)
    sweep.run_sweep(d, tmp_path / "a", workers=0, progress=False)
    sweep.run_sweep(d, tmp_path / "b", workers=0, progress=False)
    _assert_tables_equal(_table(tmp_path / "a"), _table(tmp_path / "b"))
    sweep.run_sweep(sweep.parse_description({**data, "seed": 7}), tmp_path / "c", workers=0,
                    progress=False)
    a, c = _table(tmp_path / "a"), _table(tmp_path / "c")
    assert not np.array_equal(a["m2"], c["m2"])
    assert not np.array_equal(a["imu_seed"], c["imu_seed"])
    assert 2.0 <= a["joint1_x_deg"].min() and a["joint1_x_deg"].max() <= 30.0


@pytest.mark.parametrize("change, message", [
    ({"grid": {"l1": {"values": []}}}, "empty"),
    ({"grid": {"l1": {"start": 5.0, "stop": 4.0, "step": 1.0}}}, "empty axis"),
    ({"grid": {"l1": {"start": 4.0, "stop": 10.0, "step": 0.0}}}, "step = 0.0"),
    ({"grid": {"l1": {"start": -2.0, "stop": 10.0, "step": 1.0}}}, "l1 must be > 0"),
    ({"grid": {"l2": {"values": [2.2, -1.0]}}}, "l2 must be > 0"),
    ({"random": {"l1": {"distribution": "normal", "mean": 1.0, "std": 1.0}}, "samples": 2},
     "l1 must be > 0"),
    ({"grid": {"chain_length": {"values": [4.0]}}}, "unknown axis 'grid.chain_length'"),
    ({"grid": {"l1": {"start": 4.0, "stop": 10.0, "step": 1.0, "steps": 2}}},
     "unknown key 'grid.l1.steps'"),
    ({"durations": 30.0}, "unknown key 'durations'"),
    ({"base": {"plant": {"mass": 3.0}}}, "unknown key 'base.plant.mass'"),
    ({"grid": {"joint2_pitch_deg": {"values": [10.0, 89.5]}}}, "pitch"),
    ({"chunk_size": 0}, "chunk_size"),
])
def test_bad_descriptions_are_rejected_before_any_work(tmp_path, change, message):
    data = {**SMALL, **change}
    with pytest.raises(ConfigError, match=message):
        sweep.parse_description(data)
    path = tmp_path / "bad.toml"
    path.write_text(_toml(data))
    out = tmp_path / "out"
    assert sweep.main([str(path), "--out", str(out), "--workers", "0", "--no-progress"]) == 2
    assert not out.exists()


def _toml(data: dict) -> str:
    """A small TOML writer for the test descriptions (tables of scalars, lists, inline tables)."""
    def value(v):
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, str):
            return json.dumps(v)
        return repr(v)

    lines = [f"{k} = {value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{section}]")
            for k, v in table.items():
                if isinstance(v, dict) and all(isinstance(x, dict) for x in v.values()) and v:
                    lines.append(f"[{section}.{k}]")
                    lines += [f"{kk} = {value(vv)}" for kk, vv in v.items()]
                else:
                    lines.append(f"{k} = {value(v)}")
    return "\n".join(lines) + "\n"


def test_cli_writes_summary_worst_cases_and_maps(tmp_path, capsys):
    path = tmp_path / "small.toml"
    path.write_text(_toml(SMALL))
    out = tmp_path / "out"
    assert sweep.main([str(path), "--out", str(out), "--workers", "0", "--no-progress"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cases"] == 16
    assert sum(summary["counts"].values()) == 16
    assert (out / "worst_cases.csv").read_text().count("\n") == 17
    maps = sorted((out / "maps").glob("*.png"))
    assert len(maps) == 6  # pairs of the 4 axes with more than one value
    assert "share converged" in capsys.readouterr().out


@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_table(tmp_path):
    """Two worker processes of an embedded LocalCluster, tasks of parameters only: the same
    table as the in-process run."""
    d = sweep.parse_description(SMALL)
    sweep.run_sweep(d, tmp_path / "serial", workers=0, progress=False)
    sweep.run_sweep(d, tmp_path / "dask", workers=2, progress=False)
    _assert_tables_equal(_table(tmp_path / "serial"), _table(tmp_path / "dask"))


@pytest.mark.slow
def test_external_scheduler_gives_the_serial_table(tmp_path):
    """The same sweep sent to a separately started cluster by its scheduler address."""
    from dask.distributed import LocalCluster

    d = sweep.parse_description(SMALL)
    sweep.run_sweep(d, tmp_path / "serial", workers=0, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        sweep.run_sweep(d, tmp_path / "remote", scheduler=cluster.scheduler_address,
                        progress=False)
    _assert_tables_equal(_table(tmp_path / "serial"), _table(tmp_path / "remote"))


def test_published_description_is_the_literal_grid():
    """scenarios/sweeps/published.toml: 7 chain lengths x 7^4 angles x 3^4 rates."""
    path = Path(sweep.__file__).with_name("sweeps") / "published.toml"
    d = sweep.load_description(path)
    assert d.n_cases == 7 * 7**4 * 3**4 == 1_361_367
    assert d.grid["joint1_x_deg"] == [2.0, 9.0, 16.0, 23.0, 30.0, 37.0, 44.0]
    assert d.grid["joint2_y_rate"] == [0.0, 0.5, 1.0]
    assert sorted(sweep.chunk_order(d.n_chunks)) == list(range(d.n_chunks))


def test_chain_swung_up_to_horizontal_is_a_chart_limit_in_both_engines(tmp_path):
    """A published-grid corner (l1 4 m, 44/37 deg on joint 1, 2/44 deg on joint 2, 1 rad/s):
    the chain swings up to 85 deg about the rotated y axis within a second, where joint 1 and
    the hook spin lose a degree of freedom (singular mass matrix). Both engines stop there
    and call it chart_limit, at the same time, not converged and not diverged."""
    data = {**SMALL, "duration": 2.0, "final_window": 0.5, "grid": {
        "l1": {"values": [4.0]}, "joint1_x_deg": {"values": [44.0]},
        "joint1_y_deg": {"values": [37.0]}, "joint2_roll_deg": {"values": [2.0]},
        "joint2_pitch_deg": {"values": [44.0]}, "joint1_x_rate": {"values": [1.0]},
        "joint1_y_rate": {"values": [1.0]}, "joint2_y_rate": {"values": [1.0]}}}
    d = sweep.parse_description(data)
    sweep.run_sweep(d, tmp_path / "batch", workers=0, progress=False)
    sweep.run_sweep(d, tmp_path / "drake", engine="drake", workers=0, progress=False)
    a, b = _table(tmp_path / "batch"), _table(tmp_path / "drake")
    from drake_systems.batch import CHART_LIMIT

    assert a["status"][0] == b["status"][0] == CHART_LIMIT
    assert 0.5 < a["end_time_s"][0] < 1.5
    assert abs(a["end_time_s"][0] - b["end_time_s"][0]) <= 2.5e-3
