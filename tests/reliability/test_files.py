"""Fault table, rows "bad files" and "archives that try to escape" (docs/reliability.md).

Each bad file goes through the command line as a user would give it (`quadcosim run ...` with
--replace, --system or a scenario file) and must end with exit status 2 and one line on stderr
that names the file and what is wrong: never a traceback, never a run. An archive that tries
to write outside its folder is refused before anything is extracted.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import pytest

from quadcosim.cli import main
from quadcosim.fmus.build import ensure_built
from quadcosim.orchestrator.errors import UserError
from quadcosim.orchestrator.fmi.fmu import safe_extract
from quadcosim.orchestrator.systems.ssp import write_ssp
from quadcosim.orchestrator.systems.system import check_system
from quadcosim.quadrotor.system import default_system
from tests.support import faults
from tests.support.cache import fresh_cache


@pytest.fixture(scope="module")
def fmus():
    return ensure_built()


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch) -> Path:
    """A fresh extraction cache for every test, inside its folder; its FMU builds are the session's."""
    cache = fresh_cache(tmp_path)
    monkeypatch.setenv("QUADCOSIM_CACHE", str(cache))
    return cache


@pytest.fixture(scope="module")
def ssp(tmp_path_factory) -> Path:
    """The default system as an SSP archive."""
    return write_ssp(check_system(default_system()), tmp_path_factory.mktemp("ssp") / "quadrotor.ssp")


def user_error(argv: list[str], capsys, tmp_path: Path) -> str:
    """Run the CLI; it must exit 2 with exactly one error line and no traceback: that line."""
    status = main([*argv, "--out", str(tmp_path / "out"), "--no-plot"])
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("quadcosim: error:")]
    assert status == 2 and len(errors) == 1 and "Traceback" not in err, err
    assert not list((tmp_path / "out").glob("*")), "a run started"  # the folder may exist, empty
    return errors[0]


# ------------------------------------------------------------------------------ bad FMUs
BAD_FMUS = {  # name: (make it from a good FMU into a path, what the line says)
    "missing file": (lambda good, path: path, "no such FMU file"),
    "not a zip": (lambda good, path: faults.not_a_zip(path), "not a zip archive"),
    "truncated zip": (faults.truncated, "not a zip archive"),
    "corrupt member": (faults.corrupt_member, "cannot read modelDescription.xml"),
    "no modelDescription": (faults.without_model_description, "cannot read modelDescription.xml"),
    "FMI 1.0": (
        lambda good, path: faults.model_description_only(path, faults.FMI1),
        "FMI 1.0 is not supported",
    ),
    "FMI 3.0 without a binary": (  # FMI 3.0 itself is supported (issue 14)
        lambda good, path: faults.model_description_only(path, faults.FMI3),
        "no binary for this platform (binaries/x86_64-linux/New.so)",
    ),
    "model exchange only": (
        lambda good, path: faults.model_description_only(path, faults.MODEL_EXCHANGE_ONLY),
        "model exchange only",
    ),
    "undefined unit": (faults.undefined_unit, 'invalid modelDescription.xml: The unit "furlong" of variable'),
}


@pytest.mark.parametrize("case", BAD_FMUS)
def test_a_bad_fmu_is_one_line_naming_the_file(fmus, case, capsys, tmp_path):
    make, says = BAD_FMUS[case]
    bad = make(fmus["RigidBody"], tmp_path / "Bad.fmu")
    line = user_error(["run", "hover", "--replace", f"body={bad}"], capsys, tmp_path)
    assert "Bad.fmu" in line and says in line, line
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "Bad.fmu" in err[0] and says in err[0], err


# ------------------------------------------------------------------------------ bad SSD
def test_a_malformed_ssd_is_one_line_with_its_line_number(ssp, capsys, tmp_path):
    with zipfile.ZipFile(ssp) as zf:
        lines = zf.read("SystemStructure.ssd").decode().splitlines()
    lines.insert(6, '    <ssd:Component name="broken" source=>')  # line 7
    bad = faults.ssp_with_ssd(ssp, tmp_path / "bad.ssp", "\n".join(lines))
    line = user_error(["run", "hover", "--system", str(bad)], capsys, tmp_path)
    assert "bad.ssp" in line and "SystemStructure.ssd" in line and "line 7" in line, line


# ------------------------------------------------------------------------- bad scenarios
HOVER = """description = "hover"
stop_time = 0.01
step = 0.001
trim = "hover"
"""


def scenario(tmp_path: Path, text: str) -> str:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return str(path)


def test_a_malformed_scenario_is_one_line_with_its_line_number(capsys, tmp_path):
    text = HOVER + '[parameters]\n"body.z0" = = 1.0\n'  # line 6
    line = user_error(["run", scenario(tmp_path, text)], capsys, tmp_path)
    assert "bad.toml" in line and "line 6" in line, line


