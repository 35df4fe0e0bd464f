"""Sweep parameters and the result table, without running anything."""

import math

import pyarrow.parquet as pq
import pytest

from quadcosim.orchestrator.errors import UserError
from quadcosim.orchestrator.results.checks import Check
from quadcosim.sweep.params import parse_param, plan
from quadcosim.sweep.table import Layout, Table, check_labels, format_value, parse_value


def test_grid_is_evenly_spaced_with_both_ends():
    p = parse_param("controller.Kp1=0.2:0.6:9")
    assert p.kind == "grid" and len(p.values) == 9
    assert p.values[0] == 0.2 and p.values[-1] == 0.6
    assert all(math.isclose(b - a, 0.05) for a, b in zip(p.values, p.values[1:]))


def test_whole_number_grid_gives_integers():
    assert parse_param("propulsion.phase=1:8:8").values == tuple(range(1, 9))


def test_list_keeps_the_text_for_the_variable_to_parse():
    assert parse_param("body.phi0=0, 0.1,0.2").values == ("0", "0.1", "0.2")
    assert parse_param("controller.angle_unit=deg").values == ("deg",)


def test_full_factorial_first_parameter_slowest():
    runs = plan([parse_param("a.x=1,2"), parse_param("a.y=10,20,30")])
    assert [(r["a.x"], r["a.y"]) for r in runs] == [
        ("1", "10"),
        ("1", "20"),
        ("1", "30"),
        ("2", "10"),
        ("2", "20"),
        ("2", "30"),
    ]


def test_random_draws_are_reproducible_and_within_bounds():
    params = [parse_param("body.phi0=uniform:-0.2:0.2"), parse_param("body.m=normal:0.5:0.01")]
    first = plan(params, samples=200, seed=7)
    assert first == plan(params, samples=200, seed=7)
    assert first != plan(params, samples=200, seed=8)
    phi = [r["body.phi0"] for r in first]
    assert min(phi) >= -0.2 and max(phi) < 0.2 and max(phi) - min(phi) > 0.3
    m = [r["body.m"] for r in first]
    mean = sum(m) / len(m)
    std = math.sqrt(sum((x - mean) ** 2 for x in m) / (len(m) - 1))
    assert abs(mean - 0.5) < 0.003 and 0.008 < std < 0.012


def test_grid_with_samples_uses_the_same_draws_at_every_point():
    runs = plan([parse_param("a.k=1,2,3"), parse_param("a.x=uniform:0:1")], samples=4, seed=1)
    assert len(runs) == 12
    draws = [[r["a.x"] for r in runs if r["a.k"] == k] for k in ("1", "2", "3")]
    assert draws[0] == draws[1] == draws[2] and len(set(draws[0])) == 4


@pytest.mark.parametrize(
    "text, message",
    [
        ("controller.Kp1", "expected INSTANCE.VAR=SPEC"),
        ("controller.Kp1=0.2:x:9", "STOP 'x' is not a number"),
        ("controller.Kp1=0.2:0.6:0", "COUNT '0' must be a whole number >= 1"),
        ("controller.Kp1=0.2:0.6", "expected START:STOP:COUNT"),
        ("body.phi0=uniform:0.2:-0.2", "uniform needs LOW < HIGH"),
        ("body.phi0=normal:0:0", "standard deviation > 0"),
        ("body.phi0=normal:0", "expected normal:MEAN:STD"),
        ("body.phi0=0,,1", "empty value"),
        ("body.phi0=0:inf:3", "not finite"),
    ],
)
def test_bad_param_is_one_line_naming_it(text, message):
    with pytest.raises(UserError) as error:
        parse_param(text)
    assert message in str(error.value) and text in str(error.value) and "\n" not in str(error.value)


