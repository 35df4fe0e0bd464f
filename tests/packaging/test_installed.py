"""The wheel, installed non-editable into a fresh venv: one namespace, every file shipped, and a run
that builds its FMUs in the cache, writes nothing into the installation and ignores the user's own
`quadcosim/components/` or `quadcosim/orchestrator/` packages."""

import json
import re
import zipfile
from pathlib import Path, PurePosixPath

import pytest

from tests.packaging.install import (
    DEPENDENCIES_PTH,
    GENERIC_NAMES,
    build_wheel,
    changes,
    copy_sources,
    install,
    read_only,
    run,
    snapshot,
    source_files,
    user_env,
    wheel_name,
)

pytestmark = pytest.mark.slow  # builds a wheel and a venv

FMUS = ("Propulsion", "RigidBody", "Controller")
#: Package data (not Python) each installation needs, as checkout globs.
PACKAGE_DATA = (
    "quadcosim/components/data/parameters.toml",
    "quadcosim/quadrotor/scenarios/*.toml",
    "quadcosim/fmus/native/*.c",
    "quadcosim/fmus/native/*.h",
    "quadcosim/interop/c_host/*.c",
    "quadcosim/verification/templates/*.j2",
)
HOVER = ["run", "hover", "--stop", "0.2"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """(the wheel, its installation in a fresh venv), made once for the module."""
    folder = tmp_path_factory.mktemp("packaging")
    wheel = build_wheel(copy_sources(folder / "src"), folder / "dist")
    return wheel, install(wheel, folder / "venv")


@pytest.fixture(scope="module")
def wheel(built):
    return built[0]


@pytest.fixture(scope="module")
def installed(built):
    return built[1]


def _names(wheel: Path) -> list[str]:
    with zipfile.ZipFile(wheel) as archive:
        return archive.namelist()


def test_the_wheel_holds_the_quadcosim_namespace_only(wheel):
    dist_info = re.compile(r"quadcosim-[^/]+\.dist-info/")
    strays = [
        name for name in _names(wheel) if not name.startswith("quadcosim/") and not dist_info.match(name)
    ]
    assert not strays, f"the wheel installs files outside quadcosim/: {strays[:10]}"
    with zipfile.ZipFile(wheel) as archive:
        for name in (n for n in archive.namelist() if n.endswith(".dist-info/top_level.txt")):
            assert archive.read(name).decode().split() == ["quadcosim"], f"{name}: {archive.read(name)!r}"


def test_the_wheel_ships_every_file_of_the_packages(wheel):
    """Each file of the checkout under quadcosim/ (Python or not) is in the wheel."""
    expected = {shipped: name for name in source_files() if (shipped := wheel_name(name))}
    shipped_names = set(_names(wheel))
    missing = sorted(name for shipped, name in expected.items() if shipped not in shipped_names)
    assert not missing, (
        f"files of the packages the wheel does not ship (pyproject's packages, package-data): {missing}"
    )


@pytest.mark.parametrize("pattern", PACKAGE_DATA)
def test_the_wheel_ships_the_package_data(wheel, pattern):
    sources = [name for name in source_files() if PurePosixPath(name).match(pattern)]
    assert sources, f"no file of the checkout matches {pattern}"
    shipped = set(_names(wheel))
    missing = [name for name in sources if wheel_name(name) not in shipped]
    assert not missing, f"package data not in the wheel: {missing}"


def test_site_packages_holds_quadcosim_only_and_imports_it_from_there(installed, tmp_path):
    """Nothing under a generic top-level name; quadcosim from this venv, not from our editable install
    (whose finder the `.pth` to this environment's site-packages must not bring along)."""
    entries = {path.name for path in installed.site_packages.iterdir()} - {DEPENDENCIES_PTH, "__pycache__"}
    strays = sorted(
        name for name in entries if name != "quadcosim" and not re.fullmatch(r"quadcosim-.+\.dist-info", name)
    )
    assert not strays, f"the installation put more than quadcosim into site-packages: {strays}"
    probe = """if True:
        import importlib.machinery, importlib.metadata, json, sys
        import quadcosim.components, quadcosim.fmus.build, quadcosim.orchestrator, quadcosim.quadrotor
        site = sys.argv[1]
        print(json.dumps({
            "files": [m.__file__ for m in (quadcosim, quadcosim.components, quadcosim.fmus.build,
                                           quadcosim.orchestrator, quadcosim.quadrotor)],
            "finders": [type(f).__module__ + "." + type(f).__qualname__ for f in sys.meta_path],
            "editable": [name for name in sys.modules if "editable" in name],
            "dist": str(importlib.metadata.distribution("quadcosim").locate_file("")),
            "generic": [n for n in sys.argv[2:] if importlib.machinery.PathFinder.find_spec(n, [site])],
        }))
    """
    done = run(
        [installed.python, "-c", probe, installed.site_packages, *GENERIC_NAMES], cwd=tmp_path, env=user_env()
    )
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout)
    outside = [file for file in seen["files"] if not Path(file).is_relative_to(installed.site_packages)]
    assert not outside, f"quadcosim imported from outside the fresh venv: {outside}"
    assert not seen["editable"] and not any("editable" in f.lower() for f in seen["finders"]), seen
    assert Path(seen["dist"]) == installed.site_packages, f"quadcosim's metadata found in {seen['dist']}"
    assert not seen["generic"], f"generic top-level names installed in site-packages: {seen['generic']}"


