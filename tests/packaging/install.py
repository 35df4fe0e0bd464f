"""The project as a user gets it: a wheel built from the checkout, installed into a fresh venv.

No network: the wheel is built with this environment's build backend (no isolation) and the venv
sees this environment's dependencies through a `.pth` file naming its site-packages folders
(plain paths: the `.pth` files in those folders, our editable install's finder among them, are
not run).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import os
import shutil
import site
import stat
import subprocess
import sys
import sysconfig
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from packaging.requirements import Requirement

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[2]
#: Top-level names our packages had, or could be mistaken for; none may be installed.
GENERIC_NAMES = ("components", "fmus", "orchestrator", "quadrotor", "verification", "sweep", "interop", "cli")
#: Top-level folders of the checkout that are not installed.
NOT_INSTALLED = ("tests", "benchmarks")
#: The `.pth` file that shows the fresh venv this environment's packages.
DEPENDENCIES_PTH = "_quadcosim_test_dependencies.pth"
TIMEOUT = 300  # s, for any one command


def pyproject() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())


def source_files(root: Path = REPO) -> list[str]:
    """The checkout's files (relative, POSIX): tracked and new ones, not those git ignores."""
    listed = subprocess.run(
        ["git", "-C", str(root), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return sorted(name for name in set(listed.split("\0")) if name and (root / name).is_file())


def wheel_name(relative: str) -> str | None:
    """Where a checkout file lands in the wheel (the package is the checkout's quadcosim/), or None."""
    return relative if relative.startswith("quadcosim/") else None


def copy_sources(dest: Path) -> Path:
    """A copy of the checkout's files: the build writes build/ and *.egg-info next to its sources."""
    for name in source_files():
        (dest / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / name, dest / name)
    return dest


def _run(command: list[str], what: str, **kwargs) -> subprocess.CompletedProcess:
    """Run a command that must succeed; its output's end in the failure message."""
    done = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT, **kwargs)
    if done.returncode != 0:
        tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-20:])
        raise AssertionError(f"{what} failed (exit {done.returncode}): {' '.join(command)}\n{tail}")
    return done


def missing_build_requirements(source: Path) -> list[str]:
    """What pip would install to build the wheel (pyproject's and the backend's) that is not installed."""
    system = tomllib.loads((source / "pyproject.toml").read_text())["build-system"]
    ask = """if True:
        import importlib, json, sys
        print(json.dumps(importlib.import_module(sys.argv[1]).get_requires_for_build_wheel()))
    """
    asked = _run([sys.executable, "-c", ask, system["build-backend"]], "the build backend", cwd=source)
    missing = []
    for text in [*system["requires"], *json.loads(asked.stdout.strip().splitlines()[-1])]:
        requirement = Requirement(text)
        if requirement.marker is not None and not requirement.marker.evaluate():
            continue
        try:
            installed = importlib.metadata.version(requirement.name)
        except importlib.metadata.PackageNotFoundError:
            missing.append(text)
            continue
        if not requirement.specifier.contains(installed, prereleases=True):
            missing.append(f"{text} (installed: {installed})")
    return missing


def build_wheel(source: Path, dist: Path) -> Path:
    """The wheel of `source`, built offline with this environment's backend."""
    missing = missing_build_requirements(source)
    assert not missing, f"to build the wheel offline, install {', '.join(missing)} (pip install -e '.[test]')"
    offline = ["--no-deps", "--no-build-isolation", "--no-index"]
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check"]
    _run([*pip, "wheel", "-q", *offline, "-w", str(dist), str(source)], "pip wheel")
    (wheel,) = dist.glob("quadcosim-*.whl")
    return wheel


def dependency_dirs() -> list[str]:
    """This environment's site-packages folders (and the user's, when it is in use)."""
    dirs = [*site.getsitepackages(), sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    if site.ENABLE_USER_SITE:
        dirs.append(site.getusersitepackages())
    return [d for d in dict.fromkeys(dirs) if Path(d).is_dir()]


@dataclass(frozen=True)
class Installation:
    """A venv with the wheel installed in it."""

    root: Path
    python: Path
    command: Path  # bin/quadcosim
    site_packages: Path


def install(wheel: Path, root: Path) -> Installation:
    """A fresh venv at `root` with `wheel` installed (no dependencies), then shown this environment's."""
    _run([sys.executable, "-m", "venv", "--without-pip", str(root)], "python -m venv")
    python = root / "bin" / "python"
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--python", str(python)]
    _run([*pip, "install", "-q", "--no-deps", "--no-index", "--compile", str(wheel)], "pip install")
    where = "import sysconfig; print(sysconfig.get_paths()['purelib'])"
    site_packages = Path(_run([str(python), "-c", where], "the venv's python").stdout.strip())
    (site_packages / DEPENDENCIES_PTH).write_text("".join(f"{d}\n" for d in dependency_dirs()))
    return Installation(root, python, root / "bin" / "quadcosim", site_packages)


def user_env(**variables: str) -> dict[str, str]:
    """This process's environment without what points Python elsewhere (PYTHON*, a venv), plus `variables`."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON") and k != "VIRTUAL_ENV"}
    env.pop("QUADCOSIM_CACHE", None)
    return {**env, "PYTHONNOUSERSITE": "1", **variables}


def run(command: list[str | Path], **kwargs) -> subprocess.CompletedProcess:
    """A command of the installation, its output as text (not checked)."""
    return subprocess.run(list(map(str, command)), capture_output=True, text=True, timeout=TIMEOUT, **kwargs)


def snapshot(folder: Path) -> dict[str, str]:
    """Every file and folder under `folder`: relative path -> kind, mode, size, mtime and SHA-256."""
    found = {}
    for path in sorted(folder.rglob("*")):
        info = path.lstat()
        if stat.S_ISREG(info.st_mode):
            digest = hashlib.sha256(path.read_bytes()).hexdigest()
            found[path.relative_to(folder).as_posix()] = (
                f"{info.st_mode:o} {info.st_size} {info.st_mtime_ns} {digest}"
            )
        else:
            found[path.relative_to(folder).as_posix()] = f"{info.st_mode:o}"
    return found


def changes(before: dict[str, str], after: dict[str, str]) -> list[str]:
    """`added X`, `removed X`, `changed X` between two snapshots."""
    return (
        [f"added {p}" for p in sorted(after.keys() - before.keys())]
        + [f"removed {p}" for p in sorted(before.keys() - after.keys())]
        + [f"changed {p}" for p in sorted(before.keys() & after.keys()) if before[p] != after[p]]
    )


@contextmanager
def read_only(folder: Path) -> Iterator[None]:
    """`folder` and everything in it without write permission (given back afterwards)."""
    paths = [folder, *folder.rglob("*")]
    modes = {path: path.lstat().st_mode for path in paths if not path.is_symlink()}
    for path, mode in modes.items():
        path.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    try:
        yield
    finally:
        for path, mode in modes.items():
            path.chmod(mode)