def test_plan_refuses_inconsistent_options():
    with pytest.raises(UserError, match="need samples=N"):
        plan([parse_param("body.phi0=uniform:0:1")])
    with pytest.raises(UserError, match="samples=3 needs a random parameter"):
        plan([parse_param("body.phi0=0,1")], samples=3)
    with pytest.raises(UserError, match="given twice"):
        plan([parse_param("body.phi0=0,1"), parse_param("body.phi0=2")])


def test_repeated_check_labels_get_numbers():
    checks = [Check("final", "body.z", {"target": 1, "tolerance": 1}), Check("max_abs", "body.phi")]
    checks.insert(1, checks[0])
    assert check_labels(checks) == ("final.body.z", "final.body.z.2", "max_abs.body.phi")


def test_columns_are_unique_without_spaces_and_a_settling_check_is_its_settling_column():
    checks = [
        Check("settling", "body.phi", {"below": 1.0, "band": 0.02}),
        Check("settling", "body.theta", {"below": 1.0, "band": 0.05}),
        Check("decreases", "body.z", {"tolerance": 0.0}, after=0.2),
        Check("max_abs", "body.x", {"below": 1.0}, after=1.0, before=2.5),
    ]
    labels = check_labels(checks)
    assert labels == (
        "settling.body.phi",
        "settling.body.theta.band_0.05",
        "decreases.body.z.from_0.2s",
        "max_abs.body.x.from_1s.to_2.5s",
    )
    columns = Layout({"body.m": "float"}, labels, ("body.phi", "body.theta")).columns
    assert len(set(columns)) == len(columns) and not any(" " in c for c in columns)
    # the 2 % check of phi measures what the settling column does: one column; theta's 5 % does not
    assert columns.count("settling.body.phi") == 1 and "settling.body.theta" in columns
    assert "settling.body.phi.verdict" in columns
    assert Layout({}, (), ("body.psi",), band=0.05).columns.count("settling.body.psi.band_0.05") == 1


def test_grid_points_are_the_numbers_they_mean():
    assert parse_param("body.m=0.2:0.6:9").values[5] == 0.45  # not linspace's 0.44999999999999996
    assert parse_param("controller.Kd1=0.04:0.07:3").values == (0.04, 0.055, 0.07)


def test_values_round_trip_through_the_csv_text():
    for value, kind in [(0.30000000000000004, "float"), (math.inf, "float"), (-3, "int"), (True, "bool")]:
        assert parse_value(format_value(value), kind) == value
    assert parse_value(format_value(None), "float") is None


def test_table_append_read_and_rewrite(tmp_path):
    layout = Layout({"a.x": "float", "a.n": "int"}, ("max_abs a.y",), ("a.y",))
    table = Table(tmp_path / "t.csv", layout)
    rows = [
        {"run": 1, "a.x": 0.1, "a.n": 2, "complete": False, "passed": False, "error": 'a, "quoted"\nmessage'},
        {"run": 0, "a.x": 0.2, "a.n": 1, "complete": True, "passed": True, "max_abs a.y": 0.5},
    ]
    for row in rows:
        table.append(row)
    table.close()
    with open(table.path, "a") as f:  # a row cut short by an interruption
        f.write("2,0.3")
    back = table.read()
    assert len(back) == 2 and back[0]["error"] == 'a, "quoted"\nmessage' and back[1]["max_abs a.y"] == 0.5
    assert back[0]["max_abs a.y"] is None and back[1]["a.n"] == 1
    assert [layout.key(r) for r in back] == [("0.1", "2"), ("0.2", "1")]
    files = table.write(back[::-1])
    assert [r["run"] for r in table.read()] == [0, 1]
    assert files == [table.path, table.path.with_suffix(".parquet")]
    assert pq.read_table(files[1]).to_pylist() == table.read()


def test_table_of_another_sweep_is_refused(tmp_path):
    Table(tmp_path / "t.csv", Layout({"a.x": "float"}, (), ())).append({"run": 0, "a.x": 1.0})
    with pytest.raises(UserError, match="made by another sweep"):
        Table(tmp_path / "t.csv", Layout({"a.y": "float"}, (), ())).read()
