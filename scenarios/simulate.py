"""Run a scenario by name: `sam-damping simulate NAME [OPTIONS]` (NAME --help for its options)."""

from __future__ import annotations

import importlib
import sys

SCENARIOS = {
    "release": "lift the platform and let it swing freely; spectrum and mode frequencies",
    "push": "a horizontal push on the platform at rest; passive vs proposed vs ideal",
    "extreme": "every joint angle starts at 45 deg; every state converges",
    "crane_travel": "the crane moves the suspension point and stops; passive vs proposed",
    "arm_jerk": "jerky arm moves from t = 10 s; proposed vs ideal",
    "winch": "the chain length changes during the run; fixed vs scheduled gains",
    "gain_schedule": "fixed vs scheduled gains in closed loop at l1 = 4 m and 10 m",
}


def _usage() -> str:
    lines = ["usage: sam-damping simulate NAME [OPTIONS]", "", "scenarios:"]
    lines += [f"  {name:<13} {text}" for name, text in SCENARIOS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    name = argv[0]
    if name not in SCENARIOS:
        print(f"sam-damping simulate: unknown scenario {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    try:
        module = importlib.import_module(f"scenarios.{name}")
    except ModuleNotFoundError as error:
        if error.name == f"scenarios.{name}":
            print(f"sam-damping simulate: scenario {name!r} is not available in this version",
                  file=sys.stderr)
            return 2
        raise
    return int(module.main(argv[1:]) or 0)
