"""Build a co-simulation FMU (FMI 2.0 or 3.0) from C sources.

One function does it all, for any FMU the project ships (the damping controller, the crane,
the arm)::

    from fmu.packaging import build_fmu

    build_fmu("sam_controller",
              sources=[Path("controller.c"), Path("controller.h")],
              model_description_xml=xml_text,
              fmi_version=3,
              out=Path("controller.fmu"))

What it does:

1. checks that ``model_description_xml`` is well-formed, declares the requested FMI version
   and has a ``<CoSimulation modelIdentifier="...">`` equal to ``model_identifier``;
2. copies ``sources`` (``.c`` files and headers, flat: each file keeps only its name) into
   ``sources/`` of a staging folder, with the FMI headers that fmpy ships
   (``fmpy/c-code/fmi{2,3}*.h``) unless ``bundle_fmi_headers=False``;
3. compiles every ``.c`` file of ``sources/`` with gcc into a shared library, using only
   ``sources/`` (and ``include_dirs``) as include path, so the archive's own sources are
   proven to build on their own:

   - FMI 2: ``binaries/linux64/<model_identifier>.so``
   - FMI 3: ``binaries/x86_64-linux/<model_identifier>.so``

   and, when a MinGW-w64 cross compiler (``x86_64-w64-mingw32-gcc``) is installed and
   ``windows`` is not False, ``binaries/win64/<id>.dll`` (FMI 2) or
   ``binaries/x86_64-windows/<id>.dll`` (FMI 3), linked statically so it needs no MinGW DLL;
4. describes the sources for tools that compile them for their own platform: for FMI 2 a
   ``<SourceFiles>`` list inside ``<CoSimulation>`` of the model description (added when the
   given XML has none), for FMI 3 ``sources/buildDescription.xml``;
5. zips modelDescription.xml, binaries/, sources/ and ``extra_files`` (e.g. documentation)
   into ``out``, deterministically (sorted entries, fixed time stamps).

Only the gcc command line is platform specific; the host is assumed to be x86-64 Linux (the
project's machines and CI). An FMI 3.0 library must export *every* function of
fmi3Functions.h (fmpy resolves them all when it loads the library), so FMI 3 sources must
define them all, returning fmi3Error for what the FMU does not support;
:func:`missing_exports` checks a built library for that.
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

__all__ = [
    "add_real_variable",
    "real_literal",
    "FmuBuildError",
    "binary_platform",
    "build_description_xml",
    "build_fmu",
    "compile_shared_library",
    "find_windows_cross_compiler",
    "fmi_function_names",
    "fmi_header_dir",
    "fmi_headers",
    "missing_exports",
]

# Fixed time stamp of the archive entries, so the same inputs give the same .fmu bytes.
_ZIP_DATE_TIME = (2000, 1, 1, 0, 0, 0)

_PLATFORMS = {
    # (fmi_version, os) -> folder under binaries/
    (2, "linux"): "linux64",
    (3, "linux"): "x86_64-linux",
    (2, "windows"): "win64",
    (3, "windows"): "x86_64-windows",
}

_LIBRARY_SUFFIX = {"linux": ".so", "windows": ".dll"}

_DEFAULT_CFLAGS = ("-O2", "-std=c99", "-Wall", "-Wextra", "-Werror=implicit-function-declaration")


class FmuBuildError(RuntimeError):
    """The FMU could not be built: bad model description, or the compiler failed."""


def fmi_header_dir() -> Path:
    """The folder of FMI headers shipped by the installed fmpy package (``fmpy/c-code``)."""
    import fmpy

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file() or not (path / "fmi3Functions.h").is_file():
        raise FmuBuildError(f"fmpy at {path.parent} ships no FMI headers in c-code/")
    return path


def fmi_headers(fmi_version: int) -> list[Path]:
    """The FMI header files (``fmi2*.h`` or ``fmi3*.h``) of one FMI version, from fmpy."""
    _check_version(fmi_version)
    return sorted(fmi_header_dir().glob(f"fmi{fmi_version}*.h"))


def fmi_function_names(fmi_version: int) -> list[str]:
    """Every function an FMI 2.0 or 3.0 shared library must export, read from fmpy's header."""
    _check_version(fmi_version)
    header = fmi_header_dir() / f"fmi{fmi_version}Functions.h"
    pattern = re.compile(rf"^\s*FMI{fmi_version}_Export\s+\w+TYPE\s+(fmi{fmi_version}\w+)\s*;",
                         re.MULTILINE)
    names = pattern.findall(header.read_text())
    if not names:
        raise FmuBuildError(f"no exported functions found in {header}")
    return names


