"""The CSV's numbers: every float64 as the shortest text that reads back as the same float64
(pyarrow's writer), every integer digit for digit, Booleans as 1 and 0, Strings quoted.

A writer with too few digits (`%.15g`) fails the read-back tests; one with too many (`%.17g`, as
before: `0.0030000000000000001`) fails the shortest-text test; a lost sign of -0.0, a NaN or
infinity written as something np.loadtxt cannot read, or an integer beyond 2**53 through a
float64 shows as a differing value or line.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadcosim.orchestrator.results import files as results
from quadcosim.orchestrator.results.outcome import Outcome
from quadcosim.orchestrator.results.result import Result


def edges() -> list[float]:
    """Powers of ten and their neighbours, whole numbers, the fixed/exponential boundaries,
    zeros of both signs, infinities, subnormals and the extremes."""
    powers = [10.0**k for k in range(-45, 25)]
    return [
        *powers,
        *(np.nextafter(p, np.inf) for p in powers),
        *(np.nextafter(p, -np.inf) for p in powers),
        *(float(k) for k in range(-1000, 1001)),
        9.9999999999999999e15, 99999999999999990.0, 1e17, 9.99999999999999999e-5, 0.0001, 1e16 + 2,
        2.0**53, 2.0**56, 2.0**57 - 8, 1 + 2.0**-17, 0.5 + 2.0**-18, 0.1 + 0.2,
        0.0, -0.0, np.inf, -np.inf, 5e-324, -5e-324, 2.2250738585072009e-308, 2.2250738585072014e-308,
        1.7976931348623157e308,
    ]  # fmt: skip


def tables() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64, 60_000, dtype=np.uint64, endpoint=False).view(np.float64)
    subnormal = rng.integers(1, 2**52, 6_000, dtype=np.uint64).view(np.float64) * rng.choice([-1, 1], 6_000)
    scaled = rng.standard_normal(60_000) * 10.0 ** rng.integers(-45, 22, 60_000)
    return {
        "random bit patterns": bits,
        "subnormals": subnormal,
        "normal values of every scale": scaled,
        "edges": np.array(edges()),
        "a time grid": np.arange(10_001) * 0.001,
    }


def written(tmp_path, columns: dict[str, np.ndarray], time: np.ndarray | None = None):
    """(the CSV's lines, load_csv's columns) of a result with these columns."""
    time = np.arange(len(next(iter(columns.values())))) * 1e-3 if time is None else time
    path = results.write_csv(Result("r", "", time, columns, {}, Outcome(complete=True)), tmp_path / "r.csv")
    return path.read_text(encoding="utf-8").splitlines(), results.load_csv(path)


@pytest.mark.parametrize("name", list(tables()))
def test_every_float_reads_back_bit_for_bit(tmp_path, name):
    values = tables()[name]
    _, back = written(tmp_path, {"x": values})
    nan = np.isnan(values)
    assert np.array_equal(np.isnan(back["x"]), nan)  # a NaN reads back as a NaN (its payload is not kept)
    assert np.array_equal(back["x"][~nan].view(np.uint64), values[~nan].view(np.uint64))  # -0.0 too


@pytest.mark.parametrize("name", ["edges", "normal values of every scale", "a time grid"])
def test_every_float_is_the_shortest_text_that_reads_back(tmp_path, name):
    """Its significant digits are those of Python's repr, the shortest round-trip digits."""
    values = tables()[name]
    lines, _ = written(tmp_path, {"x": values})
    cells = [line.split(",")[1] for line in lines[1:]]
    assert [_digits(c) for c in cells] == [_digits(repr(float(v))) for v in values]


def _digits(text: str) -> str:
    """The significant digits of a number's text: `-1.250e-07` -> `125`, `inf` -> `inf`."""
    mantissa = text.lstrip("-").split("e")[0].replace(".", "")
    return mantissa.strip("0") or "0"


def test_floats_read_as_a_person_writes_them(tmp_path):
    lines, _ = written(tmp_path, {"x": np.array([0.003, 3.0, -0.0, np.nan, -np.inf, 1e-7, 1e22])})
    assert lines[1:] == [
        "0,0.003",
        "0.001,3",
        "0.002,-0",
        "0.003,nan",
        "0.004,-inf",
        "0.005,1e-7",
        "0.006,1e+22",
    ]


def test_integers_booleans_and_strings(tmp_path):
    columns = {
        "i": np.array([2**62 + 1, -(2**63)], np.int64),
        "u": np.array([2**64 - 1, 7], np.uint64),
        "b": np.array([True, False]),
        "s": np.array(['say "hi", then go', ""], object),
        "m[1,2]": np.array([0.5, -2.0]),
    }
    lines, back = written(tmp_path, columns)
    assert lines == [
        'time,i,u,b,s,"m[1,2]"',
        '0,4611686018427387905,18446744073709551615,1,"say ""hi"", then go",0.5',
        '0.001,-9223372036854775808,7,0,"",-2',
    ]
    assert list(back["s"]) == ['say "hi", then go', ""] and list(back["m[1,2]"]) == [0.5, -2.0]


def test_a_result_csv_replaces_the_old_file_and_reads_back(tmp_path):
    rng = np.random.default_rng(3)
    time = np.arange(9_000) * 1e-3
    columns = {"a.x": rng.standard_normal(9_000), "b.y": rng.standard_normal(9_000) * 1e-9, "c.z": time**3}
    (tmp_path / "r.csv").write_text("an older file, replaced\n")
    lines, back = written(tmp_path, columns, time)
    assert lines[0] == "time,a.x,b.y,c.z" and len(lines) == 9_001
    assert [p.name for p in tmp_path.iterdir()] == ["r.csv"]  # no work file left
    assert all(np.array_equal(back[name], column) for name, column in columns.items())
    assert np.array_equal(back["time"], time)


def test_a_result_without_points_is_its_header(tmp_path):
    lines, back = written(tmp_path, {"a.x": np.zeros(0)}, np.zeros(0))
    assert lines == ["time,a.x"] and len(back["a.x"]) == 0
