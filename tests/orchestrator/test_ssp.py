"""SSP 1.0 archives: valid against the standard's schema, read back by us and by fmpy, safe to open."""

from __future__ import annotations

import dataclasses
import stat
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.ssp.ssd import read_ssd, read_ssv
from lxml import etree

from quadcosim.orchestrator.errors import UserError
from quadcosim.orchestrator.systems.ssp import (
    PARAMETER_SET_NAME,
    SSC,
    SSD,
    SSV,
    Experiment,
    read_experiment,
    read_ssp,
    write_ssp,
)
from quadcosim.orchestrator.systems.system import Connection, Endpoint, System, check_system
from quadcosim.quadrotor.system import default_system
from tests.support.small_fmus import build_lag

VALUES = {
    "body": {"z0": 1.0, "ground": True},
    "controller": {"phase_cmd": 3, "angle_unit": "rad", "Kp1": 0.5},
}


@pytest.fixture(scope="module")
def system():
    return default_system()


def exported(system, path, ssv_files=False, **changes):
    return write_ssp(check_system(dataclasses.replace(system, **changes)), path, ssv_files=ssv_files)


def test_export_is_valid_ssp_1_0_and_fmpy_reads_it(system, tmp_path):
    path = exported(system, tmp_path / "quadrotor.ssp", parameters=VALUES)
    ssd = read_ssd(str(path), validate=True)  # fmpy checks it against the SSP 1.0 XSD
    assert ssd.version == "1.0"
    assert [c.name for c in ssd.system.elements] == ["controller", "propulsion", "body"]
    assert len(ssd.system.connections) == 15
    body = next(c for c in ssd.system.elements if c.name == "body")
    values = {p.name: p.value for p in body.parameterBindings[0].parameterValues[0].parameters}
    assert values == {"z0": "1.0", "ground": "true"}
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        ssd_text = zf.read("SystemStructure.ssd").decode()
    assert names == {
        "SystemStructure.ssd",
        "resources/Controller.fmu",
        "resources/Propulsion.fmu",
        "resources/RigidBody.fmu",
    }
    assert f'xmlns:ssd="{SSD}"' in ssd_text and f'xmlns:ssv="{SSV}"' in ssd_text
    assert 'unit="rad/s"' in ssd_text and '<ssc:Unit name="rad/s">' in ssd_text


def test_round_trip_keeps_instances_connections_and_values(system, tmp_path):
    back = read_ssp(exported(system, tmp_path / "q.ssp", parameters=VALUES))
    assert list(back.instances) == list(system.instances)
    for name in system.instances:
        assert back.instances[name].read_bytes() == system.instances[name].read_bytes()
    assert back.connections == system.connections
    assert back.parameters == VALUES


def test_parameter_files_are_valid_ssv_and_read_back(system, tmp_path):
    path = exported(system, tmp_path / "ssv.ssp", ssv_files=True, parameters=VALUES)
    with zipfile.ZipFile(path) as zf:
        assert {"resources/body.ssv", "resources/controller.ssv"} <= set(zf.namelist())
    assert [p.name for p in read_ssv(str(path), resource="resources/body.ssv", validate=True).parameters] == [
        "z0",
        "ground",
    ]
    assert read_ssp(path).parameters == VALUES


SCHEMAS = Path(fmpy.__file__).parent / "ssp" / "schema"
PARAMETER_SET = f"{{{SSV}}}ParameterSet"


def _schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(SCHEMAS / name)))


@pytest.mark.parametrize(
    "ssv_files, values, experiment",
    [
        (False, {}, None),
        (False, VALUES, Experiment(10.0, 0.001)),
        (True, VALUES, Experiment(2.5, 0.004, start=0.5)),
    ],
    ids=["no values", "inline", "ssv files"],
)
def test_every_ssd_and_ssv_written_validates_against_the_ssp_1_0_schemas(
    system, tmp_path, ssv_files, values, experiment
):
    connections = [  # one through a linear transformation, without unit conversion
        Connection(c.source, c.target, 0.5, 0.25, True) if str(c.target) == "controller.phi" else c
        for c in system.connections
    ]
    path = write_ssp(
        check_system(dataclasses.replace(system, parameters=values, connections=connections)),
        tmp_path / "q.ssp",
        ssv_files=ssv_files,
        experiment=experiment,
    )
    ssd_schema, ssv_schema = (
        _schema("SystemStructureDescription.xsd"),
        _schema("SystemStructureParameterValues.xsd"),
    )
    with zipfile.ZipFile(path) as zf:
        ssd = etree.fromstring(zf.read("SystemStructure.ssd"))
        files = [etree.fromstring(zf.read(n)) for n in zf.namelist() if n.endswith(".ssv")]
    ssd_schema.assertValid(ssd)
    assert len(ssd.findall(f".//{{{SSC}}}LinearTransformation")) == 1
    inline = ssd.findall(f".//{PARAMETER_SET}")
    for pset in inline + files:
        ssv_schema.assertValid(pset)
    assert len(inline + files) == len(values) and len(files) == (len(values) if ssv_files else 0)


