"""Build the three pythonfmu FMUs: Propulsion.fmu, RigidBody.fmu and Controller.fmu.

Each FMU carries its physics under names no host or other FMU uses: all pythonfmu FMUs in a
process share one interpreter, and an FMU imports the first module of a name it finds. For an FMU
whose sources hash to H (first 12 hex digits h), resources/ holds

    quadcosim_<fmu>_fmu_<h>.py              the slave script (fmus/quadcosim_<fmu>_fmu.py): imports only
    _quadcosim_<fmu>_<h>/__init__.py        SOURCE_HASH = H, VERSION, DERIVATIVES
    _quadcosim_<fmu>_<h>/components/        quadcosim.components (relative imports only)
    _quadcosim_<fmu>_<h>/fmus/interface/    quadcosim.fmus.interface: the interface tables
    _quadcosim_<fmu>_<h>/fmus/runtime/      quadcosim.fmus.runtime: SlaveBase and its parts
    _quadcosim_<fmu>_<h>/fmus/slaves/       quadcosim.fmus.slaves: the slave classes
    shim_python.txt                         with the shim: the Python it loads in a host without one

so the package stands in for `quadcosim` and the script's imports of `quadcosim.` are rewritten
to it. The GUID is a hash of H and the model name, so it changes exactly when the sources do.

With a C compiler (quadcosim/fmus/shim/toolchain.py) the FMU's library for linux64, and for win64 with
mingw-w64, is the shim of quadcosim/fmus/shim/ in front of pythonfmu's, and the FMU declares input
interpolation and output derivatives (DERIVATIVES = True); a platform without a compiler gets no
binary. Without gcc the FMU is pythonfmu's alone, without derivatives. The platforms are part of H,
and so is the Python the linux64 shim records (resources/shim_python.txt: quadcosim/fmus/shim/python.py),
so that `quadcosim build` makes a new FMU when that Python moves.
FMUs built on demand go to the per-user cache (`quadcosim.cache`), one folder per version:
`<cache>/build/<name>-<h>/<name>.fmu`, never into the installed package.

`fmi=3` builds the same three as FMI 3.0 FMUs with pythonfmu3 (`<cache>/build/<name>-fmi3-<h>/`):
the script is quadcosim/fmus/quadcosim_<fmu>_fmu3.py, the package `_quadcosim_<fmu>3_<h>` carries
quadcosim/fmus/fmi3/ besides, and resources/pythonfmu/ holds pythonfmu 0.7.0's Python sources, which the
FMI 2.0 slave behind each FMI 3.0 block is written against (quadcosim/fmus/fmi3/__init__.py). With gcc,
binaries/x86_64-linux/ has the FMI 3.0 shim (quadcosim/fmus/shim/shim3.c) in front of pythonfmu3's library,
and resources/ the same record; the other platforms keep pythonfmu3's library alone.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import re
import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import pythonfmu
from fmpy import read_model_description

from .. import components
from ..cache import cache_dir
from . import supported
from .runtime.description import fmu_guid
from .shim import build as shim
from .shim.python import record as python_record
from .shim.toolchain import compilers

supported.require("pythonfmu")  # pythonfmu3 where it is imported, when an FMI 3.0 FMU is built

FMUS_DIR = Path(__file__).resolve().parent
COMPONENTS_DIR = Path(components.__file__).resolve().parent
#: The packages of quadcosim.fmus an FMU carries, at the same place in its package (FMI 3.0: and fmi3).
SHIPPED = ("interface", "runtime", "slaves")
PYTHONFMU_DIR = Path(pythonfmu.__file__).resolve().parent

_IMPORT = re.compile(r"^from quadcosim\.(components|fmus\.(?:interface|runtime|slaves|fmi3))\b", re.MULTILINE)
_LEFT_OVER = re.compile(r"^\s*(from|import)\s+quadcosim\b", re.MULTILINE)


def build_dir() -> Path:
    """Where FMUs are built on demand: `<cache>/build`."""
    return cache_dir() / "build"


@dataclass(frozen=True)
class Fmu:
    """One FMU: its model name (the slave class and the file name), its slave script, its FMI version."""

    name: str
    key: str  # lower-case name used in module names
    fmi: int = 2  # 2: pythonfmu 0.7.0; 3: pythonfmu3

    @property
    def script(self) -> Path:
        return FMUS_DIR / f"quadcosim_{self.key}_fmu{'3' if self.fmi == 3 else ''}.py"

    @property
    def shipped(self) -> tuple[str, ...]:
        return (*SHIPPED, "fmi3") if self.fmi == 3 else SHIPPED

    @property
    def stem(self) -> str:
        """Its name in the names of its package, script and cache folder."""
        return f"{self.key}3" if self.fmi == 3 else self.key


FMUS = (Fmu("Propulsion", "propulsion"), Fmu("RigidBody", "rigid_body"), Fmu("Controller", "controller"))
#: The same three as FMI 3.0 FMUs.
FMUS3 = tuple(dataclasses.replace(fmu, fmi=3) for fmu in FMUS)


def _files(folder: Path) -> list[Path]:
    """The Python and TOML files of a package, sorted."""
    found = []
    for root, folders, names in os.walk(folder):
        folders[:] = [name for name in folders if name != "__pycache__"]
        found += [Path(root, name) for name in names if name.endswith((".py", ".toml"))]
    return sorted(path for path in found if path.is_file())


def sources(fmu: Fmu) -> list[Path]:
    """The files an FMU is made from (its version hash covers exactly these)."""
    shipped = [path for name in fmu.shipped for path in _files(FMUS_DIR / name)]
    shared = [FMUS_DIR / name for name in ("build.py", "documentation.py")]
    return [*_files(COMPONENTS_DIR), *shipped, *shared, *shim.SOURCES, fmu.script]


@functools.cache
def version() -> str:
    """The quadcosim version the FMUs declare (looked up once per process)."""
    from importlib import metadata

    try:
        return metadata.version("quadcosim")
    except metadata.PackageNotFoundError:
        return "0+unknown"


#: What a process has read and hashed, by the sources' (path, size, mtime_ns): each file is read
#: once and each FMU's sources are hashed once, until a file changes.
_CONTENTS: dict[tuple[str, int, int], bytes] = {}
_HASHES: dict[tuple, str] = {}
#: The GUID of each built FMU read, by its (path, size, mtime_ns).
_GUIDS: dict[tuple[str, int, int], str] = {}


def _stamp(path: Path) -> tuple[str, int, int]:
    """(path, size, mtime_ns): what says that a file has not changed."""
    stat = path.stat()
    return str(path), stat.st_size, stat.st_mtime_ns


def source_hash(fmu: Fmu) -> str:
    """SHA-256 of the FMU's name, the versions, and its sources (paths and contents)."""
    return _sources_state(fmu)[0]


