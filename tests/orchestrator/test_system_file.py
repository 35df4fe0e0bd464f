"""TOML system files: what a person writes reads back as the System it says, and runs as the same
system given as an SSP archive does; every mistake is one line naming the file and the key."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import quadcosim
from quadcosim.cli import main
from quadcosim.orchestrator.errors import UserError
from quadcosim.orchestrator.systems.system import Connection, Endpoint, System
from quadcosim.orchestrator.systems.system_file import read_system, write_system
from quadcosim.quadrotor import QUADROTOR
from quadcosim.quadrotor.system import WIRING
from tests.support.small_fmus import build_gain, build_lag

E = Endpoint.parse


@pytest.fixture(scope="module")
def loop_fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("loop")
    return {"gain": build_gain(folder), "lag": build_lag(folder)}


LOOP = """
name = "loop"

[instances.gain]
fmu = "{gain}"
step_multiple = 2
[instances.gain.start]
k = -2.0

[instances.lag]
fmu = "lib/{lag_name}"

[[instances_end]]
"""


def loop_file(folder, fmus, text=LOOP):
    (folder / "lib").mkdir(exist_ok=True)
    (folder / "lib" / fmus["lag"].name).write_bytes(fmus["lag"].read_bytes())
    body = text.replace("[[instances_end]]\n", "").format(gain=fmus["gain"], lag_name=fmus["lag"].name)
    body += '[[connections]]\nfrom = "lag.y"\nto = "gain.u"\n'
    body += '[[connections]]\nfrom = "gain.y"\nto = "lag.u"\nfactor = 2.0\noffset = 0.5\n'
    path = folder / "loop.toml"
    path.write_text(body)
    return path


def test_a_system_file_reads_as_the_system_it_says(tmp_path, loop_fmus):
    system = read_system(loop_file(tmp_path, loop_fmus))
    assert system.name == "loop" and list(system.instances) == ["gain", "lag"]
    assert (
        system.instances["lag"] == (tmp_path / "lib" / loop_fmus["lag"].name).resolve()
    )  # relative to the file
    assert system.parameters == {"gain": {"k": -2.0}} and system.multiples == {"gain": 2}
    assert system.connections == [
        Connection(E("lag.y"), E("gain.u")),
        Connection(E("gain.y"), E("lag.u"), 2.0, 0.5, False),
    ]


def test_write_then_read_gives_the_same_system(tmp_path, loop_fmus):
    system = read_system(loop_file(tmp_path, loop_fmus))
    again = read_system(write_system(system, tmp_path / "copy" / "again.toml"))
    assert again == system


def test_any_name_and_string_round_trips(tmp_path, loop_fmus):
    """Keys that TOML must quote (`ö`, a space) and strings with control characters (a carriage
    return, a tab, a quote, a backslash) are written as valid TOML that reads back the same."""
    system = System(
        'loop\r\n"2"',
        {"ö": loop_fmus["gain"], "lag": loop_fmus["lag"]},
        [Connection(E("lag.y"), E("ö.u")), Connection(E("ö.y"), E("lag.u"), 2.0, 0.5, True)],
        {"ö": {"ö": "a\rb\tc\\d", "k w": -2.5e-300, "on": True, "n": 3}},
        {"ö": 2},
    )
    assert read_system(write_system(system, tmp_path / "any.toml")) == system


def test_the_default_system_is_a_system_file_with_our_fmus_by_name():
    system = QUADROTOR.default_system()
    assert QUADROTOR.system_file.name == "system.toml" and system.name == "quadrotor"
    assert [(str(c.source), str(c.target)) for c in system.connections] == list(WIRING) and len(WIRING) == 15
    ours = QUADROTOR.fmus()
    assert system.instances == {
        "controller": ours["Controller"],
        "propulsion": ours["Propulsion"],
        "body": ours["RigidBody"],
    }


def test_a_system_file_runs_as_its_ssp_archive_does(tmp_path):
    assert main(["export-ssp", str(tmp_path / "q.ssp")]) == 0
    assert main(["export-toml", str(tmp_path / "q.toml"), "--system", str(tmp_path / "q.ssp")]) == 0
    assert sorted(p.name for p in (tmp_path / "q-fmus").iterdir()) == [
        "Controller.fmu",
        "Propulsion.fmu",
        "RigidBody.fmu",
    ]
    from_ssp = quadcosim.run("hover-recovery", stop=0.3, system=tmp_path / "q.ssp")
    from_toml = quadcosim.run("hover-recovery", stop=0.3, system=tmp_path / "q.toml")
    for name, column in from_ssp.columns.items():
        assert np.array_equal(from_toml[name], column), name


def test_a_scenario_names_its_system_and_the_system_gives_step_multiples(tmp_path, loop_fmus):
    loop_file(tmp_path, loop_fmus)
    (tmp_path / "s.toml").write_text('description = "x"\nstop_time = 0.4\nstep = 0.1\nsystem = "loop.toml"\n')
    result = quadcosim.run(tmp_path / "s.toml")
    assert result.settings["system"]["name"] == "loop" and result.settings["step_multiples"] == {"gain": 2}
    y = result["gain.y"]
    assert y[1] == y[0] and y[3] == y[2] and y[2] != y[1]  # it steps every second step


@pytest.mark.parametrize(
    "text, says",
    [
        ("[instances.a]\n", 'fmu = "FILE.fmu" (relative to bad.toml) or "quadcosim:NAME" is missing'),
        ('[instances.a]\nfmu = "nowhere.fmu"\n', "fmu = 'nowhere.fmu': no such file"),
        ('[instances.a]\nfmu = "quadcosim:Rotor"\n', "no such built-in FMU (quadcosim:Propulsion"),
        ('[instances.a]\nfmu = "quadcosim:Controller"\nstep_multiple = 0\n', "step_multiple = 0 must be"),
        ('[instances.a]\nfmu = "quadcosim:Controller"\ncolour = 1\n', "unknown key 'colour'"),
        (
            '[instances.a]\nfmu = "quadcosim:Controller"\nconnections = []\n',
            "belongs before the first [instances",
        ),
        (
            'connections = [["a.x"]]\n[instances.a]\nfmu = "quadcosim:Controller"\n',
            'a pair is ["instance.output"',
        ),
        (
            'connections = [["a.V1", "z.w1"]]\n[instances.a]\nfmu = "quadcosim:Controller"\n',
            "no instance 'z'",
        ),
        (
            '[[connections]]\nfrom = "a.V1"\nto = "a.phi"\nfactor = "2"\n'
            '[instances.a]\nfmu = "quadcosim:Controller"\n',
            "factor = '2' is not a number",
        ),
        ("name = 3\n", "name must be a non-empty string"),
        ('name = "x"\n', "no [instances.NAME] tables"),
        ("[instances\n", "bad.toml: "),
    ],
)
def test_mistakes_in_a_system_file_are_one_line_naming_it(tmp_path, text, says):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(UserError) as caught:
        read_system(path, QUADROTOR.fmus)
    message = str(caught.value)
    assert message.startswith(str(path)) and says in message and "\n" not in message, message


def test_a_connection_of_a_system_file_is_checked_like_any_other(tmp_path):
    path = tmp_path / "wrong.toml"
    path.write_text(
        'connections = [["a.V1", "b.V1"]]\n[instances.a]\nfmu = "quadcosim:Controller"\n'
        '[instances.b]\nfmu = "quadcosim:Controller"\n'
    )
    with pytest.raises(UserError, match=r"connection a.V1 -> b.V1: b.V1 is an output, not an input"):
        quadcosim.load_system(path)


def test_replace_keeps_the_system_files_start_values_and_multiples(tmp_path, loop_fmus):
    system = read_system(loop_file(tmp_path, loop_fmus))
    other = system.replace("lag", loop_fmus["lag"])
    assert dataclasses.replace(other, instances=system.instances) == system
