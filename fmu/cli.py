"""`sam-damping fmu`: build the project's FMUs from source.

    sam-damping fmu build --out DIR [--fmi 2,3] [--no-controller] [--windows]

writes sam_crane_fmi{2,3}.fmu, sam_arm_fmi{2,3}.fmu and sam_controller_fmi{2,3}.fmu (the
damping controller, from fmu.export) into DIR, compiled with gcc against fmpy's FMI headers.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sam-damping fmu", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = p.add_subparsers(dest="command", required=True)
    build = commands.add_parser("build", help="build the crane, arm and controller FMUs")
    build.add_argument("--out", required=True, metavar="DIR", help="output folder")
    build.add_argument("--fmi", default="2,3",
                       help="comma-separated FMI versions to build (default 2,3)")
    build.add_argument("--no-controller", action="store_true",
                       help="build only the crane and arm FMUs")
    build.add_argument("--windows", action="store_true",
                       help="also cross-compile win64 binaries (needs x86_64-w64-mingw32-gcc)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    from fmu.build_all import build_all
    from fmu.packaging import FmuBuildError

    try:
        versions = tuple(int(v) for v in args.fmi.split(",") if v.strip())
    except ValueError:
        print(f"error: --fmi {args.fmi!r}: expected versions like 2,3", file=sys.stderr)
        return 2
    if not versions or any(v not in (2, 3) for v in versions):
        print(f"error: --fmi {args.fmi!r}: FMI versions must be 2 and/or 3", file=sys.stderr)
        return 2
    try:
        paths = build_all(Path(args.out), versions, windows=True if args.windows else False,
                          include_controller=not args.no_controller)
    except FmuBuildError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
