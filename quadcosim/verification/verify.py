"""`quadcosim verify`: a scenario co-simulated and monolithic, state by state, and its convergence.

The co-simulation runs through the orchestrator (FMUs, a fixed-step master); the reference is
`verification.reference.solve_reference` on the same time grid, from the same start values and
events (those `orchestrator.run.prepare` computes, trim included). The result holds the maximum
error of every state at the scenario's step for each master, the maximum error of each group of
states at every step of `steps` with the observed order, and the error histories for a figure.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from quadcosim.orchestrator.errors import RunError, UserError
from quadcosim.orchestrator.results.result import Result
from quadcosim.orchestrator.runs.prepare import Prepared, RunOptions, load_system, prepare
from quadcosim.orchestrator.runs.run import execute
from quadcosim.orchestrator.runs.scenario import Scenario, load_scenario
from quadcosim.quadrotor import QUADROTOR

from .convergence import STATES, fitted_order, max_errors, observed_orders
from .reference import SettingError, solve_reference

MASTERS = ("gauss-seidel", "jacobi")
#: Communication steps of the convergence study [s].
STEPS = (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)
#: Groups of STATES (with their unit) that the convergence table reports one error for.
GROUPS = {
    "attitude [rad]": ("body.phi", "body.theta", "body.psi"),
    "position [m]": ("body.x", "body.y", "body.z"),
    "velocity [m/s]": ("body.vx", "body.vy", "body.vz"),
    "body rates [rad/s]": ("body.p", "body.q", "body.r"),
    "rotor speeds [rad/s]": tuple(f"propulsion.w{i}" for i in range(1, 5)),
}
#: A run "ends on the reference" when its rotor speeds end within END_TOLERANCE [rad/s] of the
#: reference's. Runs that follow the reference end within 1e-4 rad/s; a run caught in a limit
#: cycle at the voltage clamps (an unstable coupling) ends tens of rad/s off: it has no order.
AT_STOP = "rotor speeds [rad/s]"
END_TOLERANCE = 1e-3


def reference_inputs(prepared: Prepared) -> tuple[dict, list]:
    """The flat start values and the (time, {name: value}) events of a prepared run; UserError
    for a run with input tables, which the reference solution does not take."""
    if prepared.inputs:
        raise UserError(
            f"{prepared.scenario.path}: its input table {prepared.inputs[0].source} has no counterpart in "
            "the reference solution: verify runs without input tables"
        )
    settings = {str(end): value for end, value in prepared.start_values.items()}
    by_time: dict[float, dict] = {}
    for event in prepared.events:
        by_time.setdefault(event.time, {})[str(event.target)] = event.value
    return settings, sorted(by_time.items())


@dataclass
class Run:
    """A co-simulation and what it was prepared from."""

    prepared: Prepared
    result: Result

    @property
    def columns(self) -> dict[str, np.ndarray]:
        """`time` and every recorded output."""
        return {"time": self.result.time, **self.result.columns}


def cosimulate(
    scenario: Scenario,
    master: str,
    step: float | None = None,
    stop: float | None = None,
    checked=None,
    coupling: str | None = None,
    feedthrough: str | None = None,
    tolerance: float | None = None,
) -> Run:
    """One co-simulation, in memory; RunError when it did not complete. `feedthrough` is that of a
    Jacobi master (the others always resolve it); with a tolerance its step is chosen. `coupling`
    None is the run's own choice, as for `quadcosim run`: derivatives with a tolerance, else
    constant."""
    feedthrough = feedthrough if master == "jacobi" else None
    options = RunOptions(
        step=step, stop=stop, master=master, coupling=coupling, feedthrough=feedthrough, tolerance=tolerance
    )
    prepared = prepare(scenario, options, checked, QUADROTOR)
    result = execute(prepared)
    if not result.complete:
        raise RunError(f"{scenario.name} ({master}, h = {prepared.step:g} s): {result.error}")
    return Run(prepared, result)


def reference_for(
    prepared: Prepared, time, changes: dict | None = None, variant=None
) -> dict[str, np.ndarray]:
    """The monolithic solution on `time` [s], with `time` as a column; UserError when beyond the reference.

    `changes` are settings over the prepared start values; `variant` goes to solve_reference.
    """
    settings, events = reference_inputs(prepared)
    settings.update(changes or {})
    try:
        columns = solve_reference(settings, time, events, variant=variant)
    except (SettingError, ValueError) as error:
        raise UserError(f"{prepared.scenario.name}: the reference cannot model it: {error}") from None
    return {"time": np.asarray(time, dtype=float), **columns}


def group_errors(errors: dict[str, float]) -> dict[str, float]:
    """Largest error within each of GROUPS."""
    return {group: max(errors[name] for name in names) for group, names in GROUPS.items()}


@dataclass
class Verification:
    """A scenario against the reference: errors at its step, and the convergence over `steps`."""

    scenario: str
    description: str
    stop: float
    step: float  # the scenario's communication step [s]
    masters: tuple[str, ...]
    steps: tuple[float, ...]
    errors: dict[str, dict[str, float]]  # master -> state -> max error at `step`
    convergence: dict[str, list[dict[str, float]]]  # master -> per step: state -> max error
    final: dict[str, list[dict[str, float]]]  # master -> per step: state -> |error| at the stop time
    #: master -> the recorded columns of its run at `step`
    columns: dict[str, dict[str, np.ndarray]] = field(repr=False, default_factory=dict)
    reference: dict[str, np.ndarray] = field(repr=False, default_factory=dict)  # on the grid of `step`
    #: how the co-simulations passed values (quadcosim/orchestrator/engine/algorithm.py)
    coupling: str = "constant"
    #: how the Jacobi runs treated direct feedthrough (quadcosim/orchestrator/engine/algorithm.py)
    feedthrough: str = "lag"

    @property
    def time(self) -> np.ndarray:
        return self.reference["time"]

    def history(self, master: str, name: str) -> np.ndarray:
        """Co-simulation minus reference of state `name` at `step` [SI]."""
        return self.columns[master][name] - self.reference[name]

    def group_convergence(self, master: str) -> dict[str, list[float]]:
        """Group -> its error at each step of `steps`."""
        per_step = [group_errors(e) for e in self.convergence[master]]
        return {group: [e[group] for e in per_step] for group in GROUPS}

    def ends_on_reference(self, master: str) -> list[bool]:
        """Per step: did the run end on the reference (AT_STOP within END_TOLERANCE)?"""
        return [group_errors(final)[AT_STOP] < END_TOLERANCE for final in self.final[master]]

    def orders(self, master: str) -> dict[str, dict]:
        """Group -> orders: "successive" between successive steps, "fitted" by least squares over
        every step, "fitted_ended" over the steps whose runs end on the reference."""
        ended = self.ends_on_reference(master)
        result = {}
        for group, errors in self.group_convergence(master).items():
            kept = [(h, e) for h, e, ok in zip(self.steps, errors, ended) if ok]
            result[group] = {
                "successive": observed_orders(self.steps, errors),
                "fitted": fitted_order(self.steps, errors),
                "fitted_ended": fitted_order(*zip(*kept)) if len(kept) >= 2 else float("nan"),
            }
        return result

    def as_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "description": self.description,
            "reference": "verification.reference: the closed loop as one ODE, scipy DOP853, rtol 1e-10",
            "stop_time": self.stop,
            "step": self.step,
            "coupling": self.coupling,
            "feedthrough": self.feedthrough,
            "max_errors": self.errors,
            "convergence": {
                master: {
                    "steps": list(self.steps),
                    "max_errors": self.convergence[master],
                    "group_errors": self.group_convergence(master),
                    "final_errors": self.final[master],
                    "orders": self.orders(master),
                }
                for master in self.masters
            },
        }


def verify(
    name: str | Path,
    masters=MASTERS,
    steps=STEPS,
    stop: float | None = None,
    step: float | None = None,
    coupling: str = "constant",
    feedthrough: str | None = None,
) -> Verification:
    """Run scenario `name` with each master at every step (and at its own step) against the reference,
    values crossing the connections as `coupling` says, the Jacobi master treating direct
    feedthrough as `feedthrough` says (None: the scenario's, else lag)."""
    scenario = load_scenario(name, QUADROTOR)
    step = scenario.step if step is None else step
    checked = load_system(RunOptions(), QUADROTOR, scenario)
    grid = sorted(set(steps) | {step}, reverse=True)
    references: dict[float, dict] = {}
    errors, convergence, final, runs = {}, {}, {}, {}
    jacobi = feedthrough or scenario.feedthrough or "lag"
    for master in masters:
        by_step, at_stop = {}, {}
        for h in grid:
            run = cosimulate(scenario, master, h, stop, checked, coupling, feedthrough)
            if h not in references:
                references[h] = reference_for(run.prepared, run.columns["time"])
            by_step[h] = max_errors(run.columns, references[h])
            at_stop[h] = {n: float(abs(run.columns[n][-1] - references[h][n][-1])) for n in STATES}
            if h == step:
                runs[master] = run.columns
        errors[master] = by_step[step]
        convergence[master] = [by_step[h] for h in steps]
        final[master] = [at_stop[h] for h in steps]
    reference = references[step]
    return Verification(
        scenario.name,
        scenario.description,
        float(reference["time"][-1]),
        step,
        tuple(masters),
        tuple(steps),
        errors,
        convergence,
        final,
        runs,
        reference,
        coupling,
        jacobi,
    )


def _order(value) -> str:
    return "" if value is None or not np.isfinite(value) else f"{value:.3f}"


def markdown_table(header: list[str], rows: list[list[str]], left: int = 1) -> str:
    """A GitHub pipe table: the first `left` columns left-aligned, the others right (plain text too)."""
    widths = [max(len(str(c)) for c in column) for column in zip(header, *rows)]

    def line(cells) -> str:
        return (
            "| "
            + " | ".join(
                f"{c:<{w}}" if k < left else f"{c:>{w}}" for k, (c, w) in enumerate(zip(cells, widths))
            )
            + " |"
        )

    rule = (
        "|"
        + "|".join(":" + "-" * (w + 1) if k < left else "-" * (w + 1) + ":" for k, w in enumerate(widths))
        + "|"
    )
    return "\n".join([line(header), rule] + [line(r) for r in rows])


def error_table(v: Verification) -> str:
    """Maximum error of every state at the scenario's step, one column per master."""
    rows = [[f"`{name}`"] + [f"{v.errors[m][name]:.3e}" for m in v.masters] for name in STATES]
    return markdown_table(["state"] + list(v.masters), rows)


def convergence_table(v: Verification, master: str) -> str:
    """Group errors at every step with the observed orders, and AT_STOP's error at the stop time; then
    the order fitted over all steps and over the steps whose runs end on the reference."""
    groups = v.group_convergence(master)
    orders = v.orders(master)
    header = ["h [ms]"] + [c for g in GROUPS for c in (g, "order")] + [f"{AT_STOP.split(' [')[0]} at stop"]
    rows = [
        [f"{h * 1e3:g}"]
        + [c for g in GROUPS for c in (f"{groups[g][k]:.3e}", _order(orders[g]["successive"][k]))]
        + [f"{group_errors(v.final[master][k])[AT_STOP]:.1e}"]
        for k, h in enumerate(v.steps)
    ]
    for label, key in (("fitted, all", "fitted"), ("fitted, ended", "fitted_ended")):
        rows.append([label] + [c for g in GROUPS for c in ("", _order(orders[g][key]))] + [""])
    return markdown_table(header, rows)


def tables(v: Verification) -> str:
    """Everything `quadcosim verify` prints."""
    parts = [
        f"{v.scenario}: {v.description}",
        f"Maximum error against the reference over 0..{v.stop:g} s at h = {v.step * 1e3:g} ms",
        error_table(v),
    ]
    for m in v.masters:
        how = f" (feedthrough {v.feedthrough})" if m == "jacobi" else ""
        parts += [f"Convergence, {m}{how}: maximum error over 0..{v.stop:g} s", convergence_table(v, m)]
    return "\n\n".join(parts)


def _envelope(t: np.ndarray, e: np.ndarray, points: int = 400):
    """(t, max |e|) over `points` bins, so that a long noisy history plots small and keeps its peaks."""
    e = np.abs(e)
    if len(e) <= 2 * points:
        return t, e
    starts = np.linspace(0, len(e), points, endpoint=False).astype(int)
    return t[starts], np.maximum.reduceat(e, starts)


#: Groups the error figure draws in degrees, as the run's figure draws the attitude.
IN_DEGREES = {"attitude [rad]": "attitude [deg]", "body rates [rad/s]": "body rates [deg/s]"}


def plot_errors(v: Verification, path: Path, dpi: int = 80):
    """|co-simulation - reference| against time at the scenario's step, one panel per group
    (angles in degrees, like the run's figure), each master in its line style. An error that is
    exactly zero has no logarithm: the curve has a gap there, and the figure says so. Returns the
    matplotlib Figure."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    fig = Figure(figsize=(11, 8.4), layout="constrained")
    axes = fig.subplots(3, 2)
    styles = dict(zip(v.masters, ("-", (0, (4, 2)), ":")))
    gaps = False
    for ax, (group, names) in zip(axes.flat, GROUPS.items()):
        label = IN_DEGREES.get(group, group)
        scale = 180.0 / np.pi if group in IN_DEGREES else 1.0
        for k, name in enumerate(names):
            for master in v.masters:
                t, error = _envelope(v.time, v.history(master, name))
                gaps |= bool(np.any(error == 0))
                ax.semilogy(
                    t,
                    np.where(error > 0, error * scale, np.nan),  # exact zeros: gaps, not a floor
                    linestyle=styles[master],
                    color=f"C{k}",
                    linewidth=0.9,
                )
        title, unit = label.split(" [")
        ax.set_title(title, loc="left", fontsize="medium")
        ax.set_ylabel(f"|error| [{unit}")
        ax.set_xlabel("time [s]")
        ax.grid(True, which="both", alpha=0.3)
        states = [Line2D([], [], color=f"C{k}", label=name.split(".")[1]) for k, name in enumerate(names)]
        ax.legend(
            handles=states, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small", frameon=False
        )
    key = axes.flat[-1]
    key.axis("off")
    key.legend(
        handles=[Line2D([], [], color="0.2", linestyle=styles[m], label=m) for m in v.masters],
        loc="center",
        title="master",
        frameon=False,
    )
    fig.suptitle(f"{v.scenario}: |co-simulation \u2212 reference|, h = {v.step * 1e3:g} ms")
    if gaps:
        key.text(0.5, 0.1, "a gap in a curve: the error is exactly 0 there", ha="center", fontsize="small")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return fig


def _finite(value):
    """The document with every NaN or infinity as null (JSON has neither)."""
    if isinstance(value, dict):
        return {k: _finite(x) for k, x in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(x) for x in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def write(v: Verification, out_dir: Path) -> tuple[Path, Path]:
    """DIR/NAME-verify.json and DIR/NAME-verify.png."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    json_path, png = out_dir / f"{v.scenario}-verify.json", out_dir / f"{v.scenario}-verify.png"
    json_path.write_text(json.dumps(_finite(v.as_dict()), indent=2, allow_nan=False) + "\n")
    plot_errors(v, png)
    return json_path, png
