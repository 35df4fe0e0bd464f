"""The performance benchmark: `python benchmarks/run.py [--repeats N]` (docs/performance.md).

Runs, on this machine and in one go, pinned to one CPU (`--cpu`, default the last; what it starts
inherits the pinning), the hover recovery (10 s at 1 ms, 10,000 communication steps) through (a)
our master (Gauss-Seidel and Jacobi, recording every output; with the compiled kernel and on the
Python path), (b) libcosim, (c) the FMI floor from C and from Python, (d) the closed loop without
FMI, (e) our master with the native propulsion FMU and (f) Ecos on our exported SSP; then each
FMU's calls against quadcosim/components/, the rigid body's doStep by level, what a command costs around
its loop, the peak memory of a 100 s and a 10 s run, and whether a second `quadcosim run`
rebuilds or re-extracts anything. The variants run in turn, `--repeats` rounds; each figure is
the best round (least CPU time: the machine is shared, and other programs only ever add). Per
step, the CPU time of the process is the cost; the wall time is given beside it. Writes
benchmarks/results.json, the table in docs/performance.md, and prints the table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from importlib import metadata
from pathlib import Path
from statistics import median

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks import body_step, cache, fmu_steps, profile_run, startup
from benchmarks.ecos_master import Ecos, EcosUnavailable
from benchmarks.floor import call_costs, run_c_floor, run_floor
from benchmarks.libcosim_master import run_libcosim
from benchmarks.no_fmi import run_no_fmi
from benchmarks.ours import run_ours
from benchmarks.report import TABLE_END, TABLE_START, table
from benchmarks.workload import SCENARIO, STEP, STEPS, STOP
from quadcosim.fmus.build import ensure_built

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "benchmarks" / "results.json"
DOC = REPO / "docs" / "performance.md"


def _variants(native: Path | None, ecos: Ecos | None) -> dict:
    """Name -> (description, function returning {'loop_s', ...})."""
    variants = {
        "a_gauss_seidel": ("(a) ours, Gauss-Seidel, recording every output", run_ours),
        "a_jacobi": ("(a) ours, Jacobi, recording every output", lambda: run_ours(master="jacobi")),
        "a_gauss_seidel_python": (
            "(a) ours, Gauss-Seidel, the Python path (QUADCOSIM_KERNEL=off)",
            lambda: run_ours(kernel="off"),
        ),
        "b_libcosim": ("(b) libcosim, recording every output", run_libcosim),
        "b_libcosim_connections": (
            "(b) libcosim, connected outputs only",
            lambda: run_libcosim(record=False),
        ),
        "c_fmi_floor_c": ("(c) FMI floor: the same FMI calls from C", run_c_floor),
        "c_fmi_floor": ("(c) FMI floor: the same FMI calls from Python, raw ctypes", run_floor),
        "d_no_fmi": ("(d) no FMI: quadcosim/components/ in process", run_no_fmi),
    }
    if ecos is not None:
        variants["f_ecos"] = ("(f) Ecos (ecospy) on our SSP, Jacobi, recording nothing", ecos.run)
    if native is not None:
        variants["e_native_propulsion"] = (
            "(e) ours, Gauss-Seidel, native C propulsion FMU",
            lambda: run_ours(replace={"propulsion": native}),
        )
        variants["b_libcosim_native_propulsion"] = (
            "(b) libcosim, recording every output, native C propulsion FMU",
            lambda: run_libcosim(replace={"propulsion": native}),
        )
    return variants


def _native() -> tuple[Path | None, str | None]:
    try:
        from quadcosim.fmus.native.build import build_native

        return build_native(), None
    except Exception as error:  # noqa: BLE001 - (e) is skipped, with the reason in the results
        return None, f"{type(error).__name__}: {error}"


def _same_end(reference: dict, other: dict | None) -> float | None:
    """Largest difference of the body's end state from (a)'s (None when not recorded)."""
    if other is None:
        return None
    return max(abs(other[k] - reference[k]) for k in other if k in reference)


def _least(rounds: list[dict]) -> dict:
    """The body's doStep levels over rounds: each time's least (another program only adds to a
    time), the ratio of the least, the first round's profile."""
    least = {key: min(r[key] for r in rounds) if key.endswith("_us") else rounds[0][key] for key in rounds[0]}
    least["ratio_fmi_to_components"] = least["fmi_do_step_c_us"] / least["components_us"]
    return least


def _memory(stop: float, out_dir: Path) -> dict:
    command = [sys.executable, "-m", "benchmarks.memory", repr(stop), str(out_dir)]
    done = subprocess.run(command, cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)}: {done.stderr.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _versions() -> dict:
    result = {"python": sys.version.split()[0], "platform": platform.platform(), "cpus": os.cpu_count()}
    for package in ("fmpy", "pythonfmu", "libcosimpy", "ecospy", "numpy"):
        result[package] = metadata.version(package)
    try:
        result["commit"] = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True
        ).stdout.strip()
    except OSError:
        result["commit"] = "unknown"
    return result


