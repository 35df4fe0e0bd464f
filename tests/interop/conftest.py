"""Fixtures of the C hosts' tests (test_c_host.py, test_c_host3.py)."""

import shlex
import subprocess
import sys

import pytest


@pytest.fixture(scope="session")
def printed_env() -> dict[str, str]:
    """The variables `quadcosim env` prints, parsed from its export lines."""
    command = [sys.executable, "-m", "quadcosim", "env"]  # = quadcosim env
    out = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    env = {}
    for line in out.splitlines():
        export, assignment = shlex.split(line)
        assert export == "export"
        name, _, value = assignment.partition("=")
        env[name] = value
    assert {"LD_PRELOAD", "PYTHONPATH"} <= env.keys()
    return env


@pytest.fixture
def bare(tmp_path):
    """(environment, working folder) of `env -i HOME=<elsewhere>`, run from another empty folder."""
    (tmp_path / "home").mkdir()
    (tmp_path / "elsewhere").mkdir()
    return {"HOME": str(tmp_path / "home")}, tmp_path / "elsewhere"
