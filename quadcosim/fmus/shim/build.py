"""The shim of a pythonfmu FMU: shim.c compiled for each platform and put in front of pythonfmu's library.

`install(fmu, model, compilers)` rewrites an FMU archive pythonfmu has built: for each platform of
`compilers`, pythonfmu's `binaries/<platform>/<model>.so|.dll` becomes `<model>_pythonfmu.so|.dll`
beside it, and the shim takes its name. A platform without a compiler loses its binary: pythonfmu's
alone would contradict the modelDescription, which declares the derivative calls. With linux64, the
archive gets `resources/shim_python.txt` too: the Python the shim starts when its host has none
(quadcosim/fmus/shim/python.py). shim.c is
compiled with `shim_model.h`, written here from the FMU's interface table (`header`): per value
reference the variable's name, whether it is an input or an output with derivatives, their
order, and its partner (quadcosim/fmus/runtime/derivatives.py).

`install3(fmu, model, compiler)` does the same for a pythonfmu3 FMU (FMI 3.0) on Linux alone, with
shim3.c, which only forwards and loads Python: its other platforms keep pythonfmu3's library.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import zipfile
from collections.abc import Mapping
from pathlib import Path

import fmpy
from fmpy import read_model_description

from ...components.parameters import load_parameters
from ..interface.controller import CONTROLLER
from ..interface.propulsion import PROPULSION
from ..interface.rigid_body import RIGID_BODY
from ..interface.table import Table
from ..runtime.derivatives import partners
from . import python

HERE = Path(__file__).resolve().parent
SHIM_C, SHIM3_C = HERE / "shim.c", HERE / "shim3.c"
#: The files the shims are made from (an FMU's sources include them).
SOURCES = (
    SHIM_C,
    SHIM3_C,
    *(HERE / name for name in ("python_runtime.c", "build.py", "toolchain.py", "python.py")),
)
#: The one platform of the FMI 3.0 shim (FMI 3.0's linux64): elsewhere pythonfmu3's library stays alone.
FMI3_PLATFORM = "x86_64-linux"
EXTENSIONS = {"linux64": ".so", "win64": ".dll"}
#: Flags besides -O2 and the include folders, per platform.
FLAGS = {
    "linux64": ("-shared", "-fPIC", "-fvisibility=hidden", "-pthread"),
    "win64": ("-shared", "-static-libgcc"),
}
LIBRARIES = {"linux64": ("-ldl", "-lm"), "win64": ()}
INTERFACES = {interface.model: interface for interface in (PROPULSION, RIGID_BODY, CONTROLLER)}
KINDS = {"input": "i", "output": "o"}


class ShimBuildError(RuntimeError):
    """The shim could not be compiled or installed (a one-line reason)."""


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_list(items) -> str:
    return "{" + ", ".join(map(str, items)) + "}"


def header(model: str, table: Table) -> str:
    """shim_model.h of an FMU: its variables' names, derivative kinds and orders, partners."""
    variables, partner = table.variables, {v.name: vr for v, vr in partners(table)}
    names = [v.name for v in variables]
    if any(v.derivative_order > 1 for v in variables):
        raise ShimBuildError(f"{model}: the shim has partners for derivatives of order 1 only")
    kinds = "".join(KINDS[v.causality] if v.name in partner else "-" for v in variables)
    lists = {kind: ", ".join(v.name for v in variables if v.name in partner and v.causality == causality)
             for causality, kind in KINDS.items()}  # fmt: skip
    return "\n".join((
        f"/* {model}: written by quadcosim/fmus/shim/build.py from the interface table; do not edit. */",
        f"#define MODEL_IDENTIFIER {_c_string(model)}",
        f"#define N_VARIABLES {len(variables)}",
        f"#define INTERPOLATED {_c_string(lists['i'])}",
        f"#define DIFFERENTIATED {_c_string(lists['o'])}",
        "/* Per value reference: 'i' an input, 'o' an output with derivatives, '-' neither. */",
        f"static const char DERIVATIVE_KIND[N_VARIABLES + 1] = {_c_string(kinds)};",
        f"static const int DERIVATIVE_ORDER[N_VARIABLES] = {_c_list(v.derivative_order for v in variables)};",
        "/* The partner's value reference: the rate of an input, the derivative of an output. */",
        "static const fmi2ValueReference PARTNER[N_VARIABLES] = "
        f"{_c_list(partner.get(v.name, 0) for v in variables)};",
        f"static const char *const VARIABLE_NAMES[N_VARIABLES] = {_c_list(map(_c_string, names))};",
        "",
    ))  # fmt: skip