def _sources_state(fmu: Fmu) -> tuple[str, int]:
    """(source_hash, the newest source's mtime_ns), reading only the files not read before."""
    versions = f"{fmu.name}\0quadcosim {version()}\0pythonfmu {pythonfmu.__version__}\0"
    if fmu.fmi == 3:
        import pythonfmu3  # only here and for building: 4 ms of every run otherwise

        supported.require("pythonfmu3")
        versions += f"pythonfmu3 {pythonfmu3.__version__}\0"
        platforms = sorted(set(compilers()) & {"linux64"})
    else:
        platforms = sorted(compilers())
    versions += f"shim {' '.join(platforms)}\0{python_record() if 'linux64' in platforms else ''}\0"
    paths = sources(fmu)
    stamps = tuple(_stamp(path) for path in paths)
    key = (versions, stamps)
    if key not in _HASHES:
        digest = hashlib.sha256(versions.encode())
        for path, stamp in zip(paths, stamps):
            if stamp not in _CONTENTS:
                _CONTENTS[stamp] = path.read_bytes()
            digest.update(_relative(path).encode() + b"\0" + _CONTENTS[stamp] + b"\0")
        _HASHES[key] = digest.hexdigest()
    return _HASHES[key], max(stamp[2] for stamp in stamps)


def _relative(path: Path) -> str:
    """A source's name inside the package: the same in a checkout and in an installation."""
    base = COMPONENTS_DIR if path.is_relative_to(COMPONENTS_DIR) else FMUS_DIR
    return f"{base.name}/{path.relative_to(base).as_posix()}"


def _stage(fmu: Fmu, stage: Path, full_hash: str, derivatives: bool) -> tuple[Path, Path]:
    """Write the script and the package an FMU carries into `stage`: (script, package)."""
    h = full_hash[:12]
    package = stage / f"_quadcosim_{fmu.stem}_{h}"
    no_cache = shutil.ignore_patterns("__pycache__")
    shutil.copytree(COMPONENTS_DIR, package / "components", ignore=no_cache)
    (package / "fmus").mkdir()
    (package / "fmus" / "__init__.py").write_text("")
    for name in fmu.shipped:
        shutil.copytree(FMUS_DIR / name, package / "fmus" / name, ignore=no_cache)
    (package / "__init__.py").write_text(
        f'"""Sources of {fmu.name}.fmu (written by quadcosim/fmus/build.py)."""\n\n'
        f'SOURCE_HASH = "{full_hash}"\nVERSION = "{version()}"\nDERIVATIVES = {derivatives}\n'
    )
    text = fmu.script.read_text()
    rewritten = _IMPORT.sub(lambda m: f"from {package.name}.{m.group(1)}", text)
    if _LEFT_OVER.search(rewritten):
        raise RuntimeError(
            f"{fmu.script}: import quadcosim.components, quadcosim.fmus.interface, quadcosim.fmus.runtime "
            "and quadcosim.fmus.slaves only, as 'from X import Y'"
        )
    script = stage / f"quadcosim_{fmu.stem}_fmu_{h}.py"
    script.write_text(rewritten)
    return script, package


def _forget(stage: Path, loaded_before: set[str]) -> None:
    """Drop the modules the build imported from `stage`, so that loading the FMU imports its own
    copy (modules an FMU of the same version had loaded before stay: FMU instances use them)."""
    for module in set(sys.modules) - loaded_before:
        if Path(getattr(sys.modules[module], "__file__", None) or "/").is_relative_to(stage):
            del sys.modules[module]
    sys.path[:] = [entry for entry in sys.path if Path(entry) != stage]


