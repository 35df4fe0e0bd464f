"""kernel.c's struct layout against kernel.py's ctypes mirrors (quadcosim/orchestrator/engine/layout.py).

A field added, moved, retyped or removed on one side alone must be refused when the kernel loads,
in one line naming the struct and the field, and the run must then take the Python path (with
QUADCOSIM_KERNEL=on: a UserError), as for a kernel that does not build.
"""

from __future__ import annotations

import ctypes

import pytest

import quadcosim
from quadcosim.orchestrator.engine import kernel as kernel_module
from quadcosim.orchestrator.engine.layout import LayoutMismatch, check_layout, read_layout
from quadcosim.orchestrator.errors import UserError

FIELDS = list(kernel_module.Op._fields_)


def _refused(monkeypatch) -> str:
    """library() under auto (None) and under on (the UserError's one line, returned)."""
    monkeypatch.setattr(kernel_module, "_LOADED", {})
    monkeypatch.setenv("QUADCOSIM_KERNEL", "auto")
    assert kernel_module.library() is None
    monkeypatch.setenv("QUADCOSIM_KERNEL", "on")
    with pytest.raises(UserError) as refused:
        kernel_module.library()
    message = str(refused.value)
    assert "\n" not in message and message.startswith(
        "QUADCOSIM_KERNEL=on, but the stepping kernel does not match kernel.py: "
    )
    return message


def test_the_kernel_and_its_mirrors_agree():
    dll = kernel_module.library()
    assert dll is not None
    layout = read_layout(dll)
    check_layout(layout, kernel_module.MIRRORS)
    assert f"qc_op {ctypes.sizeof(kernel_module.Op)}\n" in layout and "qc_run.status " in layout


@pytest.mark.slow  # compiles a kernel
def test_a_field_added_to_kernel_c_alone_is_refused_and_runs_take_the_python_path(
    monkeypatch, calls, tmp_path
):
    source = kernel_module.SOURCE.read_text()
    assert source.count("X(s, int32_t, slave)") == 1
    variant = tmp_path / "kernel.c"
    variant.write_text(source.replace("X(s, int32_t, slave)", "X(s, int32_t, slave) X(s, int64_t, extra)"))
    monkeypatch.setattr(kernel_module, "SOURCE", variant)
    monkeypatch.setenv("QUADCOSIM_CACHE", str(tmp_path / "cache"))
    message = _refused(monkeypatch)
    assert message.endswith(
        "qc_op.extra, at offset 8 (8 bytes, a signed integer) in kernel.c, is not in kernel.py's Op"
    )
    monkeypatch.setenv("QUADCOSIM_KERNEL", "auto")
    assert quadcosim.run("hover-recovery", stop=0.05).complete and not calls


def _swapped(fields: list, a: str, b: str) -> list:
    names = [f[0] for f in fields]
    i, j = names.index(a), names.index(b)
    fields = list(fields)
    fields[i], fields[j] = fields[j], fields[i]
    return fields


@pytest.mark.parametrize(
    "fields, expected",
    [
        (
            _swapped(FIELDS, "factor", "offset"),
            "qc_op.factor is at offset 80 (8 bytes, a float) in kernel.c, at offset 88 (8 bytes, a float) "
            "in kernel.py's Op",
        ),
        (
            [(n, ctypes.c_int64 if n == "count" else t) for n, t in FIELDS],
            "qc_op.count is at offset 40 (8 bytes, an unsigned integer) in kernel.c, at offset 40 (8 bytes, "
            "a signed integer) in kernel.py's Op",
        ),
        (
            [f for f in FIELDS if f[0] != "base_index"],
            "qc_op.base_index, at offset 120 (8 bytes, a signed integer) in kernel.c, is not in "
            "kernel.py's Op",
        ),
        (
            FIELDS + [("extra", ctypes.c_double)],
            "qc_op.extra, at offset 128 (8 bytes, a float) in kernel.py's Op, is not in kernel.c",
        ),
    ],
    ids=["moved", "retyped", "removed", "added"],
)
def test_a_field_changed_in_a_mirror_alone_is_refused(monkeypatch, fields, expected):
    mirror = type("Op", (ctypes.Structure,), {"_fields_": fields})
    monkeypatch.setitem(kernel_module.MIRRORS, "qc_op", mirror)
    assert _refused(monkeypatch).endswith(expected)


def test_a_struct_on_one_side_alone_is_refused():
    layout = read_layout(kernel_module.library())
    mirrors = dict(kernel_module.MIRRORS)
    del mirrors["qc_part"]
    with pytest.raises(LayoutMismatch, match="kernel.c's struct qc_part has no mirror in kernel.py"):
        check_layout(layout, mirrors)
    with pytest.raises(LayoutMismatch, match="kernel.py's Part mirrors qc_spare, which kernel.c lacks"):
        check_layout(layout, {**kernel_module.MIRRORS, "qc_spare": kernel_module.Part})
