"""Build every FMU the project ships: crane and arm (fmu.project_fmus) and, where
fmu.export provides it, the damping controller, each as FMI 2.0 and FMI 3.0."""

from __future__ import annotations

from pathlib import Path

from fmu.project_fmus import build_arm_fmu, build_crane_fmu


def fmu_file_name(model: str, fmi_version: int) -> str:
    """File name of a project FMU: ``sam_<model>_fmi<version>.fmu``."""
    return f"sam_{model}_fmi{fmi_version}.fmu"


def build_all(out_dir: Path, fmi_versions=(2, 3), windows: bool | None = False,
              include_controller: bool = True) -> list[Path]:
    """Build the project's FMUs into ``out_dir``; return their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    built = []
    for version in fmi_versions:
        built.append(build_crane_fmu(out_dir / fmu_file_name("crane", version), version,
                                     windows=windows))
        built.append(build_arm_fmu(out_dir / fmu_file_name("arm", version), version,
                                   windows=windows))
        if include_controller:
            try:
                from fmu.export import export_controller_fmu
            except ImportError:
                continue
            built.append(export_controller_fmu(out_dir / fmu_file_name("controller", version),
                                               fmi_version=version, windows=windows))
    return built
