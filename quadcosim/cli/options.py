"""What the subcommands share: the parser, the options of a run, their checks, the progress bar."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..orchestrator.errors import UserError

if TYPE_CHECKING:  # imported by run_options: a command that runs nothing need not load the master
    from ..orchestrator.runs.prepare import RunOptions


class Parser(argparse.ArgumentParser):
    """An argument parser whose mistakes are one line and exit status 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def pair(text: str, what: str) -> tuple[str, str]:
    """`KEY=VALUE` of option `what` as (key, value); UserError naming the option otherwise."""
    key, eq, value = text.partition("=")
    if not eq or not key or not value:
        raise UserError(
            f"{what} {text!r}: expected {what.upper().lstrip('-').replace('-', '_')}=VALUE form "
            f"(e.g. {'controller.Kp1=0.3' if what == '--set' else 'body=Other.fmu'})"
        )
    return key.strip(), value.strip()


def number(text: str) -> float:
    """An argparse type: a finite number (`nan` is not a number, `inf` is not finite)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if math.isnan(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number")
    if math.isinf(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


def positive(text: str) -> float:
    """An argparse type: a finite number > 0."""
    value = number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def add_run_options(p: argparse.ArgumentParser) -> None:
    """The options of `quadcosim run` (also taken by `check` and `sweep`)."""
    p.add_argument(
        "--out", default="results", help="folder for NAME.csv, NAME.json, NAME.png (default results)"
    )
    p.add_argument("--step", type=positive, help="communication step [s] (default: the scenario's)")
    p.add_argument("--stop", type=positive, help="stop time [s] (default: the scenario's)")
    p.add_argument(
        "--master",
        choices=("gauss-seidel", "jacobi", "adaptive"),
        help="master algorithm (default: the scenario's, gauss-seidel unless it names one)",
    )
    p.add_argument(
        "--coupling",
        choices=("constant", "derivatives"),
        default=None,
        help="how values cross the connections: held over each step, or as ramps with their "
        "derivatives where both FMUs can, gauss-seidel and jacobi only (default: constant; "
        "derivatives with --tolerance)",
    )
    add_tolerance(p)
    p.add_argument(
        "--feedthrough",
        choices=("lag", "resolve"),
        help="how --master jacobi treats an output that depends directly on an input: read after "
        "its step, seen one step late (lag, as libcosim and Ecos), or after its inputs are set at "
        "each communication point, before any step (resolve); gauss-seidel and adaptive always "
        "resolve (default: the scenario's, else lag)",
    )
    p.add_argument(
        "--system",
        help="a TOML system file or SSP 1.0 archive to run on; without a scenario it runs alone, from "
        "its DefaultExperiment (default: the scenario's, else the built-in)",
    )
    p.add_argument(
        "--replace",
        action="append",
        default=[],
        metavar="INSTANCE=FILE.fmu",
        help="run another FMU as INSTANCE (repeatable; default: none)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="INSTANCE.VAR=VALUE",
        help="a start or parameter value, SI units, as in [parameters] (repeatable; default: none)",
    )
    p.add_argument(
        "--input",
        action="append",
        default=[],
        metavar="FILE.csv",
        help="drive inputs from a table: time [s], then a column per INSTANCE.VAR (optionally 'NAME "
        "[unit]'), Reals interpolated, other types as steps (repeatable; default: the scenario's)",
    )
    p.add_argument(
        "--multiple",
        action="append",
        default=[],
        metavar="INSTANCE=M",
        help="INSTANCE steps every M-th communication step (repeatable; default: the scenario's, else 1)",
    )
    p.add_argument(
        "--record",
        action="append",
        default=[],
        metavar="PATTERN",
        help="record only the outputs INSTANCE.VAR matching this glob, e.g. 'body.*' (repeatable; "
        "default: every output; with --3d what the view draws is recorded too; the checks are judged at "
        "every step whatever is recorded)",
    )
    p.add_argument(
        "--output-interval",
        type=positive,
        metavar="S",
        help="record only every S seconds (default: every communication point)",
    )
    p.add_argument(
        "--real-time",
        type=positive,
        nargs="?",
        const=1.0,
        metavar="FACTOR",
        help="pace the run against the wall clock, FACTOR simulated seconds a second (default 1)",
    )
    p.add_argument(
        "--isolate",
        action="append",
        default=[],
        metavar="INSTANCE|all",
        help="run INSTANCE's FMU (or every FMU) in a process of its own, so that a crash in it ends "
        "the run with what was computed (repeatable; default: none, but a foreign FMU whose binary "
        "fails a load check)",
    )
    p.add_argument("--parquet", action="store_true", help="also write NAME.parquet (needs pyarrow)")
    p.add_argument("--no-plot", action="store_true", help="do not write the PNG figure")
    add_quiet(p)


def add_tolerance(p: argparse.ArgumentParser) -> None:
    """--tolerance, --min-step, --max-step: the step chosen by the coupling defect (`run`, `check`,
    `sweep`, `verify`)."""
    p.add_argument(
        "--tolerance",
        type=positive,
        metavar="TOL",
        help="choose each macro step so that every connection's scaled coupling defect stays within "
        "TOL, with ramps where both FMUs can; gauss-seidel and jacobi (default: the scenario's, else a "
        "fixed step)",
    )
    p.add_argument(
        "--min-step",
        type=positive,
        metavar="S",
        help="the smallest step with --tolerance [s] (default: the scenario's, else --step / 1000)",
    )
    p.add_argument(
        "--max-step",
        type=positive,
        metavar="S",
        help="the largest step with --tolerance [s] (default: the scenario's, else 10 --step)",
    )


def add_quiet(p: argparse.ArgumentParser) -> None:
    """--quiet, of the commands that prepare runs (their warnings: quadcosim/cli/__init__.py)."""
    p.add_argument(
        "--quiet",
        action="store_true",
        help="print no warnings on stderr, errors only (a run's summary and JSON still list them)",
    )


def run_options(args, progress=None) -> RunOptions:
    """The RunOptions of the parsed options of `add_run_options`."""
    from ..orchestrator.runs.prepare import RunOptions

    multiples = {}
    for text in args.multiple:
        name, value = pair(text, "--multiple")
        if not value.isdigit() or int(value) < 1:
            raise UserError(f"--multiple {text}: the multiple must be a whole number >= 1")
        multiples[name] = int(value)
    return RunOptions(
        step=args.step,
        stop=args.stop,
        master=args.master,
        coupling=args.coupling,
        feedthrough=args.feedthrough,
        estimate_error=getattr(args, "estimate_error", False),  # `run` only
        system=Path(args.system) if args.system else None,
        replace=replacements(args),
        overrides=dict(pair(t, "--set") for t in args.set),
        multiples=multiples,
        progress=progress,
        record=tuple(args.record),
        output_interval=args.output_interval,
        real_time=args.real_time,
        isolate=tuple(args.isolate),
        inputs=tuple(Path(text) for text in args.input),
        tolerance=args.tolerance,
        min_step=args.min_step,
        max_step=args.max_step,
    )


def replacements(args) -> dict[str, Path]:
    """The `--replace INSTANCE=FILE.fmu` options as instance -> FMU file."""
    return {k: Path(v) for k, v in (pair(t, "--replace") for t in args.replace)}


def out_folder(text: str) -> Path:
    """The --out folder, created; UserError when it cannot be made or written."""
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: is a file, not a folder; give a folder (it is made if missing)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UserError(f"--out {out}: cannot create the folder ({error.strerror or error})") from None
    if not os.access(out, os.W_OK):
        raise UserError(f"--out {out}: the folder is not writable")
    return out


def progress_bar():
    """(a tqdm bar, its report(fraction) function) on a terminal; (None, None) when stderr is not one."""
    if not sys.stderr.isatty():
        return None, None
    from tqdm import tqdm

    bar = tqdm(total=1000, unit="‰", leave=False, bar_format="{l_bar}{bar}| {elapsed}<{remaining}")

    def report(fraction: float) -> None:
        bar.update(int(fraction * 1000) - bar.n)

    return bar, report
