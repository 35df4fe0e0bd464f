"""SSP 1.0 archives with FMI 3.0 components: written valid against the SSP 1.0 schemas, read back by
us and by fmpy, and run to the same results as the system they came from."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd
from lxml import etree

import quadcosim
from quadcosim.fmus.build import ensure_built
from quadcosim.orchestrator.fmi.fmu import read_fmu
from quadcosim.orchestrator.systems.ssp import SSC, SSV, Experiment, read_ssp, write_ssp
from quadcosim.orchestrator.systems.system import Connection, Endpoint, System, check_system, check_values
from quadcosim.quadrotor.system import default_system
from tests.orchestrator.test_ssp import _schema
from tests.support import c_fmus, c_fmus3

START = {"u64_in": 2**64 - 1, "i64_in": -(2**62), "u32_in": 4_000_000_000, "i8_in": -7,
         "x_in": bytes([0, 255]), "f32_in": 0.75, "s_in": "three", "b_in": False}  # fmt: skip


@pytest.fixture(scope="module")
def types_system():
    types3, types2 = c_fmus3.build_types3(), c_fmus.build_types()
    links = [("a.f64_out", "b.f64_in"), ("a.x_out", "b.x_in"), ("a.u64_out", "b.u64_in"),
             ("b.f64_out", "two.r_in"), ("two.steps", "b.i32_in")]  # fmt: skip
    return System(
        "types",
        {"a": types3, "b": types3, "two": types2},
        [Connection(Endpoint.parse(s), Endpoint.parse(t)) for s, t in links],
        {"a": dict(START), "two": {"r_gain": 2.0}},
    )


def _written(path) -> tuple[etree._Element, list[etree._Element]]:
    with zipfile.ZipFile(path) as zf:
        ssd = etree.fromstring(zf.read("SystemStructure.ssd"))
        files = [etree.fromstring(zf.read(n)) for n in zf.namelist() if n.endswith(".ssv")]
    return ssd, files


@pytest.mark.parametrize("ssv_files", [False, True])
def test_an_archive_of_fmi3_components_is_valid_and_reads_back(types_system, tmp_path, ssv_files):
    path = write_ssp(check_system(types_system), tmp_path / "t.ssp", ssv_files, Experiment(0.3, 0.1))
    ssd, files = _written(path)
    _schema("SystemStructureDescription.xsd").assertValid(ssd)
    sets = ssd.findall(f".//{{{SSV}}}ParameterSet") + files
    for pset in sets:
        _schema("SystemStructureParameterValues.xsd").assertValid(pset)
    written = {p.get("name"): p[0] for s in sets for p in s.iter(f"{{{SSV}}}Parameter")}
    assert (written["u64_in"].tag, written["u64_in"].get("value")) == (f"{{{SSV}}}String", str(2**64 - 1))
    assert (written["i8_in"].tag, written["x_in"].tag) == (f"{{{SSV}}}Integer", f"{{{SSV}}}Binary")
    assert written["x_in"].get("value") == "00ff" and written["f32_in"].tag == f"{{{SSV}}}Real"
    a = next(c for c in ssd.iter("{*}Component") if c.get("name") == "a")
    kinds = {c.get("name"): c[0].tag.rsplit("}", 1)[1] for c in a.iter("{*}Connector")}
    assert (kinds["f32_out"], kinds["u8_in"], kinds["x_out"], kinds["e_in"]) == (
        "Real",
        "Integer",
        "Binary",
        "Integer",
    )
    assert "a_out" not in kinds and "m_out" not in kinds  # SSP 1.0 has no arrays
    assert a.find(".//{*}Connector[@name='f64_in']/{*}Real").get("unit") == "s"
    assert ssd.find(f".//{{{SSC}}}Unit[@name='s']") is not None
    back = read_ssp(path)
    infos = check_system(back).infos
    typed = check_values({f"a.{k}": v for k, v in back.parameters["a"].items()}, infos, "archive")
    assert {end.variable: value for end, value in typed.items()} == START  # a wide integer's text: its number
    assert back.parameters["two"] == {"r_gain": 2.0}
    assert [str(c) for c in back.connections] == [str(c) for c in types_system.connections]
    assert read_fmu(back.instances["a"]).fmi_version == "3.0"
    assert [c.name for c in read_ssd(str(path), validate=True).system.elements] == ["a", "b", "two"]


def test_an_archive_of_fmi3_components_runs_as_its_system(types_system, tmp_path):
    path = write_ssp(check_system(types_system), tmp_path / "t.ssp", experiment=Experiment(0.3, 0.1))
    (tmp_path / "run.toml").write_text('description = "x"\nstop_time = 0.3\nstep = 0.1\n')
    archive = quadcosim.run(tmp_path / "run.toml", system=path)
    starts = "".join(
        f"{k} = {v.hex()!r}\n" if isinstance(v, bytes) else f"{k} = {v!r}\n" for k, v in START.items()
    )
    links = ", ".join(f'["{c.source}", "{c.target}"]' for c in types_system.connections)
    (tmp_path / "t.toml").write_text(
        f"connections = [{links}]\n"
        + "".join(f'[instances.{name}]\nfmu = "{fmu}"\n' for name, fmu in types_system.instances.items())
        + "[instances.a.start]\n" + starts.replace("False", "false").replace("'", '"')
        + "[instances.two.start]\nr_gain = 2.0\n"
    )  # fmt: skip
    direct = quadcosim.run(tmp_path / "run.toml", system=tmp_path / "t.toml")
    assert archive.complete and list(archive.columns) == list(direct.columns)
    for column in direct.columns:
        assert np.array_equal(archive[column], direct[column]), column
    assert int(archive["b.u64_out"][2]) == (2**64 - 1) ^ 2 ^ 2 and list(archive["b.x_out"])[0] == "00ff0000"


@pytest.mark.slow
def test_the_quadrotor_of_fmi3_blocks_as_an_archive_equals_the_fmi2_run(tmp_path):
    fmus3 = ensure_built(fmi=3)
    system = default_system({"Controller": fmus3["Controller"], "Propulsion": fmus3["Propulsion"],
                             "RigidBody": fmus3["RigidBody"]})  # fmt: skip
    path = write_ssp(check_system(system), tmp_path / "q3.ssp")
    _schema("SystemStructureDescription.xsd").assertValid(_written(path)[0])
    three = quadcosim.run("hover-recovery", stop=0.5, system=path)
    two = quadcosim.run("hover-recovery", stop=0.5)
    assert three.complete and all(np.array_equal(three[c], two[c]) for c in two.columns)
    assert all(info.fmi_version == "3.0" for info in map(read_fmu, read_ssp(path).instances.values()))