def binary_platform(fmi_version: int, os_name: str = "linux") -> str:
    """The ``binaries/`` sub-folder for x86-64 ``os_name`` ('linux' or 'windows')."""
    _check_version(fmi_version)
    try:
        return _PLATFORMS[(fmi_version, os_name)]
    except KeyError:
        raise ValueError(f"os_name = {os_name!r}: expected 'linux' or 'windows'") from None


def find_windows_cross_compiler() -> str | None:
    """Path of the MinGW-w64 cross compiler for 64-bit Windows, or None if not installed."""
    return shutil.which("x86_64-w64-mingw32-gcc")


def compile_shared_library(
    model_identifier: str,
    c_sources: Sequence[Path],
    out_dir: Path,
    fmi_version: int,
    include_dirs: Sequence[Path] = (),
    defines: Mapping[str, str | None] | None = None,
    os_name: str = "linux",
    compiler: str | None = None,
    cflags: Sequence[str] = _DEFAULT_CFLAGS,
) -> Path:
    """Compile ``c_sources`` into ``out_dir/<model_identifier>.so`` (or ``.dll``) and return it.

    ``include_dirs`` come before fmpy's FMI header folder on the include path. Symbols are
    hidden by default (``-fvisibility=hidden``): only the functions the FMI headers mark for
    export are visible, so several FMUs can share a process. Raises FmuBuildError with the
    compiler's output when the compiler fails.
    """
    _check_identifier(model_identifier)
    _check_version(fmi_version)
    suffix = _LIBRARY_SUFFIX.get(os_name)
    if suffix is None:
        raise ValueError(f"os_name = {os_name!r}: expected 'linux' or 'windows'")
    if compiler is None:
        compiler = "gcc" if os_name == "linux" else find_windows_cross_compiler()
        if compiler is None:
            raise FmuBuildError("no x86_64-w64-mingw32-gcc cross compiler installed")
    c_sources = [Path(source) for source in c_sources]
    if not c_sources:
        raise ValueError("c_sources is empty: nothing to compile")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    library = out_dir / f"{model_identifier}{suffix}"

    command = [compiler, "-shared", *cflags]
    if os_name == "linux":
        command += ["-fPIC", "-fvisibility=hidden"]
    else:
        # No dependency on MinGW's runtime DLLs on the target machine.
        command += ["-static", "-static-libgcc"]
    for directory in [*include_dirs, fmi_header_dir()]:
        command += ["-I", str(directory)]
    for name, value in (defines or {}).items():
        command.append(f"-D{name}" if value is None else f"-D{name}={value}")
    command += ["-o", str(library), *map(str, c_sources), "-lm"]

    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise FmuBuildError(
            f"compiling {model_identifier} failed (exit code {result.returncode}):\n"
            f"{' '.join(command)}\n{result.stderr}"
        )
    return library


def missing_exports(library: Path, fmi_version: int) -> list[str]:
    """The FMI functions that a Linux shared library does not export (empty when complete)."""
    handle = ctypes.CDLL(str(Path(library).resolve()))
    return [name for name in fmi_function_names(fmi_version) if not hasattr(handle, name)]


