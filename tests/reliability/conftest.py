"""Fixtures of the reliability tests."""

from __future__ import annotations

import pytest

from quadcosim.orchestrator.systems.system import Connection, Endpoint, check_system
from quadcosim.quadrotor.system import default_system
from tests.support.small_fmus import build_lag


@pytest.fixture(scope="module")
def faulty(tmp_path_factory):
    """The quadrotor plus `fault`, a lag FMU on body.phi that fails when told (fail_at, discard_at)."""
    system = default_system()
    system.instances["fault"] = build_lag(tmp_path_factory.mktemp("lag"))
    system.connections.append(Connection(Endpoint("body", "phi"), Endpoint("fault", "u")))
    return check_system(system)
