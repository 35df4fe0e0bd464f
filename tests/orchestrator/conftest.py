"""Fixtures of the orchestrator's tests."""

from __future__ import annotations

import pytest

from quadcosim.orchestrator.engine import kernel as kernel_module


@pytest.fixture
def calls(monkeypatch):
    """The number of Kernel.advance calls of the run."""
    counted = []
    advance = kernel_module.Kernel.advance

    def counting(self, *args):
        counted.append(1)
        return advance(self, *args)

    monkeypatch.setattr(kernel_module.Kernel, "advance", counting)
    return counted