def build_description_xml(
    model_identifier: str,
    source_names: Sequence[str],
    defines: Mapping[str, str | None] | None = None,
    language: str = "C99",
) -> str:
    """The FMI 3.0 ``sources/buildDescription.xml`` for one C source file set.

    File names are relative to ``sources/``, which is also the one include directory.
    """
    _check_identifier(model_identifier)
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    file_set = ET.SubElement(configuration, "SourceFileSet", language=language)
    for name in source_names:
        ET.SubElement(file_set, "SourceFile", name=name)
    for name, value in (defines or {}).items():
        attributes = {"name": name}
        if value is not None:
            attributes["value"] = str(value)
        ET.SubElement(file_set, "PreprocessorDefinition", attributes)
    ET.SubElement(file_set, "IncludeDirectory", name=".")
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def build_fmu(
    model_identifier: str,
    sources: Sequence[Path],
    model_description_xml: str,
    fmi_version: int,
    out: Path,
    include_dirs: Sequence[Path] = (),
    defines: Mapping[str, str | None] | None = None,
    windows: bool | None = None,
    bundle_fmi_headers: bool = True,
    extra_files: Mapping[str, Path] | None = None,
    cflags: Sequence[str] = _DEFAULT_CFLAGS,
) -> Path:
    """Compile ``sources`` and pack a co-simulation FMU into ``out``; return ``out``.

    Parameters:
        model_identifier: the library's name, equal to the model description's
            ``CoSimulation/@modelIdentifier`` (a C identifier).
        sources: C sources and headers; every ``.c`` file is compiled, every file goes into
            ``sources/`` of the archive under its own name (names must be unique).
        model_description_xml: the complete modelDescription.xml text, for ``fmi_version``.
        fmi_version: 2 or 3.
        out: the ``.fmu`` file to write (its folder is created).
        include_dirs: extra include folders for the compiler. Headers found only there are
            not in the archive: list them in ``sources`` if a tool must rebuild the FMU.
        defines: preprocessor definitions for the compiler (``None`` value: ``-DNAME``); for
            FMI 3 they are also written into the build description. FMI 2 has no place for
            them, so prefer a generated header listed in ``sources``.
        windows: also cross-compile a 64-bit Windows DLL: True requires the MinGW-w64
            compiler, None (default) does it when it is installed, False never.
        bundle_fmi_headers: copy fmpy's ``fmi{2,3}*.h`` into ``sources/`` so the archive
            compiles with a bare C compiler.
        extra_files: more archive members, ``{"documentation/index.html": Path(...)}``.
        cflags: compiler flags other than the platform's shared-library flags.

    Raises FmuBuildError when the model description does not fit, or a compiler fails.
    """
    _check_identifier(model_identifier)
    _check_version(fmi_version)
    sources = [Path(source) for source in sources]
    names = [source.name for source in sources]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise ValueError(f"sources: file names must be unique in sources/, repeated: {duplicates}")
    for source in sources:
        if not source.is_file():
            raise FileNotFoundError(f"source file {source} does not exist")
    c_names = [name for name in names if name.endswith(".c")]
    if not c_names:
        raise ValueError(f"sources {names}: no .c file to compile")
    if windows and find_windows_cross_compiler() is None:
        raise FmuBuildError("windows=True but no x86_64-w64-mingw32-gcc cross compiler installed")
    build_windows = find_windows_cross_compiler() is not None if windows is None else windows

    model_description_xml = _checked_model_description(
        model_description_xml, model_identifier, fmi_version, c_names
    )
    out = Path(out)
    with tempfile.TemporaryDirectory(prefix=f"{model_identifier}-fmu-") as staging_name:
        staging = Path(staging_name)
        source_dir = staging / "sources"
        source_dir.mkdir()
        for source in sources:
            shutil.copyfile(source, source_dir / source.name)
        if bundle_fmi_headers:
            for header in fmi_headers(fmi_version):
                if header.name not in names:
                    shutil.copyfile(header, source_dir / header.name)
        if fmi_version == 3:
            (source_dir / "buildDescription.xml").write_text(
                build_description_xml(model_identifier, c_names, defines)
            )
        (staging / "modelDescription.xml").write_text(model_description_xml, encoding="utf-8")

        staged_c_sources = [source_dir / name for name in c_names]
        os_names = ["linux"] + (["windows"] if build_windows else [])
        for os_name in os_names:
            compile_shared_library(
                model_identifier,
                staged_c_sources,
                staging / "binaries" / binary_platform(fmi_version, os_name),
                fmi_version,
                include_dirs=[source_dir, *include_dirs],
                defines=defines,
                os_name=os_name,
                cflags=cflags,
            )
        for archive_name, path in (extra_files or {}).items():
            target = staging / archive_name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)

        out.parent.mkdir(parents=True, exist_ok=True)
        _zip_folder(staging, out)
    return out