def measure(repeats: int, memory_repeats: int, cpu: int) -> dict:
    ensure_built()
    everywhere = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})
    native, native_error = _native()
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="quadcosim-bench-") as tmp:
        try:
            ecos, ecos_error = Ecos(Path(tmp)), None
        except EcosUnavailable as error:
            ecos, ecos_error = None, str(error)
        variants = _variants(native, ecos)
        runs: dict[str, list[dict]] = {name: [] for name in variants}
        for round_ in range(repeats):
            for name, (_, fn) in variants.items():
                runs[name].append(fn())
                done = runs[name][-1]
                print(
                    f"round {round_ + 1}/{repeats} {name}: {done['cpu_s']:.3f} s CPU, {done['loop_s']:.3f} s",
                    file=sys.stderr,
                )
        calls = call_costs()
        fmus = fmu_steps.per_fmu(calls, fmu_steps.components_us())
        body = _least([body_step.measure() for _ in range(3)])
        if native is not None:
            body["native_fmi_get_real_4_us"] = body_step.native_call_us(native)
        profiled = profile_run.profile()
        around = {"run": startup.run_command(repeats), "idle": startup.idle_command(repeats)}
        memory = {
            stop: [_memory(stop, Path(tmp) / f"memory-{stop:g}") for _ in range(memory_repeats)]
            for stop in (STOP, 10 * STOP)
        }
    second_run = cache.check()
    os.sched_setaffinity(0, everywhere)  # the sweep's two workers need two CPUs
    around["sweep"] = startup.sweep(max(1, repeats // 2))
    references = {name: runs[name][0]["final"] for name in ("a_gauss_seidel", "a_jacobi")}
    results = {
        "workload": {"scenario": SCENARIO, "step_s": STEP, "stop_s": STOP, "steps": STEPS},
        "repeats": repeats,
        "pinned_to_cpu": cpu,
        "load_average_before_after": [load_before[0], os.getloadavg()[0]],
        "versions": _versions(),
        "variants": {},
        "per_fmu_us_per_step": {},
        "fmi_calls_of_a_step": calls,
        "fmus_against_components": fmus,
        "body_do_step": body,
        "profile_of_a": profiled,
        "around_the_loop": around,
        "memory": {},
        "second_run": second_run,
    }
    if native_error:
        results["native_propulsion_skipped"] = native_error
    if ecos_error:
        results["ecos_skipped"] = ecos_error
    for name, (description, _) in variants.items():
        loops, cpus = [r["loop_s"] for r in runs[name]], [r["cpu_s"] for r in runs[name]]
        best = min(range(len(cpus)), key=cpus.__getitem__)
        jacobi = name in ("a_jacobi", "f_ecos") or name.startswith("b_")  # libcosim and Ecos are Jacobi
        entry = {
            "description": description,
            "loop_s": loops,
            "cpu_s": cpus,
            "us_per_step": cpus[best] / STEPS * 1e6,
            "wall_us_per_step": min(loops) / STEPS * 1e6,
            "compared_with": "a_jacobi" if jacobi else "a_gauss_seidel",
            "end_state_difference": _same_end(
                references["a_jacobi" if jacobi else "a_gauss_seidel"], runs[name][0]["final"]
            ),
        }
        if "run_s" in runs[name][0]:
            entry["run_best_s"] = min(r["run_s"] for r in runs[name])
        results["variants"][name] = entry
        if "time_per_fmu_s" in runs[name][0]:
            results["per_fmu_us_per_step"][name] = {
                instance: runs[name][best]["time_per_fmu_s"][instance] / STEPS * 1e6
                for instance in runs[name][0]["time_per_fmu_s"]
            }
    for stop, samples in memory.items():
        results["memory"][f"{stop:g}s"] = {
            "peak_mb": median(s["peak_mb"] for s in samples),
            "before_run_mb": median(s["before_run_mb"] for s in samples),
            "status": [s["status"] for s in samples],
        }
    results["targets"] = targets(results)
    return results


def targets(results: dict) -> list[dict]:
    """Each target of issue 15: what was measured and whether it holds (times: CPU per step, the
    best round of each variant, all from this invocation)."""
    v = {name: entry["us_per_step"] for name, entry in results["variants"].items()}
    a, jacobi, b, c = v["a_gauss_seidel"], v["a_jacobi"], v["b_libcosim"], v["c_fmi_floor_c"]
    fmus, body = results["fmus_against_components"], results["body_do_step"]
    around = results["around_the_loop"]
    long, short = results["memory"][f"{10 * STOP:g}s"], results["memory"][f"{STOP:g}s"]
    second = results["second_run"]
    found = []
    if "f_ecos" in v:
        ecos = v["f_ecos"]
        found.append(
            {
                "target": "(a) faster than Ecos per step (Gauss-Seidel and Jacobi)",
                "measured": f"(a) {a:.1f}, (a) Jacobi {jacobi:.1f}, Ecos {ecos:.1f} us; "
                f"Ecos/(a) = {ecos / a:.2f}, Ecos/(a) Jacobi = {ecos / jacobi:.2f}",
                "holds": max(a, jacobi) < ecos,
            }
        )
    else:
        found.append(
            {"target": "(a) faster than Ecos per step", "measured": results["ecos_skipped"], "holds": False}
        )
    rows = [
        ("(b)/(a) at least 3 in CPU time", f"(b)/(a) = {b / a:.2f}", b / a >= 3.0),
        ("(a) at most 1.10x the C floor (c)", f"(a)/(c) = {a / c:.3f} ({a:.1f} / {c:.1f} us)", a / c <= 1.10),
        (
            "the body's doStep at most 1.3x quadcosim/components/",
            f"{body['fmi_do_step_c_us']:.1f} us / {body['components_us']:.1f} us = "
            f"{body['ratio_fmi_to_components']:.2f} (alone); in the run "
            f"{fmus['body']['do_step_us']:.1f} / {fmus['body']['components_us']:.1f} = "
            f"{fmus['body']['do_step_ratio']:.2f}",
            body["ratio_fmi_to_components"] <= 1.3,
        ),
    ]
    for name in ("controller", "propulsion"):
        f = fmus[name]
        rows.append(
            (
                f"the {name}'s doStep at most 1.3x quadcosim/components/ (the same measure)",
                f"{f['do_step_us']:.1f} us / {f['components_us']:.1f} us = {f['do_step_ratio']:.2f}; "
                f"all its calls of a step {f['calls_us']:.1f} us = {f['calls_ratio']:.2f}x",
                f["do_step_ratio"] <= 1.3,
            )
        )
    run, idle, sweep = around["run"]["best"], around["idle"], around["sweep"]["best"]
    rows += [
        (
            "`quadcosim run hover-recovery --no-plot` at most 1.5x its loop",
            f"{run['process_s']:.3f} s / {run['loop_s']:.3f} s = {run['ratio']:.2f}",
            run["ratio"] <= 1.5,
        ),
        (
            '`quadcosim scenarios` at most 2x `python -c "import fmpy"` (CPU)',
            f"{idle['scenarios_s']:.3f} s / {idle['import_fmpy_s']:.3f} s = {idle['ratio']:.2f}",
            idle["ratio"] <= 2.0,
        ),
        (
            "a 64-run sweep on 2 workers at most 1.1x the sum of its loops / 2",
            f"{sweep['wall_s']:.2f} s / ({sweep['loops_s']:.2f} s / 2) = {sweep['ratio']:.2f}",
            sweep["ratio"] <= 1.1,
        ),
        (
            "peak memory of a 100 s run under 300 MB, not 10x the 10 s run's",
            f"{long['peak_mb']:.0f} MB (10 s: {short['peak_mb']:.0f} MB, "
            f"x{long['peak_mb'] / short['peak_mb']:.2f})",
            long["peak_mb"] < 300 and long["peak_mb"] < 10 * short["peak_mb"],
        ),
        (
            "a second `quadcosim run hover-recovery` neither rebuilds nor re-extracts",
            f"rebuilt {second['second_run_rebuilt'] or 'nothing'}, "
            f"re-extracted {second['second_run_extracted'] or 'nothing'}",
            not second["second_run_rebuilt"] and not second["second_run_extracted"],
        ),
    ]
    return found + [{"target": t, "measured": m, "holds": bool(h)} for t, m, h in rows]


def write_doc(markdown: str) -> None:
    """Put the table between the markers of docs/performance.md (the prose around it stays)."""
    block = f"{TABLE_START}\n{markdown}\n{TABLE_END}"
    if DOC.is_file():
        text = DOC.read_text()
        if TABLE_START in text and TABLE_END in text:
            head, rest = text.split(TABLE_START, 1)
            text = head + block + rest.split(TABLE_END, 1)[1]
        else:
            text = text.rstrip() + "\n\n" + block + "\n"
    else:
        text = f"# Performance\n\n{block}\n"
    DOC.write_text(text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python benchmarks/run.py", description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="rounds of the timed variants (default 5)")
    parser.add_argument(
        "--cpu", type=int, default=max(os.sched_getaffinity(0)), help="the CPU to pin to (default: the last)"
    )
    parser.add_argument("--memory-repeats", type=int, default=3, help="runs per memory figure (default 3)")
    parser.add_argument("--no-write", action="store_true", help="print only; leave results.json and the doc")
    args = parser.parse_args(argv)
    results = measure(args.repeats, args.memory_repeats, args.cpu)
    markdown = table(results)
    if not args.no_write:
        RESULTS.write_text(json.dumps(results, indent=2) + "\n")
        write_doc(markdown)
    print(markdown)
    return 0 if all(t["holds"] for t in results["targets"]) else 1


if __name__ == "__main__":
    sys.exit(main())
