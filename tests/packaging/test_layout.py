"""pyproject's package list against the folders, and the editable install: one namespace, nothing missing."""

import json
import subprocess
import sys
from pathlib import PurePosixPath

from tests.packaging.install import (
    GENERIC_NAMES,
    NOT_INSTALLED,
    REPO,
    pyproject,
    source_files,
)


def test_every_folder_of_python_under_the_package_is_a_package():
    """pyproject finds the packages under quadcosim/ (tool.setuptools.packages.find): a folder of Python
    modules without an __init__.py would be a namespace package, with no docstring saying its job."""
    files = [PurePosixPath(name) for name in source_files()]
    inits = {name.parent for name in files if name.name == "__init__.py"}
    folders = {name.parent for name in files if name.suffix == ".py" and name.parts[0] == "quadcosim"}
    assert sorted(map(str, folders - inits)) == []
    assert pyproject()["tool"]["setuptools"]["packages"]["find"]["include"] == ["quadcosim*"]


def test_the_checkout_has_one_top_level_package():
    inits = [PurePosixPath(name) for name in source_files() if PurePosixPath(name).name == "__init__.py"]
    tops = {name.parts[0] for name in inits}
    assert sorted(tops - set(NOT_INSTALLED)) == ["quadcosim"]
    assert (REPO / "quadcosim" / "__init__.py").is_file()


def test_the_editable_install_maps_no_generic_top_level_name(tmp_path):
    """Away from the checkout (-I: no cwd, no PYTHONPATH), only quadcosim imports from it."""
    probe = """if True:
        import importlib.util, json, sys
        specs = {name: importlib.util.find_spec(name) for name in sys.argv[1:]}
        where = {n: s and (s.origin or str(list(s.submodule_search_locations))) for n, s in specs.items()}
        print(json.dumps(where))
    """
    command = [sys.executable, "-I", "-c", probe, "quadcosim", *GENERIC_NAMES]
    out = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, check=True).stdout
    origins = json.loads(out)
    assert origins.pop("quadcosim"), "quadcosim is not installed in this environment"
    ours = {name: origin for name, origin in origins.items() if origin and str(REPO) in origin}
    assert not ours, f"generic top-level names importable from the checkout: {ours}"
