"""`quadcosim verify`: a scenario co-simulated and monolithic, state by state, and its convergence.

The co-simulation runs through the orchestrator (FMUs, a fixed-step master); the reference is
`verification.reference.solve_reference` on the same time grid, from the same start values and
events (those `orchestrator.run.prepare` computes, trim included). The result holds the maximum
error of every state at the scenario's step for each master, the maximum error of each group of
states at every step of `steps` with the observed order, and the error histories for a figure.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orchestrator.errors import RunError, UserError
from orchestrator.run import Prepared, RunOptions, load_system, run_scenario
from orchestrator.scenario import Scenario, load_scenario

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


def reference_inputs(prepared: Prepared) -> tuple[dict, list]:
    """The flat start values and the (time, {name: value}) events of a prepared run."""
    settings = {str(end): value for end, value in prepared.start_values.items()}
    by_time: dict[float, dict] = {}
    for event in prepared.events:
        by_time.setdefault(event.time, {})[str(event.target)] = event.value
    return settings, sorted(by_time.items())


def cosimulate(scenario: Scenario, master: str, step: float, stop: float | None, checked=None):
    """(prepared run, recorded columns) of one co-simulation; RunError when it did not complete."""
    with tempfile.TemporaryDirectory() as tmp:
        options = RunOptions(out_dir=Path(tmp), step=step, stop=stop, master=master, plot=False)
        report = run_scenario(scenario, options, checked)
    if not report.outcome.complete:
        raise RunError(f"{scenario.name} ({master}, h = {step:g} s): {report.outcome.error}")
    return report.prepared, report.columns


def reference_for(prepared: Prepared, time) -> dict[str, np.ndarray]:
    """The monolithic solution on `time` [s]; UserError when the scenario is beyond the reference."""
    settings, events = reference_inputs(prepared)
    try:
        return solve_reference(settings, time, events)
    except (SettingError, ValueError) as error:
        raise UserError(f"{prepared.scenario.name}: the reference cannot model it: {error}") from None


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
    time: np.ndarray = field(repr=False, default=None)  # grid of `step`
    histories: dict[str, dict[str, np.ndarray]] = field(repr=False, default_factory=dict)

    def group_convergence(self, master: str) -> dict[str, list[float]]:
        """Group -> its error at each step of `steps`."""
        per_step = [group_errors(e) for e in self.convergence[master]]
        return {group: [e[group] for e in per_step] for group in GROUPS}

    def orders(self, master: str) -> dict[str, dict]:
        """Group -> {"successive": orders between successive steps, "fitted": least-squares order}."""
        return {
            group: {
                "successive": observed_orders(self.steps, errors),
                "fitted": fitted_order(self.steps, errors),
            }
            for group, errors in self.group_convergence(master).items()
        }

    def as_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "description": self.description,
            "reference": "verification.reference: the closed loop as one ODE, scipy DOP853, rtol 1e-10",
            "stop_time": self.stop,
            "step": self.step,
            "max_errors": self.errors,
            "convergence": {
                master: {
                    "steps": list(self.steps),
                    "max_errors": self.convergence[master],
                    "group_errors": self.group_convergence(master),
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
) -> Verification:
    """Run scenario `name` with each master at every step (and at its own step) against the reference."""
    scenario = load_scenario(name)
    step = scenario.step if step is None else step
    checked = load_system(RunOptions())
    grid = sorted(set(steps) | {step}, reverse=True)
    references: dict[float, dict] = {}
    errors, convergence, histories = {}, {}, {}
    time = None
    for master in masters:
        by_step = {}
        for h in grid:
            prepared, columns = cosimulate(scenario, master, h, stop, checked)
            if h not in references:
                references[h] = reference_for(prepared, columns["time"])
            reference = references[h]
            by_step[h] = max_errors(columns, reference)
            if h == step:
                time = columns["time"]
                histories[master] = {n: columns[n] - reference[n] for n in STATES}
        errors[master] = by_step[step]
        convergence[master] = [by_step[h] for h in steps]
    return Verification(
        scenario.name,
        scenario.description,
        float(time[-1]),
        step,
        tuple(masters),
        tuple(steps),
        errors,
        convergence,
        time,
        histories,
    )


def _order(value) -> str:
    return "" if value is None or not np.isfinite(value) else f"{value:.2f}"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A GitHub pipe table: first column left-aligned, the others right (readable as plain text too)."""
    widths = [max(len(str(c)) for c in column) for column in zip(header, *rows)]

    def line(cells) -> str:
        first = f"{cells[0]:<{widths[0]}}"
        return "| " + " | ".join([first] + [f"{c:>{w}}" for c, w in zip(cells[1:], widths[1:])]) + " |"

    rule = "|:" + "-" * (widths[0] + 1) + "|" + "|".join("-" * (w + 1) + ":" for w in widths[1:]) + "|"
    return "\n".join([line(header), rule] + [line(r) for r in rows])