def test_every_parameter_set_has_one_name_so_that_one_choice_applies_them_all(system, tmp_path):
    """Ecos applies the sets of the name chosen at init: one set per component, all of one name."""
    values = {**VALUES, "propulsion": {"w1_0": 200.0}}
    for ssv_files in (False, True):
        path = exported(system, tmp_path / f"{ssv_files}.ssp", ssv_files=ssv_files, parameters=values)
        with zipfile.ZipFile(path) as zf:
            texts = [zf.read(n) for n in zf.namelist() if n.endswith((".ssd", ".ssv"))]
        sets = [s for t in texts for s in etree.fromstring(t).iter(PARAMETER_SET)]
        assert [s.get("name") for s in sets] == [PARAMETER_SET_NAME] * 3


def test_the_default_experiment_has_start_stop_and_the_step_as_an_osp_annotation(system, tmp_path):
    path = exported(system, tmp_path / "q.ssp")  # no experiment given: the FMUs' own (10 s, 1 ms)
    with zipfile.ZipFile(path) as zf:
        text = zf.read("SystemStructure.ssd").decode()
    assert '<ssd:DefaultExperiment startTime="0.0" stopTime="10.0">' in text
    assert '<ssc:Annotation type="com.opensimulationplatform">' in text
    assert '<osp:FixedStepAlgorithm baseStepSize="0.001" />' in text
    assert read_experiment(path) == Experiment(10.0, 0.001, 0.0)
    given = Experiment(2.5, 0.004, start=0.5)
    assert read_experiment(write_ssp(check_system(system), tmp_path / "g.ssp", experiment=given)) == given
    half = write_ssp(check_system(system), tmp_path / "h.ssp", experiment=Experiment(3.0))
    assert read_experiment(half) == Experiment(3.0, 0.001)  # the step the FMUs declare
    with pytest.raises(UserError, match="^stop time 10 s is not after the start time 12 s$"):
        write_ssp(check_system(system), tmp_path / "late.ssp", experiment=Experiment(None, start=12.0))
    assert not (tmp_path / "late.ssp").exists()


def test_fmus_without_a_default_experiment_give_1_s_and_no_step(tmp_path):
    """fmpy's defaults; and a system without connections (none written: the schema wants one or none)."""
    path = write_ssp(check_system(System("lag", {"lag": build_lag(tmp_path)}, [])), tmp_path / "l.ssp")
    assert read_experiment(path) == Experiment(1.0, None)
    with zipfile.ZipFile(path) as zf:
        _schema("SystemStructureDescription.xsd").assertValid(
            etree.fromstring(zf.read("SystemStructure.ssd"))
        )


def _with_ssd_text(path, tmp_path, old: str, new: str):
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    text = members["SystemStructure.ssd"].decode()
    assert old in text
    members["SystemStructure.ssd"] = text.replace(old, new).encode()
    return _archive(tmp_path / "edited.ssp", members)


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ('stopTime="10.0"', "", Experiment(None, 0.001)),
        ('baseStepSize="0.001"', 'baseStepSize="0.02"', Experiment(10.0, 0.02)),
        ('type="com.opensimulationplatform"', 'type="org.example"', Experiment(10.0, None)),
        ('stopTime="10.0"', 'stopTime="-1"', "stopTime -1 is not after startTime 0"),
        ('baseStepSize="0.001"', 'baseStepSize="0"', "baseStepSize 0 is not > 0"),
        ('stopTime="10.0"', 'stopTime="soon"', "stopTime 'soon' is not a number"),
    ],
    ids=["no stop", "other step", "other annotation", "stop before start", "zero step", "not a number"],
)
def test_reading_the_default_experiment(system, tmp_path, old, new, expected):
    path = _with_ssd_text(exported(system, tmp_path / "q.ssp"), tmp_path, old, new)
    if isinstance(expected, Experiment):
        assert read_experiment(path) == expected
    else:
        with pytest.raises(UserError) as caught:
            read_experiment(path)
        assert f"SystemStructure.ssd: ssd:DefaultExperiment: {expected}" in str(caught.value)


def test_an_archive_without_a_default_experiment_has_none(system, tmp_path):
    start = '<ssd:DefaultExperiment startTime="0.0" stopTime="10.0">'
    path = exported(system, tmp_path / "q.ssp")
    with zipfile.ZipFile(path) as zf:
        text = zf.read("SystemStructure.ssd").decode()
    block = text[text.index(start) : text.index("</ssd:DefaultExperiment>") + len("</ssd:DefaultExperiment>")]
    assert read_experiment(_with_ssd_text(path, tmp_path, block, "")) is None


def test_linear_transformations_and_unit_suppression_survive(system, tmp_path):
    E = Endpoint.parse
    connections = [c for c in system.connections if str(c.target) != "controller.phi"]
    connections.append(Connection(E("body.x"), E("controller.phi"), 0.5, 0.25, suppress_unit_conversion=True))
    back = read_ssp(exported(system, tmp_path / "lt.ssp", connections=connections))
    assert back.connections[-1] == connections[-1]


