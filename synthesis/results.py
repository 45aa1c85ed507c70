"""Synthesis result files: what `sam-damping synth --output FILE` writes, scenarios read.

JSON schema (one object; units in brackets):

    {
      "format": "sam-damping-gains",      required, exactly this string
      "version": 1,                       required, integer
      "Kv": 53.9,                         required, velocity gain [N s/m], > 0
      "Kw": 72.4,                         required, rate gain [N m s/rad], > 0
      "cutoff_hz": 0.4706,                required, low-pass cut-off the gains assume [Hz], > 0
      "sigma": 5e-06,                     optional, the trade-off weight used
      "cost": 40.66,                      optional, trace(P) of the design
      "iterations": 18, "seconds": 0.13, "solver": "CLARABEL", "solver_status": "optimal",
      "closed_loop_poles": [[re, im], ...],  [1/s]
      "damping_ratios": [...],
      "plant": {"m1": 18.5, "m2": 55.0, "l1": 6.0, "l2": 2.2, "g": 9.81, ...}  [kg, m, m/s^2]
      "schedule": {                       optional, a gain schedule over the chain length
        "l1": [4.0, 4.5, ...],            [m], strictly increasing
        "Kv": [...], "Kw": [...],         same length as l1
        "cutoff_hz": [...]                same length as l1 [Hz]
      }
    }

The top-level Kv, Kw, cutoff_hz are always the fixed gains (for a schedule file: the design
at the plant's nominal l1), so a scenario that knows nothing about schedules can use any file.
`load_gains` validates the file and returns a plain dict.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from drake_systems.validation import ConfigError

FORMAT = "sam-damping-gains"
VERSION = 1


def gains_record(design_dict: dict, schedule: dict | None = None) -> dict:
    """The file's JSON object from a `PlanarDesign.to_dict()` (and optionally a schedule)."""
    record = {"format": FORMAT, "version": VERSION, **design_dict}
    if schedule is not None:
        record["schedule"] = {key: [float(v) for v in schedule[key]]
                              for key in ("l1", "Kv", "Kw", "cutoff_hz")}
    return record


def save_gains(path: str | Path, record: dict) -> Path:
    """Write a gains record (see the schema) as JSON; validates it first."""
    _validate(record, str(path))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2, sort_keys=False) + "\n")
    return path


def _positive(record: dict, key: str, where: str) -> float:
    if key not in record:
        raise ConfigError(f"{where}: missing required key {key!r}")
    value = record[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where}: {key} = {value!r} is not allowed: it must be a finite number")
    if value <= 0:
        raise ConfigError(f"{where}: {key} = {value!r} is not allowed: it must be > 0")
    return float(value)


def _validate(record: dict, where: str) -> dict:
    if not isinstance(record, dict):
        raise ConfigError(f"{where}: expected a JSON object, got {type(record).__name__}")
    if record.get("format") != FORMAT:
        raise ConfigError(f"{where}: format = {record.get('format')!r}, expected {FORMAT!r}")
    if record.get("version") != VERSION:
        raise ConfigError(f"{where}: version = {record.get('version')!r}, expected {VERSION}")
    gains = {key: _positive(record, key, where) for key in ("Kv", "Kw", "cutoff_hz")}
    plant = record.get("plant", {})
    for key in ("l1", "l2"):
        if key in plant:
            gains[key] = _positive(plant, key, f"{where}: plant")
    if "sigma" in record:
        gains["sigma"] = _positive(record, "sigma", where)
    if "schedule" in record:
        schedule = record["schedule"]
        table = {}
        for key in ("l1", "Kv", "Kw", "cutoff_hz"):
            values = schedule.get(key) if isinstance(schedule, dict) else None
            if not isinstance(values, list) or len(values) < 2:
                raise ConfigError(f"{where}: schedule.{key} must be a list of >= 2 numbers")
            table[key] = [_positive({key: v}, key, f"{where}: schedule") for v in values]
        lengths = {len(v) for v in table.values()}
        if len(lengths) != 1:
            raise ConfigError(f"{where}: schedule lists have different lengths {sorted(lengths)}")
        if any(b <= a for a, b in zip(table["l1"], table["l1"][1:], strict=False)):
            raise ConfigError(f"{where}: schedule.l1 = {table['l1']} must be strictly increasing")
        gains["schedule"] = table
    return gains


def load_gains(path: str | Path) -> dict:
    """Read a gains file: {'Kv', 'Kw', 'cutoff_hz'} (+ 'l1', 'l2', 'sigma', 'schedule' if present).

    Raises ConfigError naming the file and the bad key when the file does not follow the
    schema of this module.
    """
    path = Path(path)
    try:
        record = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ConfigError(f"{path}: not valid JSON: {error}") from error
    return _validate(record, str(path))