def error_table(v: Verification) -> str:
    """Maximum error of every state at the scenario's step, one column per master."""
    rows = [[f"`{name}`"] + [f"{v.errors[m][name]:.3e}" for m in v.masters] for name in STATES]
    return markdown_table(["state"] + list(v.masters), rows)


def convergence_table(v: Verification, master: str) -> str:
    """Group errors at every step with the observed orders, then the fitted order."""
    groups = v.group_convergence(master)
    orders = v.orders(master)
    header = ["h [ms]"] + [c for g in GROUPS for c in (g, "order")]
    rows = [
        [f"{h * 1e3:g}"]
        + [c for g in GROUPS for c in (f"{groups[g][k]:.3e}", _order(orders[g]["successive"][k]))]
        for k, h in enumerate(v.steps)
    ]
    rows.append(["fitted"] + [c for g in GROUPS for c in ("", _order(orders[g]["fitted"]))])
    return markdown_table(header, rows)


def tables(v: Verification) -> str:
    """Everything `quadcosim verify` prints."""
    parts = [
        f"{v.scenario}: {v.description}",
        f"Maximum error against the reference over 0..{v.stop:g} s at h = {v.step * 1e3:g} ms",
        error_table(v),
    ]
    for m in v.masters:
        parts += [f"Convergence, {m}: maximum error over 0..{v.stop:g} s", convergence_table(v, m)]
    return "\n\n".join(parts)


def _envelope(t: np.ndarray, e: np.ndarray, points: int = 400):
    """(t, max |e|) over `points` bins, so that a long noisy history plots small and keeps its peaks."""
    e = np.abs(e)
    if len(e) <= 2 * points:
        return t, e
    starts = np.linspace(0, len(e), points, endpoint=False).astype(int)
    return t[starts], np.maximum.reduceat(e, starts)


def plot_errors(v: Verification, path: Path, dpi: int = 80) -> None:
    """|co-simulation - reference| against time at the scenario's step, one panel per group."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(10, 8.4))
    styles = dict(zip(v.masters, ("-", "--", ":")))
    for ax, (group, names) in zip(axes.flat, GROUPS.items()):
        for k, name in enumerate(names):
            for master in v.masters:
                t, error = _envelope(v.time, v.histories[master][name])
                ax.semilogy(
                    t,
                    np.maximum(error, 1e-16),
                    styles[master],
                    color=f"C{k}",
                    linewidth=0.9,
                    label=f"{name.split('.')[1]} {master}",
                )
        title, unit = group.split(" [")
        ax.set_title(title)
        ax.set_ylabel(f"|error| [{unit}")
        ax.set_xlabel("time [s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize="x-small", ncol=2, loc="upper right")
    axes.flat[-1].set_visible(False)
    fig.suptitle(f"{v.scenario}: co-simulation minus reference, h = {v.step * 1e3:g} ms")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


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
