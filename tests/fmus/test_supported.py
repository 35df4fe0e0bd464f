"""The releases of pythonfmu and pythonfmu3 our FMUs are built with: another is refused, in one
line naming it and the range, when the build code is imported; pyproject.toml says the same."""

from __future__ import annotations

import subprocess
import sys

import pytest

from quadcosim.fmus import supported
from tests.packaging.install import pyproject


@pytest.mark.parametrize(
    "package, version",
    [("pythonfmu", "0.7.1"), ("pythonfmu", "0.6.9"), ("pythonfmu", "0.7.1rc1"), ("pythonfmu", "1.0"),
     ("pythonfmu3", "0.3.3"), ("pythonfmu3", "0.4.0")],
)  # fmt: skip
def test_a_release_outside_the_range_is_refused_in_one_line(monkeypatch, package, version):
    monkeypatch.setattr(supported, "installed", lambda name: version)
    with pytest.raises(supported.UnsupportedRelease) as refused:
        supported.require(package)
    low, high = supported.SUPPORTED[package]
    message = str(refused.value)
    assert "\n" not in message and f"{package} {version} is installed" in message
    assert f"{package}>={low},<{high}" in message


@pytest.mark.parametrize("package, version", [("pythonfmu", "0.7.0"), ("pythonfmu", "0.7.0.post1"),
                                              ("pythonfmu3", "0.3.4")])  # fmt: skip
def test_the_tested_releases_pass(monkeypatch, package, version):
    monkeypatch.setattr(supported, "installed", lambda name: version)
    supported.require(package)


def test_the_installed_releases_are_the_supported_ones():
    for package in supported.SUPPORTED:
        supported.require(package)


def test_importing_the_build_code_refuses_another_pythonfmu():
    """In a process of its own, with pythonfmu's version changed before quadcosim imports it; the
    command line says it in one line, with the exit status of a user mistake."""
    code = (
        "import pythonfmu; pythonfmu.__version__ = '0.8.0'\n"
        "from quadcosim.cli import main\n"
        "raise SystemExit(main(['build']))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [
        "quadcosim: error: pythonfmu 0.8.0 is installed; quadcosim's FMUs are built on its internals and "
        "need pythonfmu>=0.7.0,<0.7.1: pip install 'pythonfmu>=0.7.0,<0.7.1'"
    ]


def test_pyproject_bounds_are_the_supported_ranges():
    dependencies = pyproject()["project"]["dependencies"]
    for package in supported.SUPPORTED:
        assert supported.requirement(package) in dependencies