def build_one(fmu: Fmu, out_dir: Path) -> Path:
    """Write out_dir/<name>.fmu (atomically: a concurrent reader sees the old or the new file)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{fmu.name}.fmu"
    with (
        tempfile.TemporaryDirectory(prefix="quadcosim-stage-") as stage_dir,
        tempfile.TemporaryDirectory(prefix=".building-", dir=out_dir) as work_dir,
    ):
        stage, platforms = Path(stage_dir), compilers() if fmu.fmi == 2 else ()
        script, package = _stage(fmu, stage, source_hash(fmu), derivatives=bool(platforms))
        loaded_before = set(sys.modules)
        try:
            files = _project_files(fmu, package)
            built = Path(_builder(fmu).build_FMU(script, dest=work_dir, project_files=files))
        finally:
            _forget(stage, loaded_before)
        if platforms:
            shim.install(built, fmu.name, platforms)
        elif fmu.fmi == 3 and "linux64" in compilers():
            shim.install3(built, fmu.name, compilers()["linux64"])
        from .documentation import index_html

        with zipfile.ZipFile(built, "a") as archive:
            archive.writestr("documentation/index.html", index_html(read_model_description(built)))
        os.replace(built, target)
    return target


def _builder(fmu: Fmu):
    """pythonfmu's FmuBuilder, or pythonfmu3's for an FMI 3.0 FMU."""
    if fmu.fmi == 3:
        import pythonfmu3

        return pythonfmu3.FmuBuilder
    return pythonfmu.FmuBuilder


def _project_files(fmu: Fmu, package: Path) -> list[Path]:
    """What resources/ gets besides the script: the package, and for FMI 3.0 pythonfmu's Python
    sources (as pythonfmu's own builder ships them in an FMI 2.0 FMU: its top-level *.py)."""
    if fmu.fmi == 2:
        return [package]
    sources = package.parent / "pythonfmu"
    sources.mkdir()
    for path in PYTHONFMU_DIR.glob("*.py"):
        shutil.copy2(path, sources)
    return [package, sources]


def is_stale(fmu: Fmu, out_dir: Path) -> bool:
    """True when out_dir/<name>.fmu is missing, older than a source, or of other sources (GUID)."""
    return _stale(fmu, Path(out_dir) / f"{fmu.name}.fmu", *_sources_state(fmu))


def _stale(fmu: Fmu, target: Path, full_hash: str, newest_ns: int) -> bool:
    if not target.is_file():
        return True
    stamp = _stamp(target)
    if stamp[2] < newest_ns:
        return True
    if stamp not in _GUIDS:
        try:
            _GUIDS[stamp] = _guid(target)
        except Exception:  # noqa: BLE001 - an unreadable FMU is rebuilt
            return True
    return _GUIDS[stamp] != fmu_guid(fmu.name, full_hash)


def _guid(fmu_file: Path) -> str | None:
    """The GUID an FMU file declares (the root attribute of its modelDescription.xml)."""
    with zipfile.ZipFile(fmu_file) as archive, archive.open("modelDescription.xml") as xml:
        for _, root in ElementTree.iterparse(xml, events=("start",)):
            return root.get("guid")
    return None


def expected_guid(fmu: Fmu) -> str:
    """The GUID an FMU built from the current sources declares."""
    return fmu_guid(fmu.name, source_hash(fmu))


def _fmus(fmi: int) -> tuple[Fmu, ...]:
    if fmi not in (2, 3):
        raise ValueError(f"FMI version {fmi!r}: 2 or 3")
    return FMUS3 if fmi == 3 else FMUS


def build(out_dir: str | Path, force: bool = False, fmi: int = 2) -> dict[str, Path]:
    """Write Propulsion.fmu, RigidBody.fmu and Controller.fmu into out_dir: {name: path}; `fmi`: 2
    or 3, the FMI version.

    Without `force`, an FMU that is up to date with its sources is left as it is.
    """
    out_dir = Path(out_dir)
    return {
        fmu.name: build_one(fmu, out_dir) if force or is_stale(fmu, out_dir) else out_dir / f"{fmu.name}.fmu"
        for fmu in _fmus(fmi)
    }


def ensure_built(out_dir: str | Path | None = None, fmi: int = 2) -> dict[str, Path]:
    """The FMUs of FMI version `fmi`, built first where missing or out of date: {name: path}.

    Default: each in its version's folder of the cache, so that installations of other versions
    sharing the cache keep theirs.
    """
    if out_dir is not None:
        return build(out_dir, force=False, fmi=fmi)
    paths = {}
    for fmu in _fmus(fmi):
        full_hash, newest_ns = _sources_state(fmu)
        folder = build_dir() / f"{fmu.name}{'-fmi3' if fmu.fmi == 3 else ''}-{full_hash[:12]}"
        target = folder / f"{fmu.name}.fmu"
        paths[fmu.name] = build_one(fmu, folder) if _stale(fmu, target, full_hash, newest_ns) else target
    return paths