def real_literal(value: float) -> str:
    """Shortest decimal that reads back as the same double (valid in XML and in C)."""
    if not math.isfinite(value):
        raise ValueError(f"start value {value!r} is not finite")
    return repr(float(value))


def add_real_variable(model_variables: ET.Element, attributes: Mapping[str, str],
                      type_attributes: Mapping[str, str], fmi_version: int) -> ET.Element:
    """One real variable in a modelDescription's ModelVariables: FMI 2's ScalarVariable with a
    Real child, or FMI 3's Float64 element with the type attributes on it."""
    _check_version(fmi_version)
    if fmi_version == 2:
        scalar = ET.SubElement(model_variables, "ScalarVariable", dict(attributes))
        ET.SubElement(scalar, "Real", dict(type_attributes))
        return scalar
    return ET.SubElement(model_variables, "Float64", {**attributes, **type_attributes})


def _check_version(fmi_version: int) -> None:
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version = {fmi_version!r}: expected 2 or 3")


def _check_identifier(model_identifier: str) -> None:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", model_identifier or ""):
        raise ValueError(f"model_identifier = {model_identifier!r} is not a C identifier")


def _checked_model_description(
    xml_text: str, model_identifier: str, fmi_version: int, c_names: Sequence[str]
) -> str:
    """Check the model description against the build request; add FMI 2 <SourceFiles>."""
    try:
        root = ET.fromstring(xml_text.encode("utf-8"))
    except ET.ParseError as error:
        raise FmuBuildError(f"modelDescription.xml is not well-formed: {error}") from None
    if root.tag != "fmiModelDescription":
        raise FmuBuildError(f"modelDescription.xml root is <{root.tag}>, "
                            "expected <fmiModelDescription>")
    declared = root.get("fmiVersion", "")
    if not declared.startswith(f"{fmi_version}."):
        raise FmuBuildError(f"modelDescription.xml declares fmiVersion={declared!r} "
                            f"but fmi_version = {fmi_version}")
    co_simulation = root.find("CoSimulation")
    if co_simulation is None:
        raise FmuBuildError("modelDescription.xml has no <CoSimulation> element")
    if co_simulation.get("modelIdentifier") != model_identifier:
        raise FmuBuildError(
            f"CoSimulation modelIdentifier={co_simulation.get('modelIdentifier')!r} "
            f"differs from model_identifier = {model_identifier!r}"
        )
    if fmi_version == 3 or co_simulation.find("SourceFiles") is not None:
        return xml_text

    # FMI 2 keeps the list of sources in the model description: insert it (keep comments).
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    root = ET.fromstring(xml_text.encode("utf-8"), parser=parser)
    co_simulation = root.find("CoSimulation")
    source_files = ET.Element("SourceFiles")
    for name in c_names:
        ET.SubElement(source_files, "File", name=name)
    co_simulation.insert(0, source_files)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def _zip_folder(folder: Path, out: Path) -> None:
    """Zip ``folder``'s contents into ``out`` with sorted entries and fixed time stamps."""
    files = sorted(path for path in folder.rglob("*") if path.is_file())
    temporary = out.with_name(out.name + ".part")
    with zipfile.ZipFile(temporary, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in files:
            info = zipfile.ZipInfo(path.relative_to(folder).as_posix(), _ZIP_DATE_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if os.access(path, os.X_OK) else 0o644) << 16
            archive.writestr(info, path.read_bytes())
    temporary.replace(out)
