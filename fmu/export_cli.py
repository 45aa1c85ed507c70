"""Export the SAM damping controller as a standalone C co-simulation FMU (FMI 2.0 or 3.0).

The FMU runs the project's discrete IMU-only damping law (low-pass filter, yaw hold,
optional wrench saturation) at a fixed sample rate, with no Python, Drake or licence on the
target. It holds a linux64 binary (and a win64 one when x86_64-w64-mingw32-gcc is
installed), the C sources and their build description. The gains and geometry given here
become the FMU's start values; they remain tunable parameters in the importing tool.

Gains come from a synthesis result (--gains RESULT.json, as written by `sam-damping synth`:
keys Kv, Kw and cutoff_hz, and l1, l2 of its plant) and/or from options; an option wins over
the file, the file over the defaults (Kv = 54 N s/m, Kw = 73 N m s/rad as the native
controller; l1 = 6 m, l2 = 2.2 m; cut-off from the SPEC rule for the nominal plant).

examples:
  sam-damping export-fmu controller --fmi 3 -o sam_controller.fmu
  sam-damping export-fmu controller --fmi 2 --gains results/gains.json -o ctl_fmi2.fmu
  sam-damping export-fmu controller --fmi 3 --Kv 54 --Kw 73 --rate-hz 200 -o ctl.fmu
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import zipfile
from dataclasses import replace
from pathlib import Path

from fmu.controller_reference import ControllerParameters
from fmu.export import DEFAULT_RATE_HZ, export_controller_fmu
from fmu.packaging import FmuBuildError

# option dest -> ControllerParameters field, help text
_PARAMETER_OPTIONS = {
    "Kv": ("Kv", "velocity damping gain [N s/m]"),
    "Kw": ("Kw", "angular-rate damping gain [N m s/rad]"),
    "l1": ("l1", "crane chain length, suspension point to hook [m]"),
    "l2": ("l2", "hook to platform centre of mass [m]"),
    "cutoff_hz": ("cutoff_hz", "low-pass cut-off [Hz] (at most rate/2)"),
    "k_yaw": ("k_yaw", "yaw hold stiffness [N m/rad]"),
    "d_yaw": ("d_yaw", "yaw hold damping [N m s/rad]"),
    "yaw_ref": ("yaw_ref", "yaw set point [rad]"),
    "max_force": ("max_force", "saturation of |F| [N] (default: none)"),
    "max_torque": ("max_torque", "saturation of |T| [N m] (default: none)"),
}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sam-damping export-fmu", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("what", choices=["controller"], help="the FMU to export")
    parser.add_argument("--fmi", type=int, choices=[2, 3], required=True,
                        help="FMI version of the co-simulation FMU")
    parser.add_argument("-o", "--output", type=Path, required=True, metavar="FILE.fmu",
                        help="the FMU file to write")
    parser.add_argument("--gains", type=Path, metavar="RESULT.json",
                        help="synthesis result with Kv, Kw (and cutoff_hz, plant l1, l2)")
    parser.add_argument("--rate-hz", type=float, default=DEFAULT_RATE_HZ,
                        help="sample rate 1/h [Hz], fixed in the FMU "
                        f"(default {DEFAULT_RATE_HZ:g})")
    windows = parser.add_mutually_exclusive_group()
    windows.add_argument("--win64", dest="windows", action="store_const", const=True,
                         default=None, help="require a win64 binary (needs MinGW-w64)")
    windows.add_argument("--no-win64", dest="windows", action="store_const", const=False,
                         help="linux64 binary only")
    group = parser.add_argument_group("controller parameters (FMU start values)")
    for dest, (_, text) in _PARAMETER_OPTIONS.items():
        flag = "--" + (dest if dest in ("Kv", "Kw", "l1", "l2") else dest.replace("_", "-"))
        group.add_argument(flag, dest=dest, type=float, help=text)
    return parser


def _gains_from_file(path: Path) -> dict[str, float]:
    """Kv, Kw, and where present cutoff_hz, l1, l2 from a synthesis result file."""
    try:
        from synthesis.results import load_gains
    except ModuleNotFoundError as error:  # the synthesis package is optional here
        if error.name not in ("synthesis", "synthesis.results"):
            raise
        record = json.loads(path.read_text())
        gains = {key: record[key] for key in ("Kv", "Kw") if key in record}
        missing = {"Kv", "Kw"} - set(gains)
        if missing:
            raise ValueError(f"{path}: missing required key(s) {sorted(missing)}") from None
        if "cutoff_hz" in record:
            gains["cutoff_hz"] = record["cutoff_hz"]
        return {key: float(value) for key, value in gains.items()}
    gains = load_gains(path)
    if "schedule" in gains:
        print(f"sam-damping export-fmu: note: {path} holds a gain schedule; the FMU uses its "
              "fixed gains Kv, Kw, cutoff_hz", file=sys.stderr)
    return {key: float(gains[key]) for key in ("Kv", "Kw", "cutoff_hz", "l1", "l2")
            if key in gains}


def _parameters(args: argparse.Namespace) -> ControllerParameters:
    values: dict[str, float] = {}
    if args.gains is not None:
        values.update(_gains_from_file(args.gains))
    for dest, (field, _) in _PARAMETER_OPTIONS.items():
        value = getattr(args, dest)
        if value is not None:
            values[field] = value
    return replace(ControllerParameters(), **values)


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not (math.isfinite(args.rate_hz) and args.rate_hz > 0):
        parser.error(f"--rate-hz {args.rate_hz!r}: it must be > 0")
    try:
        parameters = _parameters(args)
        parameters.validate(1.0 / args.rate_hz)
    except (ValueError, OSError, KeyError) as error:
        print(f"sam-damping export-fmu: error: {error}", file=sys.stderr)
        return 2
    try:
        path = export_controller_fmu(args.output, fmi_version=args.fmi, parameters=parameters,
                                     rate_hz=args.rate_hz, windows=args.windows)
    except FmuBuildError as error:
        print(f"sam-damping export-fmu: build failed: {error}", file=sys.stderr)
        return 1
    with zipfile.ZipFile(path) as archive:
        binaries = sorted(name for name in archive.namelist() if name.startswith("binaries/"))
    p = parameters
    print(f"wrote {path} (FMI {args.fmi}.0 co-simulation, h = {1.0 / args.rate_hz!r} s)")
    print(f"  Kv = {p.Kv:g} N s/m, Kw = {p.Kw:g} N m s/rad, l1 = {p.l1:g} m, l2 = {p.l2:g} m, "
          f"cutoff = {p.cutoff_hz:.6g} Hz")
    print(f"  k_yaw = {p.k_yaw:g} N m/rad, d_yaw = {p.d_yaw:g} N m s/rad, "
          f"max_force = {p.max_force:g} N, max_torque = {p.max_torque:g} N m")
    for name in binaries:
        print(f"  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
