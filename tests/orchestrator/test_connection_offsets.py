"""A TOML connection's offset without a factor: the transformation `to = 1 * from + offset`.

Two Terminators (y' = u): a's u is 2 m/s, so a.y = 2 t; a.y -> b.u with `offset = 1.0` alone gives
b.u = 2 t + 1 (Gauss-Seidel, a first: b is given a.y at the end of each step). A run with the offset
dropped would give b.u = 2 t: the runs are compared with the same connection written with
`factor = 1.0`, and against the held-value sum of 2 t + 1 worked out here.
"""

from __future__ import annotations

import numpy as np
import pytest

import quadcosim
from quadcosim.orchestrator.systems.system_file import read_system
from tests.support import c_fmus

STEP = 0.1
STOP = 1.0


def _run(tmp_path, name: str, transformation: str):
    fmu = c_fmus.build(c_fmus.TERMINATOR, tmp_path)
    (tmp_path / f"{name}.toml").write_text(
        f'[instances.a]\nfmu = "{fmu}"\n[instances.a.start]\nu = 2.0\nt_end = 5.0\n'
        f'[instances.b]\nfmu = "{fmu}"\n[instances.b.start]\nt_end = 5.0\n'
        f'[[connections]]\nfrom = "a.y"\nto = "b.u"\n{transformation}'
    )
    (tmp_path / f"{name}-run.toml").write_text(
        f'description = "x"\nstop_time = {STOP}\nstep = {STEP}\nsystem = "{name}.toml"\n'
    )
    return quadcosim.run(tmp_path / f"{name}-run.toml")


def test_an_offset_alone_is_read_as_the_transformation_with_factor_one(tmp_path):
    fmu = c_fmus.build(c_fmus.TERMINATOR, tmp_path)
    path = tmp_path / "loop.toml"
    path.write_text(
        f'[instances.a]\nfmu = "{fmu}"\n[instances.b]\nfmu = "{fmu}"\n'
        '[[connections]]\nfrom = "a.y"\nto = "b.u"\noffset = 1.0\n'
    )
    (connection,) = read_system(path).connections
    assert (connection.factor, connection.offset) == (1.0, 1.0)


def test_a_run_applies_an_offset_given_without_a_factor(tmp_path):
    alone = _run(tmp_path, "alone", "offset = 1.0\n")
    explicit = _run(tmp_path, "explicit", "factor = 1.0\noffset = 1.0\n")
    assert alone.complete and np.array_equal(alone["b.y"], explicit["b.y"])
    # b integrates u_k = 2 t_(k+1) + 1 held over [t_k, t_(k+1)] (a stepped first): y_b(t_n) = sum h u_k
    t = alone.time
    n = np.rint(t / STEP)
    expected = STEP * (2 * STEP * n * (n + 1) / 2 + n)
    assert alone["b.y"] == pytest.approx(expected, abs=1e-12)