def _archive(path, members: dict[str, bytes], links=()):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in members.items():
            zf.writestr(name, data)
        for name, target in links:
            info = zipfile.ZipInfo(name)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            zf.writestr(info, target)
    return path


def _ssd(body: str, version: str = "1.0") -> bytes:
    return (
        f'<?xml version="1.0"?><ssd:SystemStructureDescription xmlns:ssd="{SSD}" '
        f'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="{version}" name="s">'
        f'<ssd:System name="s">{body}</ssd:System></ssd:SystemStructureDescription>'
    ).encode()


@pytest.mark.parametrize(
    "members, links, message",
    [
        (
            {"SystemStructure.ssd": _ssd(""), "../evil.txt": b"x"},
            (),
            "path '../evil.txt' leaves the archive's folder",
        ),
        ({"SystemStructure.ssd": _ssd(""), "/etc/evil": b"x"}, (), "absolute path '/etc/evil'"),
        (
            {"SystemStructure.ssd": _ssd("")},
            [("resources/link", "/etc/passwd")],
            "symbolic link 'resources/link'",
        ),
    ],
    ids=["dot-dot", "absolute", "symlink"],
)
def test_unsafe_members_are_refused_before_anything_is_extracted(
    tmp_path, monkeypatch, members, links, message
):
    monkeypatch.setenv("QUADCOSIM_CACHE", str(tmp_path / "cache"))
    path = _archive(tmp_path / "bad.ssp", members, links)
    with pytest.raises(UserError, match=f"refusing to extract {message}"):
        read_ssp(path)
    assert not (tmp_path / "evil.txt").exists()
    assert not list((tmp_path / "cache" / "ssp").glob("*/SystemStructure.ssd"))


@pytest.mark.parametrize(
    "ssd, message",
    [
        (b"<notxml", "SystemStructure.ssd: "),
        (_ssd("", version="2.0"), "version '2.0'; this reader takes SSP 1.x"),
        (
            _ssd('<ssd:Elements><ssd:Component name="a" source="../a.fmu"/></ssd:Elements>'),
            "component a: source '../a.fmu' leaves the archive's folder",
        ),
        (
            _ssd('<ssd:Elements><ssd:Component name="a" source="http://x.org/a.fmu"/></ssd:Elements>'),
            "component a: source 'http://x.org/a.fmu' is not a relative URI inside the archive",
        ),
        (
            _ssd('<ssd:Elements><ssd:Component name="a" source="resources/a.fmu"/></ssd:Elements>'),
            "component a: resources/a.fmu is not in the archive",
        ),
        (
            _ssd('<ssd:Elements><ssd:System name="inner"/></ssd:Elements>'),
            "ssd:System 'inner': only FMU components",
        ),
    ],
    ids=["xml", "version", "escaping source", "remote source", "missing fmu", "nested system"],
)
def test_unusable_ssd_files_get_one_line_naming_the_problem(tmp_path, monkeypatch, ssd, message):
    monkeypatch.setenv("QUADCOSIM_CACHE", str(tmp_path / "cache"))
    with pytest.raises(UserError) as caught:
        read_ssp(_archive(tmp_path / "x.ssp", {"SystemStructure.ssd": ssd}))
    assert message in str(caught.value) and "\n" not in str(caught.value)


def test_a_connection_written_from_input_to_output_is_read_in_the_data_flow_direction(system, tmp_path):
    path = exported(system, tmp_path / "q.ssp")
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    text = members["SystemStructure.ssd"].decode()
    text = text.replace(
        'startElement="controller" startConnector="V1" endElement="propulsion" endConnector="V1"',
        'startElement="propulsion" startConnector="V1" endElement="controller" endConnector="V1"',
    )
    members["SystemStructure.ssd"] = text.encode()
    back = read_ssp(_archive(tmp_path / "reversed.ssp", members))
    assert back.connections == system.connections


def test_system_level_bindings_use_hierarchical_names_and_win(system, tmp_path):
    path = exported(system, tmp_path / "q.ssp", parameters={"body": {"z0": 1.0}})
    with zipfile.ZipFile(path) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    binding = (
        '<ssd:ParameterBindings><ssd:ParameterBinding prefix="body."><ssd:ParameterValues>'
        f'<ssv:ParameterSet xmlns:ssv="{SSV}" version="1.0" name="p"><ssv:Parameters>'
        '<ssv:Parameter name="z0"><ssv:Real value="2.5"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>'
        "</ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>"
    )
    text = (
        members["SystemStructure.ssd"]
        .decode()
        .replace('<ssd:System name="quadrotor">', f'<ssd:System name="quadrotor">{binding}', 1)
    )
    members["SystemStructure.ssd"] = text.encode()
    assert read_ssp(_archive(tmp_path / "sys.ssp", members)).parameters == {"body": {"z0": 2.5}}