def test_a_run_builds_in_the_cache_and_writes_nothing_into_the_installation(installed, tmp_path):
    """site-packages is read-only, which root ignores: the check is that nothing in the venv changed."""
    cache, out = tmp_path / "cache", tmp_path / "out"
    env = user_env(QUADCOSIM_CACHE=str(cache), TMPDIR=str(tmp_path))
    with read_only(installed.site_packages):
        before = snapshot(installed.root)
        done = run([installed.command, *HOVER, "--out", out], cwd=tmp_path, env=env)
        after = snapshot(installed.root)
    assert done.returncode == 0, f"quadcosim run hover failed:\n{done.stdout}\n{done.stderr}"
    # 0.2 s: the checks are not judged, none fails
    assert done.stdout.startswith("hover: ") and "FAIL" not in done.stdout, done.stdout
    assert not changes(before, after), f"the run changed the installation: {changes(before, after)[:10]}"
    built = sorted(path.relative_to(cache).as_posix() for path in cache.glob("build/*/*.fmu"))
    assert [re.sub(r"-[0-9a-f]{12}/", "-H/", name) for name in built] == sorted(
        f"build/{name}-H/{name}.fmu" for name in FMUS
    ), f"FMUs built in the cache: {built}"
    assert len(list(cache.glob("fmus/*/modelDescription.xml"))) == len(FMUS)
    assert sorted(path.name for path in out.iterdir()) == ["hover.csv", "hover.json", "hover.png"]


def test_a_run_ignores_the_users_own_components_and_orchestrator(installed, tmp_path):
    """From a project folder with packages of our old top-level names, first on PYTHONPATH too."""
    project = tmp_path / "project"
    for name in GENERIC_NAMES:
        (project / name).mkdir(parents=True)
        (project / name / "__init__.py").write_text(
            f"import os, sys\nsys.stderr.write('the user\\'s own {name}/ was imported\\n')\nos._exit(97)\n"
        )
    env = user_env(QUADCOSIM_CACHE=str(tmp_path / "cache"), PYTHONPATH=str(project))
    armed = run([installed.python, "-c", "import orchestrator"], cwd=project, env=env)
    assert armed.returncode == 97, "the decoy packages do not shadow generic names: the test proves nothing"
    done = run([installed.command, *HOVER, "--no-plot", "--out", tmp_path / "out"], cwd=project, env=env)
    assert done.returncode == 0, (
        f"quadcosim run hover failed in the project folder:\n{done.stdout}\n{done.stderr}"
    )
    # 0.2 s: the checks are not judged, none fails
    assert done.stdout.startswith("hover: ") and "FAIL" not in done.stdout, done.stdout
    assert (tmp_path / "out" / "hover.json").is_file()
