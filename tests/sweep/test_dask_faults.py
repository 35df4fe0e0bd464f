"""A sweep on a real Dask LocalCluster whose worker process is killed by its pid mid-sweep: the
sweep finishes, the table holds every run exactly once (rerun on another worker, or failed with
the reason), and the resume works after it (quadcosim/sweep/backends.py)."""

from __future__ import annotations

import csv
import os
import signal
import threading
import time

import pytest

from quadcosim.api import load_scenario
from quadcosim.orchestrator.runs.prepare import RunOptions
from quadcosim.quadrotor import QUADROTOR
from quadcosim.sweep.params import parse_param
from quadcosim.sweep.runner import SweepOptions, run_sweep

pytestmark = pytest.mark.slow  # Dask clusters

distributed = pytest.importorskip("distributed")
dask = pytest.importorskip("dask")

SCENARIO = """
description = "released rolled by 0.1 rad at hover trim"
stop_time = 1.0
step = 0.001
trim = "hover"

[parameters]
"body.z0" = 1.0
"body.phi0" = 0.1
"""
PARAM = "controller.Kp1=0.2:0.6:16"


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "roll.toml"
    path.write_text(SCENARIO)
    return load_scenario(path)


def sweep(scenario, out, address, **options):
    return run_sweep(
        scenario,
        RunOptions(),
        SweepOptions(
            [parse_param(PARAM)], out, plot=False, scheduler=address, settling=(), progress=False, **options
        ),
        QUADROTOR,
    )


def two_workers():
    """A LocalCluster of two worker processes, each under a nanny that restarts it when it dies."""
    return distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)


def rows_of(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def sweep_killing_a_worker(scenario, out, cluster) -> tuple:
    """Run the sweep in a thread; once two rows are in the table, SIGKILL the process of a worker
    that is running a run. (summary, the killed worker's address)."""
    done: dict = {}
    address = cluster.scheduler_address
    thread = threading.Thread(target=lambda: done.update(summary=sweep(scenario, out, address)))
    thread.start()
    table = out / "roll-sweep.csv"
    with distributed.Client(cluster) as client:
        deadline = time.monotonic() + 180
        while not (table.is_file() and len(table.read_text().splitlines()) >= 3):
            assert thread.is_alive() and time.monotonic() < deadline, "the sweep did not start"
            time.sleep(0.05)
        busy = [address for address, tasks in client.processing().items() if tasks]
        assert busy, "no worker is running a run"
        pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
        os.kill(pid, signal.SIGKILL)
        thread.join(timeout=300)
    assert not thread.is_alive(), "the sweep did not finish after its worker died"
    return done["summary"], busy[0]


def every_run_once(out) -> list[dict]:
    rows = rows_of(out / "roll-sweep.csv")
    assert sorted(int(row["run"]) for row in rows) == list(range(16)), [row["run"] for row in rows]
    return rows


def test_a_killed_worker_s_runs_are_rerun_on_the_other_worker(scenario, tmp_path):
    with two_workers() as cluster:
        summary, _ = sweep_killing_a_worker(scenario, tmp_path, cluster)
        assert (summary.planned, summary.ran, summary.failed) == (16, 16, 0)
        assert all(row["complete"] == "True" for row in every_run_once(tmp_path))
        again = sweep(scenario, tmp_path, cluster.scheduler_address)
    assert (again.skipped, again.ran, again.failed) == (16, 0, 0)


def test_a_run_dask_gives_up_on_is_a_failed_row_with_the_reason_and_the_resume_reruns_it(scenario, tmp_path):
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):  # the first death gives up
        with two_workers() as cluster:
            summary, killed = sweep_killing_a_worker(scenario, tmp_path, cluster)
            rows = every_run_once(tmp_path)
            lost = [row for row in rows if row["complete"] == "False"]
            assert summary.failed == len(lost) >= 1
            reason = (
                f"worker lost: {killed} died while running it (Dask gives up on a run after 1 such deaths)"
            )
            assert all(row["error"] == reason for row in lost), lost
            again = sweep(scenario, tmp_path, cluster.scheduler_address, retry_failed=True)
    assert (again.skipped, again.ran, again.failed) == (16 - len(lost), len(lost), 0)
    assert all(row["complete"] == "True" for row in every_run_once(tmp_path))
