"""The CSV's numbers: quadcosim/orchestrator/results/csv_rows.c and the Python fallback write exactly what
numpy.savetxt with "%.17g" writes (the files of every run before the C writer), byte for byte.

A bug in the C digits (rounding of an exact tie, the fixed/exponential boundary at 1e-5 and 1e17,
a carry to 10^17 that must move the exponent, negative zero, a NaN with its sign bit set, the
values left to snprintf) shows here as a differing line.
"""

from __future__ import annotations

import io
import shutil
from decimal import Decimal

import numpy as np
import pytest

from quadcosim.orchestrator.results import files as results
from quadcosim.orchestrator.results.outcome import Outcome
from quadcosim.orchestrator.results.result import Result


def savetxt(table: np.ndarray) -> str:
    out = io.StringIO()
    np.savetxt(out, table, fmt="%.17g", delimiter=",")
    return out.getvalue()


def exact_ties(count: int) -> list[float]:
    """Doubles whose exact decimal expansion has 18 significant digits ending in 5: "%.17g" must
    round them half to even."""
    rng = np.random.default_rng(5)
    found = []
    while len(found) < count:
        x = float(int(rng.integers(1, 2**53)) | 1) * 2.0 ** -int(rng.integers(1, 70))
        digits = Decimal(x).as_tuple().digits
        if len(digits) == 18 and digits[-1] == 5:
            found += [x, -x]
    return found


def edges() -> list[float]:
    powers = [10.0**k for k in range(-45, 25)]
    values = [
        *powers,
        *(np.nextafter(p, np.inf) for p in powers),
        *(np.nextafter(p, -np.inf) for p in powers),
        *(float(k) for k in range(-1000, 1001)),
        9.9999999999999999e15, 99999999999999990.0, 1e17, 9.99999999999999999e-5, 0.0001, 1e16 + 2,
        2.0**53, 2.0**56, 2.0**57 - 8, 1 + 2.0**-17, 0.5 + 2.0**-18,
        0.0, -0.0, np.inf, -np.inf, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
    ]
    nans = [0x7FF8000000000000, 0xFFF8000000000000, 0x7FF0000000000001, 0xFFFFFFFFFFFFFFFF]  # signs, payloads
    return [*values, *np.array(nans, np.uint64).view(np.float64)]


def tables() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64, 60_000, dtype=np.uint64, endpoint=False).view(np.float64)
    scaled = rng.standard_normal(60_000) * 10.0 ** rng.integers(-45, 22, 60_000)
    return {
        "random bit patterns": bits.reshape(-1, 6),
        "normal values of every scale": scaled.reshape(-1, 5),
        "exact ties": np.array(exact_ties(2_000)).reshape(-1, 4),
        "edges": np.array(edges()).reshape(-1, 1),
        "a time grid": (np.arange(10_001) * 0.001).reshape(-1, 1),
    }


@pytest.mark.slow
@pytest.mark.parametrize("name", list(tables()))
def test_the_c_writer_writes_what_savetxt_writes(name):
    assert shutil.which("cc") or shutil.which("gcc"), "no C compiler: the C writer cannot be tested"
    assert results._csv_library() is not None  # built and loaded
    table = tables()[name]
    assert bytes(results.csv_rows(table)) == savetxt(table).encode()


@pytest.mark.parametrize("name", ["exact ties", "edges", "a time grid"])
def test_the_python_writer_writes_what_savetxt_writes(name):
    table = tables()[name]
    assert results.python_csv_rows(table) == savetxt(table).encode()


@pytest.mark.parametrize("compiled", [True, False])
def test_a_result_csv_is_its_header_and_savetxt_rows(tmp_path, monkeypatch, compiled):
    if not compiled:
        monkeypatch.setattr(results, "_csv_library", lambda: None)
    rng = np.random.default_rng(3)
    time = np.arange(9_000) * 1e-3  # more rows than one block
    columns = {"a.x": rng.standard_normal(9_000), "b.y": rng.standard_normal(9_000) * 1e-9, "m[1,2]": time**3}
    result = Result("r", "", time, columns, {}, Outcome(complete=True))
    (tmp_path / "r.csv").write_text("an older file, replaced\n")
    path = results.write_csv(result, tmp_path / "r.csv")
    expected = 'time,a.x,b.y,"m[1,2]"\n' + savetxt(np.column_stack([time, *columns.values()]))
    assert path.read_text() == expected
    assert [p.name for p in tmp_path.iterdir()] == ["r.csv"]  # no work file left
    assert np.array_equal(results.load_csv(path)["b.y"], columns["b.y"])
