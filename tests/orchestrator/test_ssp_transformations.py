"""A connection's linear transformation against SSP's definition, target = factor * source + offset,
with a factor and an offset that are both far from trivial (an offset applied before the factor, a
swapped pair or a transformation applied before the unit conversion each give other values)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadcosim.orchestrator.runs.simulation import Simulation
from quadcosim.orchestrator.systems.ssp import read_ssp, write_ssp
from quadcosim.orchestrator.systems.system import Connection, Endpoint, System, check_system
from tests.support.small_fmus import build_gain, build_lag

E = Endpoint.parse
FACTOR, OFFSET = 2.5, -0.75


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    """lag -> near (same unit, rad -> rad) and near.y_deg -> far (deg -> rad, converted first), each
    through FACTOR and OFFSET; the gains pass their input through (k = 1, bias = 0)."""
    folder = tmp_path_factory.mktemp("transformations")
    lag, gain = build_lag(folder), build_gain(folder)
    connections = [
        Connection(E("lag.y"), E("near.u"), FACTOR, OFFSET),
        Connection(E("near.y_deg"), E("far.u"), FACTOR, OFFSET),
    ]
    parameters = {"lag": {"y0": 0.4, "tau": 0.05}, **{g: {"k": 1.0, "bias": 0.0} for g in ("near", "far")}}
    return System("transformations", {"lag": lag, "near": gain, "far": gain}, connections, parameters)


def recorded(system) -> dict[str, np.ndarray]:
    with Simulation(check_system(system), step=1e-2) as sim:
        sim.advance(0.2)
        result = sim.result()
    assert result.complete, result.outcome.error
    return {name: result[name] for name in ("lag.y", "near.y", "near.y_deg", "far.y")}


def check(values: dict[str, np.ndarray]) -> None:
    lag = values["lag.y"]
    assert np.ptp(lag) > 0.3  # the source moves: a wrong formula cannot match at every point by chance
    assert values["near.y"] == pytest.approx(FACTOR * lag + OFFSET, rel=1e-12, abs=1e-12)
    assert values["near.y_deg"] == pytest.approx(np.degrees(values["near.y"]), rel=1e-12)
    # deg -> rad first, then the transformation: far.u = FACTOR * radians(near.y_deg) + OFFSET
    assert values["far.y"] == pytest.approx(FACTOR * values["near.y"] + OFFSET, rel=1e-12, abs=1e-12)


def test_a_transformation_is_factor_times_source_plus_offset(system):
    checked = check_system(system)
    links = {str(link.connection): (link.factor, link.offset) for link in checked.links}
    assert links["lag.y -> near.u"] == (FACTOR, OFFSET)
    factor, offset = links["near.y_deg -> far.u"]
    assert factor == pytest.approx(FACTOR * math.pi / 180, rel=1e-15) and offset == OFFSET
    check(recorded(system))


def test_a_transformation_read_from_an_ssp_archive_is_the_same(system, tmp_path):
    archive = write_ssp(check_system(system), tmp_path / "transformations.ssp")
    read = read_ssp(archive)
    declared = {str(c): (c.factor, c.offset) for c in read.connections}
    assert declared == {"lag.y -> near.u": (FACTOR, OFFSET), "near.y_deg -> far.u": (FACTOR, OFFSET)}
    check(recorded(read))