@pytest.mark.parametrize(
    ("table", "says"),
    [
        ('[parameters]\n"controller.Kp9" = 1.0\n', "has no variable 'Kp9'"),
        ('[parameters]\n"rotor.w1_0" = 1.0\n', "no instance 'rotor'"),
        ('[[events]]\ntime = 0.005\nset = { "body.spin" = 1.0 }\n', "has no variable 'spin'"),
        ('[[checks]]\nkind = "final"\nvariable = "body.height"\ntarget = 0\ntolerance = 1\n', "body.height"),
    ],
    ids=["parameter", "instance", "event", "check"],
)
def test_a_scenario_naming_an_unknown_variable_is_one_line_naming_it(table, says, capsys, tmp_path):
    line = user_error(["run", scenario(tmp_path, HOVER + table)], capsys, tmp_path)
    assert "bad.toml" in line and says in line, line


@pytest.mark.parametrize(
    ("table", "says"),
    [
        ('[parameters]\n"controller.phase_cmd" = 2.5\n', "controller.phase_cmd is Integer; 2.5 is not one"),
        ('[parameters]\n"body.m" = "heavy"\n', "body.m is Real; 'heavy' is not one"),
        ('[parameters]\n"body.m" = true\n', "body.m is Real; True is not one"),
        ('[parameters]\n"propulsion.switching" = 3\n', "propulsion.switching is String; 3 is not one"),
        ('[parameters]\n"body.ground" = 1.0\n', "body.ground is Boolean; 1.0 is not one"),
        ('[[events]]\ntime = 0.005\nset = { "controller.phi_ref" = "up" }\n', "controller.phi_ref is Real"),
        ("stop_time_typo = 1\n", "unknown key 'stop_time_typo'"),
    ],
    ids=["integer", "real", "bool for real", "string", "boolean", "event", "key"],
)
def test_a_scenario_value_of_the_wrong_type_is_one_line_naming_it(table, says, capsys, tmp_path):
    line = user_error(["run", scenario(tmp_path, HOVER + table)], capsys, tmp_path)
    assert "bad.toml" in line and says in line, line


# ---------------------------------------------------------------------- escaping archives
def files_under(folder: Path) -> set[Path]:
    """Every file and symbolic link under `folder` (directories left out)."""
    found = set()
    for root, dirs, files in os.walk(folder):
        for name in files + [d for d in dirs if Path(root, d).is_symlink()]:
            found.add(Path(root, name))
    return found


def assert_nothing_written(tmp_path: Path, cache: Path, before: set[Path]) -> None:
    assert files_under(tmp_path) == before, files_under(tmp_path) - before
    assert not list(cache.glob("*/.unpack-*")), "a staging folder was left behind"


@pytest.mark.parametrize("escape", faults.ESCAPES)
def test_an_fmu_that_tries_to_escape_is_refused_before_extraction(fmus, escape, cache, capsys, tmp_path):
    outside = tmp_path / "outside"
    evil = faults.with_member(fmus["Controller"], tmp_path / "Evil.fmu", escape, outside)
    before = files_under(tmp_path)
    line = user_error(["run", "hover", "--replace", f"controller={evil}"], capsys, tmp_path)
    assert "Evil.fmu" in line and "refusing to extract" in line, line
    assert_nothing_written(tmp_path, cache, before)
    with pytest.raises(UserError, match="refusing to extract"):  # and when extracted directly
        safe_extract(evil, tmp_path / "target")
    assert not (tmp_path / "target").exists()
    assert_nothing_written(tmp_path, cache, before)


@pytest.mark.parametrize("escape", faults.ESCAPES)
def test_an_ssp_that_tries_to_escape_is_refused_before_extraction(ssp, escape, cache, capsys, tmp_path):
    evil = faults.with_member(ssp, tmp_path / "evil.ssp", escape, tmp_path / "outside")
    before = files_under(tmp_path)
    line = user_error(["run", "hover", "--system", str(evil)], capsys, tmp_path)
    assert "evil.ssp" in line and "refusing to extract" in line, line
    assert_nothing_written(tmp_path, cache, before)


@pytest.mark.parametrize(
    ("source", "says"),
    [
        ("../resources/Controller.fmu", "leaves the archive's folder"),
        ("/etc/passwd", "leaves the archive's folder"),
        ("file:///etc/passwd", "is not a relative URI inside the archive"),
    ],
)
def test_an_ssd_source_outside_the_archive_is_refused(ssp, source, says, capsys, tmp_path):
    with zipfile.ZipFile(ssp) as zf:
        text = zf.read("SystemStructure.ssd").decode()
    bad = faults.ssp_with_ssd(ssp, tmp_path / "bad.ssp", text.replace("resources/Controller.fmu", source))
    line = user_error(["run", "hover", "--system", str(bad)], capsys, tmp_path)
    assert "component controller" in line and says in line, line
