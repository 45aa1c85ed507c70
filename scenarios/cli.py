"""The `sam-damping` command: one entry point, subcommands dispatched to their modules.

Each subcommand is a `main(argv)` function somewhere in the package, imported only when it is
called so that `sam-damping --help` stays fast.
"""

from __future__ import annotations

import importlib
import sys

# subcommand -> (module:function, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("scenarios.simulate:main", "run a scenario (release, push, extreme, ...)"),
    "synth": ("synthesis.cli:main", "design Kv, Kw by output-feedback LQR (iterative LMIs)"),
    "fmu": ("fmu.cli:main", "build the project's FMUs from source"),
    "export-fmu": ("fmu.export_cli:main", "export the damping controller as a C FMU"),
    "sweep": ("scenarios.sweep:main", "stability sweep over many closed-loop cases"),
}


def _usage() -> str:
    lines = ["usage: sam-damping COMMAND [ARGS...]", "", "commands:"]
    for name, (_, text) in COMMANDS.items():
        lines.append(f"  {name:<12} {text}")
    lines.append("")
    lines.append("Run 'sam-damping COMMAND --help' for the options of a command.")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"sam-damping: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    target, _ = COMMANDS[name]
    module_name, function_name = target.split(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name == module_name:
            print(f"sam-damping: command {name!r} is not available in this version",
                  file=sys.stderr)
            return 2
        raise
    result = getattr(module, function_name)(rest)
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
