"""Shared fixtures."""

import pytest

from components.parameters import load_parameters


@pytest.fixture(scope="session")
def params():
    """The paper's parameters."""
    return load_parameters()
