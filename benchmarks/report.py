"""The benchmark's results as Markdown tables (printed, and put into docs/performance.md)."""

from __future__ import annotations

TABLE_START = "<!-- benchmark table: written by python benchmarks/run.py -->"
TABLE_END = "<!-- end of benchmark table -->"


SHORT = {
    "a_gauss_seidel": "(a) Gauss-Seidel",
    "a_jacobi": "(a) Jacobi",
    "a_gauss_seidel_python": "(a) Python path",
    "e_native_propulsion": "(e) native propulsion",
}
COMPARED = {"a_gauss_seidel": "(a)", "a_jacobi": "(a) Jacobi"}


def _rows(header: tuple[str, ...], rows: list[tuple]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]


def _difference(value: float | None, against: str) -> str:
    if value is None:
        return "not read"
    return f"identical to {COMPARED[against]}" if value == 0.0 else f"{value:.1e} from {COMPARED[against]}"


def table(results: dict) -> str:
    """Timings, per FMU, the body's doStep, memory, the second run, and the targets."""
    w = results["workload"]
    variants = results["variants"]
    a = variants["a_gauss_seidel"]["us_per_step"]
    load = results["load_average_before_after"]
    lines = [
        f"Workload: {w['scenario']}, {w['stop_s']:g} s at {w['step_s'] * 1e3:g} ms ({w['steps']:,} steps); "
        f"best of {results['repeats']} rounds, pinned to CPU {results['pinned_to_cpu']}; load average "
        f"{load[0]:.1f} before, {load[1]:.1f} after; {results['versions']['cpus']} CPUs, "
        f"commit {results['versions']['commit']}.",
        "",
    ]
    rows = []
    for entry in variants.values():
        rows.append(
            (
                entry["description"],
                f"{entry['us_per_step']:.1f}",
                f"{entry['us_per_step'] / a:.2f}",
                f"{entry['wall_us_per_step']:.1f}",
                _difference(entry["end_state_difference"], entry["compared_with"]),
            )
        )
    header = ("variant", "CPU us per step", "x (a) Gauss-Seidel", "wall us per step", "end state")
    lines += _rows(header, rows)
    run = variants["a_gauss_seidel"].get("run_best_s")
    if run is not None:
        lines += [
            "",
            f"The whole (a) Gauss-Seidel run, from loading the FMUs to the files written: {run:.3f} s.",
        ]
    per_fmu = results["per_fmu_us_per_step"]
    names = list(per_fmu)
    rows = [(i, *(f"{per_fmu[n][i]:.1f}" for n in names)) for i in per_fmu[names[0]]]
    rows.append(("the loop", *(f"{variants[n]['wall_us_per_step']:.1f}" for n in names)))
    header = tuple(SHORT.get(n, n) for n in names)
    lines += [""] + _rows(("inside the FMU calls [wall us per step]", *header), rows)
    own = a - variants["c_fmi_floor_c"]["us_per_step"]
    lines += ["", f"The master's own work, (a) Gauss-Seidel - (c) from C: {own:.1f} us CPU per step."]
    calls = results["fmi_calls_of_a_step"]
    lines += [""] + _rows(
        ("the FMI calls of one step, in order", "values", "median us from C", "from Python (ctypes)"),
        [
            (
                f"{c['instance']} {c['call']}",
                c["values"] or "",
                f"{c['median_c_us']:.1f}",
                f"{c['median_us']:.1f}",
            )
            for c in calls
        ]
        + [
            (
                "all twelve",
                "",
                f"{sum(c['median_c_us'] for c in calls):.1f}",
                f"{sum(c['median_us'] for c in calls):.1f}",
            )
        ],
    )
    fmus = results["fmus_against_components"]
    lines += [""] + _rows(
        ("one step of each FMU [us]", "quadcosim/components/", "its doStep from C", "x",
         "all its calls from C", "x"),
        [
            (
                name,
                f"{f['components_us']:.1f}",
                f"{f['do_step_us']:.1f}",
                f"{f['do_step_ratio']:.2f}",
                f"{f['calls_us']:.1f}",
                f"{f['calls_ratio']:.2f}",
            )
            for name, f in fmus.items()
        ],
    )
    profiled = results["profile_of_a"]
    total = profiled["total_us_per_step"]
    lines += [""] + _rows(
        ("(a) under cProfile: self time by origin", "share"),
        [(where, f"{us / total:.0%}") for where, us in profiled["by_origin_us_per_step"].items()],
    )
    body = results["body_do_step"]
    lines += [""] + _rows(
        ("rigid body, one 1 ms step", "us per call"),
        [
            ("quadcosim/components/ RigidBody.advance", f"{body['components_us']:.1f}"),
            ("slave's advance (+ the 16 outputs), no FMI", f"{body['slave_advance_us']:.1f}"),
            ("SlaveBase.do_step (+ checks, snapshot), no FMI", f"{body['slave_do_step_us']:.1f}"),
            ("fmi2DoStep through ctypes", f"{body['fmi_do_step_us']:.1f}"),
            ("fmi2DoStep from C (the GIL held, as our kernel calls it)", f"{body['fmi_do_step_c_us']:.1f}"),
            (
                "fmi2SetReal, the 4 inputs (the slave's set_real alone)",
                f"{body['fmi_set_real_4_us']:.1f} ({body['slave_set_real_4_us']:.1f})",
            ),
            (
                "fmi2GetReal, the 16 outputs (the slave's get_real alone)",
                f"{body['fmi_get_real_16_us']:.1f} ({body['slave_get_real_16_us']:.1f})",
            ),
        ]
        + (
            [
                (
                    "fmi2GetReal of 4 values on the native C FMU: ctypes alone",
                    f"{body['native_fmi_get_real_4_us']:.1f}",
                )
            ]
            if "native_fmi_get_real_4_us" in body
            else []
        ),
    )
    around = results["around_the_loop"]
    run, idle, sweep = around["run"]["best"], around["idle"], around["sweep"]["best"]
    lines += [""] + _rows(
        ("around the loop (best round)", "s", "against", "s", "x"),
        [
            (
                "`quadcosim run hover-recovery --no-plot`, wall",
                f"{run['process_s']:.3f}",
                "its loop",
                f"{run['loop_s']:.3f}",
                f"{run['ratio']:.2f}",
            ),
            (
                "`quadcosim scenarios`, CPU",
                f"{idle['scenarios_s']:.3f}",
                '`python -c "import fmpy"`',
                f"{idle['import_fmpy_s']:.3f}",
                f"{idle['ratio']:.2f}",
            ),
            (
                "64-run sweep, 2 workers, wall",
                f"{sweep['wall_s']:.2f}",
                "sum of its loops / 2",
                f"{sweep['loops_s'] / 2:.2f}",
                f"{sweep['ratio']:.2f}",
            ),
        ],
    )
    memory = results["memory"]
    lines += [""] + _rows(
        ("`quadcosim run hover-recovery`", "peak RSS [MB]", "before the run [MB]"),
        [(f"--stop {k[:-1]}", f"{m['peak_mb']:.0f}", f"{m['before_run_mb']:.0f}") for k, m in memory.items()],
    )
    second = results["second_run"]
    lines += [
        "",
        f"Second run: first `quadcosim run` {second['first_run_s']:.1f} s (built "
        f"{len(second['first_run_built'])} FMUs, extracted {len(second['first_run_extracted'])}), "
        f"second {second['second_run_s']:.1f} s (rebuilt {second['second_run_rebuilt'] or 'nothing'}, "
        f"re-extracted {second['second_run_extracted'] or 'nothing'}).",
        "",
    ]
    lines += _rows(
        ("target", "measured", "holds"),
        [(t["target"], t["measured"], "yes" if t["holds"] else "**no**") for t in results["targets"]],
    )
    return "\n".join(lines)
