"""Fixtures of the C hosts' tests (test_c_host.py, test_c_host3.py)."""

import pytest


@pytest.fixture
def bare(tmp_path):
    """(environment, working folder) of `env -i HOME=<elsewhere>`, run from another empty folder."""
    (tmp_path / "home").mkdir()
    (tmp_path / "elsewhere").mkdir()
    return {"HOME": str(tmp_path / "home")}, tmp_path / "elsewhere"
