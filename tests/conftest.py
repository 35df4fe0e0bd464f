"""Shared fixtures, and the end of a test process in which an FMU answered fmi2Fatal."""

import os
import sys

import pytest

from quadcosim.components.parameters import load_parameters


@pytest.fixture(scope="session")
def params():
    """The paper's parameters."""
    return load_parameters()


def pytest_sessionfinish(session, exitstatus):
    session.config.stash[_STATUS] = int(exitstatus)


_STATUS = pytest.StashKey[int]()


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """After tests that made an FMU fatal, leave without pythonfmu's teardown (see
    quadcosim.orchestrator.fmi.instance.any_fatal): it can abort the process after every result is in."""
    instance = sys.modules.get("quadcosim.orchestrator.fmi.instance")
    if instance is not None and instance.any_fatal() and _STATUS in config.stash:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(config.stash[_STATUS])
