"""Throughput of a 64-run sweep with 1 and 2 workers, on local processes and on a Dask LocalCluster.

    python benchmarks/sweep_throughput.py [--stop 1.0] [--rounds 3] [--out benchmarks/sweep_results.json]

The sweep is hover-recovery over an 8 x 8 grid of the roll gains (Kp1 x Kd1), `--stop` seconds
of simulated time per run. Each figure is the wall time of the whole sweep as `quadcosim sweep`
runs it (worker start-up, FMU loading and the table included; a Dask cluster is started before
the clock). The four set-ups take turns for `--rounds` rounds and the best round of each counts.
Scaling efficiency = throughput(2 workers) / (2 x throughput(1 worker)). Also timed: runs in one
process on fresh FMU instances against reused ones (what a worker saves per run).

On a machine shared with other work the wall times say more about the neighbours than about the
sweep, so each measurement also records the CPU seconds the sweep used (its processes) and the
CPU seconds the whole machine used (/proc/stat): `cores_free` is the average number of cores the
others left over, `cpu_s_per_run` shows whether two workers cost more work per run than one, and
the efficiency per free core divides each throughput by the cores it could have had (at most one
per worker): an estimate of the scaling on an idle machine, not a measurement of it.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from quadcosim.orchestrator.runs.prepare import RunOptions, load_system, prepare
from quadcosim.orchestrator.runs.run import execute
from quadcosim.orchestrator.runs.scenario import load_scenario
from quadcosim.quadrotor import QUADROTOR
from quadcosim.quadrotor.system import ATTITUDE
from quadcosim.sweep.params import parse_param
from quadcosim.sweep.runner import SweepOptions, run_sweep
from quadcosim.sweep.worker import ReusedInstances

GRID = ["controller.Kp1=0.2:0.6:8", "controller.Kd1=0.03:0.08:8"]
SCENARIO = "hover-recovery"


def machine_busy_s() -> float | None:
    """CPU seconds all processes of the machine have used (Linux /proc/stat), or None."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
    except OSError:
        return None
    user, nice, system, idle, iowait, irq, softirq, steal = (int(x) for x in fields[:8])
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


def own_cpu_s() -> float:
    """CPU seconds of this process and of its finished child processes."""
    self, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return self.ru_utime + self.ru_stime + children.ru_utime + children.ru_stime


def process_cpu_s() -> float:
    """CPU seconds of the calling process (run on each Dask worker)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def timed_sweep(stop: float, workers: int, client=None, replace: dict[str, Path] | None = None) -> dict:
    """One sweep of the grid, locally or on the cluster of `client`: wall time and CPU seconds.
    `replace`: instance -> another FMU for it (the native twins), as `quadcosim sweep --replace`."""

    def cpu() -> float:
        return own_cpu_s() + (sum(client.run(process_cpu_s).values()) if client else 0.0)

    with tempfile.TemporaryDirectory() as out:
        busy, used, began = machine_busy_s(), cpu(), time.perf_counter()
        summary = run_sweep(
            load_scenario(SCENARIO, QUADROTOR),
            RunOptions(stop=stop, replace=dict(replace or {})),
            SweepOptions(
                [parse_param(p) for p in GRID],
                Path(out),
                plot=False,
                workers=workers,
                scheduler=client.scheduler.address if client else None,
                settling=ATTITUDE,
            ),
            QUADROTOR,
        )
        wall = time.perf_counter() - began
        used = cpu() - used
    assert summary.ran == 64 and summary.failed == 0, summary.rows[0]["error"]
    result = {
        "wall_s": wall,
        "runs_per_s": 64 / wall,
        "cpu_s_per_run": used / 64,
        "stepping_loop_s_per_run": sum(row["wall_time_s"] for row in summary.rows) / 64,
    }
    if busy is not None:
        others = machine_busy_s() - busy - used
        result["cores_free"] = max(0.0, os.cpu_count() - others / wall)
    return result


def dask_sweep(stop: float, workers: int) -> dict:
    """The sweep on a fresh LocalCluster of `workers` single-threaded worker processes."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    with cluster, Client(cluster) as client:
        return timed_sweep(stop, workers, client)


def reuse_gain(stop: float, runs: int = 12) -> dict:
    """Seconds per run in one process: new FMU instances each run, against instances kept."""
    scenario = load_scenario(SCENARIO, QUADROTOR)
    options = RunOptions(stop=stop)
    checked = load_system(options, QUADROTOR)
    result = {}
    for label, instances in (("fresh_s_per_run", None), ("reused_s_per_run", ReusedInstances())):
        execute(prepare(scenario, options, checked), instances)  # warm up
        began = time.perf_counter()
        for k in range(runs):
            gain = {"controller.Kp1": 0.3 + 0.01 * k}
            execute(prepare(scenario, replace(options, overrides=gain), checked), instances)
        result[label] = (time.perf_counter() - began) / runs
        if instances is not None:
            instances.close()
    return result


def efficiency(one: dict, two: dict) -> float:
    return two["runs_per_s"] / (2 * one["runs_per_s"])


def efficiency_per_free_core(one: dict, two: dict) -> float | None:
    """Throughput per core the neighbours left (at most one per worker), 2 workers against 1."""
    if "cores_free" not in one or min(one["cores_free"], two["cores_free"]) <= 0:
        return None
    per_core = [r["runs_per_s"] / min(n, r["cores_free"]) for n, r in ((1, one), (2, two))]
    return per_core[1] / per_core[0]


def best(rounds: list[dict]) -> dict:
    """The round with the shortest wall time, with every round's wall time beside it."""
    return {**min(rounds, key=lambda r: r["wall_s"]), "wall_s_of_each_round": [r["wall_s"] for r in rounds]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=1.0, help="simulated seconds per run (default 1)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of the four set-ups (default 3)")
    parser.add_argument("--out", default=str(Path(__file__).with_name("sweep_results.json")))
    args = parser.parse_args()
    load_before = os.getloadavg()
    setups = [("local", 1), ("local", 2), ("dask", 1), ("dask", 2)]
    rounds = {setup: [] for setup in setups}
    for _ in range(args.rounds):
        for kind, n in setups:
            rounds[kind, n].append(dask_sweep(args.stop, n) if kind == "dask" else timed_sweep(args.stop, n))
    local = {n: best(rounds["local", n]) for n in (1, 2)}
    dask = {n: best(rounds["dask", n]) for n in (1, 2)}
    reuse = reuse_gain(args.stop)
    load_after = os.getloadavg()
    results = {
        "sweep": f"{SCENARIO}, 64 runs ({' x '.join(GRID)}), stop {args.stop:g} s, step 1 ms",
        "local": {f"{n}_workers": r for n, r in local.items()},
        "dask_local_cluster": {f"{n}_workers": r for n, r in dask.items()},
        "scaling_efficiency_2_workers": {
            "local": efficiency(*local.values()),
            "dask": efficiency(*dask.values()),
        },
        "scaling_efficiency_per_free_core_2_workers": {
            "local": efficiency_per_free_core(*local.values()),
            "dask": efficiency_per_free_core(*dask.values()),
        },
        "target_efficiency": 0.8,
        "one_process_fresh_vs_reused_instances": reuse,
        "machine": {
            "cores": os.cpu_count(),
            "load_average_1_5_15_min_before": load_before,
            "load_average_1_5_15_min_after": load_after,
            "python": platform.python_version(),
            "note": "shared with other agents while measured: a load average above the core count, "
            "or cores_free below the workers, means the workers competed for the cores",
        },
        "measured": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
    }
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
