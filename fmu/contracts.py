"""Interface contracts of the FMUs the SAM diagram accepts in place of its own models.

A contract (``fmu/contracts/<name>.json``, described for people in docs/fmu-interfaces.md)
lists the vector ports of one kind of FMU: per port its direction (``output`` of the FMU or
``input`` to it), whether an FMU must have it, its frame, and the FMU variables that make up
its elements, in order, each with its unit. Variables are Float64 (FMI 2: Real) scalars.

`FmuBlock.from_contract` checks an FMU against a contract: every required port's variables
must exist with the right causality, type and unit; an optional port is used when the FMU
has all its variables and refused when it has only some of them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

CONTRACT_DIR = Path(__file__).resolve().parent / "contracts"


@dataclass(frozen=True)
class PortMap:
    """A vector port assembled from named scalar FMU variables, with one unit per element."""

    variables: tuple[str, ...]
    units: tuple[str, ...]

    def __post_init__(self):
        if len(self.variables) != len(self.units):
            raise ValueError(f"port map {self.variables}: {len(self.variables)} variables but "
                             f"{len(self.units)} units")
        if not self.variables:
            raise ValueError("a port map needs at least one variable")

    @classmethod
    def uniform(cls, variables, unit: str) -> PortMap:
        variables = tuple(variables)
        return cls(variables, (unit,) * len(variables))


@dataclass(frozen=True)
class ContractPort:
    name: str
    direction: str  # "output" (of the FMU) or "input" (to the FMU)
    required: bool
    frame: str
    description: str
    port_map: PortMap


@dataclass(frozen=True)
class Contract:
    name: str
    version: str
    description: str
    frames: dict
    ports: tuple[ContractPort, ...]

    def port(self, name: str) -> ContractPort:
        for port in self.ports:
            if port.name == name:
                return port
        raise KeyError(f"contract {self.name!r} has no port {name!r}")

    def outputs(self) -> tuple[ContractPort, ...]:
        return tuple(p for p in self.ports if p.direction == "output")

    def inputs(self) -> tuple[ContractPort, ...]:
        return tuple(p for p in self.ports if p.direction == "input")


def load_contract(name_or_path: str | Path) -> Contract:
    """The contract ``crane`` or ``arm`` (or one from a JSON file path)."""
    path = Path(name_or_path)
    if path.suffix != ".json":
        path = CONTRACT_DIR / f"{name_or_path}.json"
    data = json.loads(path.read_text())
    ports = []
    for port in data["ports"]:
        if port["direction"] not in ("input", "output"):
            raise ValueError(f"{path}: port {port['name']!r} has direction "
                             f"{port['direction']!r}, expected 'input' or 'output'")
        ports.append(ContractPort(
            name=port["name"], direction=port["direction"], required=bool(port["required"]),
            frame=port.get("frame", ""), description=port.get("description", ""),
            port_map=PortMap(tuple(v["name"] for v in port["variables"]),
                             tuple(v["unit"] for v in port["variables"]))))
    return Contract(name=data["name"], version=data["version"],
                    description=data["description"], frames=dict(data.get("frames", {})),
                    ports=tuple(ports))


def contract_variables(contract: Contract) -> list[tuple[str, str, str]]:
    """(variable name, causality, unit) of every variable of the contract, in port order."""
    rows = []
    for port in contract.ports:
        for name, unit in zip(port.port_map.variables, port.port_map.units, strict=True):
            rows.append((name, port.direction, unit))
    return rows
