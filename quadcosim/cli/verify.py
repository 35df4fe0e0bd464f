"""`quadcosim verify` and `quadcosim report`: the co-simulation against the reference solution.

`cmd_verify(args)` and `cmd_report(args)` return the exit status: 0, or 1 when a co-simulation
failed (one line on stderr). User mistakes raise UserError, as everywhere.
"""

from __future__ import annotations

import argparse
import sys

from .options import add_quiet, out_folder, positive


def cmd_verify(args) -> int:
    from ..orchestrator.errors import RunError
    from ..verification.verify import tables, verify, write

    out = out_folder(args.out)  # before the runs
    if args.tolerance is not None:
        return _verify_tolerance(args, out)
    try:
        coupling = args.coupling or "constant"
        result = verify(args.scenario, stop=args.stop, coupling=coupling, feedthrough=args.feedthrough)
    except RunError as error:
        print(f"quadcosim: verify failed: {error}", file=sys.stderr)
        return 1
    print(tables(result))
    json_path, png = write(result, out)
    print(f"\nresults: {json_path}, {png}")
    return 0


def _verify_tolerance(args, out) -> int:
    """`verify --tolerance`: each master's run with the step chosen, against the reference; exit 1
    when a run failed or its attitude error is over twice the tolerance."""
    from ..orchestrator.errors import RunError
    from ..verification.tolerance import tolerance_table, verify_tolerance, write_tolerance

    try:
        how = dict(stop=args.stop, coupling=args.coupling, feedthrough=args.feedthrough)
        scenario, runs = verify_tolerance(args.scenario, args.tolerance, **how)
    except RunError as error:
        print(f"quadcosim: verify failed: {error}", file=sys.stderr)
        return 1
    print(tolerance_table(scenario, args.tolerance, runs))
    print(f"\nresults: {write_tolerance(scenario, args.tolerance, runs, out)}")
    return 0 if all(r.within(args.tolerance) for r in runs) else 1


def cmd_report(args) -> int:
    from ..verification.report import write_report

    markdown = write_report(out_folder(args.out), log=lambda line: print(line, file=sys.stderr))
    print(f"wrote {markdown} and its figures in {args.out}")
    return 0


def add_verify_parser(subparsers) -> argparse.ArgumentParser:
    """`verify NAME [--out DIR] [--stop T] [--coupling constant|derivatives] [--feedthrough lag|resolve]
    [--tolerance TOL]`."""
    p = subparsers.add_parser(
        "verify", help="a scenario co-simulated against the monolithic reference, with its convergence"
    )
    p.add_argument("scenario", metavar="NAME-or-FILE", help="a built-in scenario or a scenario file (.toml)")
    p.add_argument(
        "--out", default="results", help="folder for NAME-verify.json and NAME-verify.png (default results)"
    )
    p.add_argument("--stop", type=positive, help="stop time [s] (default: the scenario's)")
    p.add_argument(
        "--coupling",
        choices=("constant", "derivatives"),
        help="how the co-simulations pass values: held over each step, or as ramps where both FMUs "
        "can (docs/orchestrator.md, couplings; default: constant, derivatives with --tolerance)",
    )
    p.add_argument(
        "--feedthrough",
        choices=("lag", "resolve"),
        help="how the Jacobi runs treat direct feedthrough: seen one step late, or resolved at each "
        "communication point (docs/orchestrator.md; gauss-seidel always resolves; default: the "
        "scenario's, else lag)",
    )
    p.add_argument(
        "--tolerance",
        type=positive,
        metavar="TOL",
        help="run each master once with its step chosen for TOL (ramps where both FMUs can) and judge "
        "its attitude error within 2 TOL, instead of the convergence study (default: none)",
    )
    add_quiet(p)
    return p


def add_report_parser(subparsers) -> argparse.ArgumentParser:
    """`report [--out DIR]`: DIR.md and the figures in DIR/."""
    p = subparsers.add_parser("report", help="regenerate the reproduction report and its figures")
    p.add_argument(
        "--out",
        default="docs/reproduction",
        help="folder of the figures; the report is DIR.md beside it (default docs/reproduction)",
    )
    return p