def compile_shim(platform: str, compiler: str, header_dir: Path, library: Path, source: Path = SHIM_C) -> str:
    """Compile a shim.

    Parameters:
        platform: linux64 or win64 (its flags and libraries).
        compiler: the C compiler for it.
        header_dir: the folder of shim_model.h (shim.c's; shim3.c needs none).
        library: the shared library to write.
        source: shim.c or shim3.c.

    Returns:
        The compiler's warnings ("" when none).

    Raises:
        ShimBuildError: it does not compile (the compiler's first error).
    """
    includes = ("-I", str(Path(fmpy.__file__).parent / "c-code"), "-I", str(header_dir))
    command = [compiler, "-std=c99", "-O2", "-Wall", "-Wextra", *FLAGS[platform], *includes,
               "-o", str(library), str(source), *LIBRARIES[platform]]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        lines = result.stderr.strip().splitlines() or [f"exit status {result.returncode}"]
        raise ShimBuildError(f"{compiler} could not compile {source} for {platform}: "
                             f"{next((line for line in lines if 'error' in line), lines[0])}")  # fmt: skip
    return result.stderr.strip()


def _check(fmu: Path, model: str, table: Table) -> None:
    """The modelDescription pythonfmu wrote numbers the table's variables in order (the header's)."""
    md = read_model_description(str(fmu), validate=False)
    declared = [(v.valueReference, v.name) for v in md.modelVariables]
    if declared != list(enumerate(v.name for v in table.variables)):
        raise ShimBuildError(f"{fmu}: the modelDescription's value references are not the table's of {model}")


def install(fmu: Path, model: str, compilers: Mapping[str, str]) -> None:
    """Put the shim, compiled for each platform of `compilers`, in front of pythonfmu's library in
    the archive `fmu`, and drop the binaries of the other platforms (rewritten atomically)."""
    table = INTERFACES[model].table(load_parameters())
    _check(fmu, model, table)
    with tempfile.TemporaryDirectory(prefix="quadcosim-shim-") as work:
        (Path(work) / "shim_model.h").write_text(header(model, table))
        shims = {}
        for platform, compiler in compilers.items():
            shims[platform] = Path(work) / f"{model}{EXTENSIONS[platform]}"
            compile_shim(platform, compiler, Path(work), shims[platform])
        folders = {f"binaries/{platform}": shim for platform, shim in shims.items()}
        _put(fmu, model, folders, keep_others=False)


def install3(fmu: Path, model: str, compiler: str) -> None:
    """Put shim3.c in front of pythonfmu3's Linux library in an FMI 3.0 FMU archive.

    binaries/x86_64-linux/<model>.so becomes <model>_pythonfmu.so and the shim takes its name;
    the other platforms' libraries stay; resources/ gets the record. Rewritten atomically.

    Parameters:
        fmu: the archive pythonfmu3 built.
        model: its modelIdentifier.
        compiler: linux64's C compiler.

    Raises:
        ShimBuildError: the shim does not compile, or the archive has no Linux library.
    """
    with tempfile.TemporaryDirectory(prefix="quadcosim-shim-") as work:
        library = Path(work) / f"{model}.so"
        compile_shim("linux64", compiler, Path(work), library, SHIM3_C)
        _put(fmu, model, {f"binaries/{FMI3_PLATFORM}": library}, keep_others=True)


def _put(fmu: Path, model: str, shims: Mapping[str, Path], keep_others: bool) -> None:
    """Rewrite an FMU archive with shims in front of pythonfmu's libraries (atomically).

    Parameters:
        fmu: the archive.
        model: its modelIdentifier.
        shims: per folder (binaries/<platform>), the compiled shim, named as pythonfmu's library
            there (<model>.so or .dll), which becomes <model>_pythonfmu.so or .dll.
        keep_others: keep the other folders' binaries (else they go).

    With a Linux (.so) shim, resources/ gets the record of the Python it loads.

    Raises:
        ShimBuildError: the archive has no library in one of the folders.
    """
    partial = fmu.with_name(fmu.name + ".partial")
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
        shipped = set()
        for info in source.infolist():
            folder, _, name = info.filename.rpartition("/")
            if folder in shims and name == shims[folder].name:
                archive.writestr(f"{folder}/{model}_pythonfmu{shims[folder].suffix}", source.read(info))
                archive.write(shims[folder], info.filename)
                shipped.add(folder)
            elif keep_others or not folder.startswith("binaries/"):
                archive.writestr(info, source.read(info))
        if any(shim.suffix == ".so" for shim in shims.values()):
            archive.writestr(f"resources/{python.RECORD}", python.record())
        if shipped != set(shims):
            missing = ", ".join(sorted(folder.removeprefix("binaries/") for folder in set(shims) - shipped))
            raise ShimBuildError(f"{fmu}: pythonfmu's archive has no library for {missing}")
    os.replace(partial, fmu)
