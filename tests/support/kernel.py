"""The compiled kernel against the Python path: a run under both, its two Results checked equal.

The `calls` fixture (tests/orchestrator/conftest.py) counts the kernel's Kernel.advance calls.
"""

from __future__ import annotations

import numpy as np


def both(monkeypatch, calls, run, uses_kernel: bool = True):
    """run() under QUADCOSIM_KERNEL=off and =on: the two Results, checked equal."""
    results = []
    for choice in ("off", "on"):
        monkeypatch.setenv("QUADCOSIM_KERNEL", choice)
        calls.clear()
        results.append(run())
        assert bool(calls) == (choice == "on" and uses_kernel), choice
    python, compiled = results
    same(python, compiled)
    return python


def same(a, b) -> None:
    assert a.time.tobytes() == b.time.tobytes()
    assert list(a.columns) == list(b.columns)
    for name in a.columns:
        x, y = np.asarray(a[name]), np.asarray(b[name])
        assert x.dtype == y.dtype and (
            x.tobytes() == y.tobytes() if x.dtype != object else list(x) == list(y)
        ), name
    oa, ob = a.outcome, b.outcome
    fields = ("complete", "error", "end_time", "steps", "rejected_steps", "interrupted", "ended")
    fields += ("unreliable", "step_control", "step_history", "over_tolerance")
    assert [getattr(oa, f) for f in fields] == [getattr(ob, f) for f in fields]
    assert oa.defects == ob.defects  # the coupling indicator's records, float for float
    assert set(oa.time_per_fmu_s) == set(ob.time_per_fmu_s) and all(v > 0 for v in ob.time_per_fmu_s.values())
