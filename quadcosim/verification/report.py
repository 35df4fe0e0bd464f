"""`quadcosim report`: docs/reproduction.md and its figures, regenerated from scratch.

Every number here comes out of a run made by `build_report`: the co-simulation of each scenario
(the built FMUs, Gauss-Seidel, the scenario's own step) and the monolithic reference on the same
grid (verification.reference). Nothing is tuned towards the paper: where the paper gives a
number, it stands next to ours. `write_report(DIR)` writes DIR.md and DIR/*.png (the PNGs
already in DIR are removed first).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from quadcosim.components import phases
from quadcosim.components.parameters import RPM, load_parameters
from quadcosim.components.trim import trim_table
from quadcosim.orchestrator.results.checks import settling_time
from quadcosim.orchestrator.results.plot import plot_result
from quadcosim.orchestrator.runs.prepare import RunOptions, load_system, prepare
from quadcosim.orchestrator.runs.scenario import load_scenario
from quadcosim.quadrotor import QUADROTOR
from quadcosim.quadrotor.trim import trim_text

from .convergence import max_errors
from .modes import linear_modes
from .paper_letter import undo
from .verify import (
    END_TOLERANCE,
    GROUPS,
    MASTERS,
    STEPS,
    Run,
    Verification,
    convergence_table,
    cosimulate,
    error_table,
    group_errors,
    markdown_table,
    plot_errors,
    reference_for,
    reference_inputs,
    verify,
)

#: The paper's tests as scenarios, with the figure of the paper that shows each.
PAPER_TESTS = (
    ("free-fall", "Test one (Fig. 11): all inputs zero"),
    ("hover", "Test two (Fig. 12): lift equal to the weight, no torque"),
    ("pitch-step", "Test three (Fig. 13): a difference between two opposite motors"),
    ("yaw-step", "Test four (Fig. 14): a resistant-torque difference"),
    ("gyroscopic", "Test five (Fig. 15): the gyroscopic effect of the propellers"),
    ("hover-recovery", "Attitude control (Fig. 14 of the control section): hover recovery"),
)
PHASE_SCENARIOS = tuple(f"phase-{name}" for name in phases.NAMES.values())
MASTER = "gauss-seidel"
ANGLES = (("roll", "body.phi"), ("pitch", "body.theta"), ("yaw", "body.psi"))
BANDS = (0.02, 0.05)
#: What the paper says about the hover recovery's settling, and what it quotes of Mian and Wang.
PAPER_SETTLING = {"roll": "about 0.7 s", "pitch": "about 0.7 s", "yaw": "not given"}
MIAN_WANG = {"roll": "6 s", "pitch": "6 s", "yaw": "not given"}
PAPER_GYRO_TORQUE = 3.005e-5  # [N m], test five
DPI = 80


@dataclass
class Case:
    """One scenario: its co-simulation at its own step and the reference on the same grid."""

    run: Run
    reference: dict[str, np.ndarray]

    @property
    def columns(self) -> dict[str, np.ndarray]:
        return self.run.columns


def run_case(name: str, checked=None) -> Case:
    """Co-simulate scenario `name` with the report's master and solve the reference on its grid."""
    run = cosimulate(load_scenario(name, QUADROTOR), MASTER, checked=checked)
    return Case(run, reference_for(run.prepared, run.columns["time"]))


def settling(columns: dict, variable: str, band: float) -> float:
    """The `band` settling time [s] of a column (orchestrator.checks.settling_time)."""
    return settling_time(columns["time"], columns[variable], band)


def _seconds(value: float) -> str:
    return f"{value:.3f}" if math.isfinite(value) else "not settled"


# ---------------------------------------------------------------- figures


def plot_case(case: Case, path: Path, dpi: int = DPI) -> None:
    """The figure of `quadcosim run` (quadcosim/orchestrator/results/plot.py, the quadrotor's panels), with the
    reference as a thin black dashed line over each curve."""
    plot_result(case.run.result, path, reference=case.reference, dpi=dpi)


# ---------------------------------------------------------------- sections


def case_section(case: Case, heading: str, figures: str) -> str:
    """Heading, description, figure and the scenario's checks."""
    scenario = case.run.prepared.scenario
    lines = [
        f"### {heading}",
        "",
        f"`{scenario.name}`: {scenario.description}. Master {case.run.prepared.master}, "
        f"step {case.run.prepared.step * 1e3:g} ms, {case.run.prepared.stop:g} s.",
        "",
        f"![{scenario.name}]({figures}/{scenario.name}.png)",
        "",
    ]
    if case.run.result.checks:
        lines += ["Checks of the scenario:", ""]
        lines += [f"- `{c.line()}`" for c in case.run.result.checks]
        lines.append("")
    return "\n".join(lines)


def settling_section(case: Case) -> str:
    """Settling times of the hover recovery, co-simulation and reference, next to the paper's."""
    header = (
        ["angle"]
        + [f"{100 * b:g} % co-simulation [s]" for b in BANDS]
        + [f"{100 * b:g} % reference [s]" for b in BANDS]
        + ["paper", "Mian & Wang"]
    )
    rows = [
        [label]
        + [_seconds(settling(case.columns, variable, b)) for b in BANDS]
        + [_seconds(settling(case.reference, variable, b)) for b in BANDS]
        + [PAPER_SETTLING[label], MIAN_WANG[label]]
        for label, variable in ANGLES
    ]
    return markdown_table(header, rows)


def gyro_section(case: Case, params) -> str:
    """The largest gyroscopic torque of test five, next to the paper's 3.005e-5 N m."""
    c = case.columns
    torque = float(np.max(c["body.gyro_torque"]))
    Omega = c["propulsion.w1"] - c["propulsion.w2"] + c["propulsion.w3"] - c["propulsion.w4"]
    rate = float(np.max(np.hypot(c["body.p"], c["body.q"])))
    needed = PAPER_GYRO_TORQUE / (params.Jr * rate) if rate > 0 else math.inf
    return "\n".join(
        [
            markdown_table(
                ["quantity", "this model", "paper"],
                [["max of `body.gyro_torque` [N m]", f"{torque:.3e}", f"{PAPER_GYRO_TORQUE:.3e}"]],
            ),
            "",
            f"The torque is |Jr Omega (q, -p, 0)| with Omega = w1 - w2 + w3 - w4. Over the "
            f"{case.run.prepared.stop:g} s of test five, max |Omega| = "
            f"{float(np.max(np.abs(Omega))):.3e} rad/s "
            f"and max |(p, q)| = {rate:.4f} rad/s. U4_ff raises all four voltages alike and U1_ff "
            "moves V1 and V3 by opposite amounts; with the same linear motor model on every rotor "
            "(phase map of the hover trim) w1 + w3 and w2 + w4 then stay equal, so Omega and the "
            f"torque stay at rounding level. The paper's {PAPER_GYRO_TORQUE:.3e} N m at this roll rate "
            f"would need |Omega| = {needed:.3g} rad/s.",
        ]
    )


def phase_table(cases: dict[str, Case]) -> str:
    rows = []
    for name in PHASE_SCENARIOS:
        case = cases[name]
        checks = case.run.result.checks
        passed = f"{sum(c.passed for c in checks)}/{len(checks)}" if checks else "none"
        rows.append([f"`{name}`", case.run.prepared.scenario.description, passed])
    return markdown_table(["scenario", "what it does", "checks passed"], rows, left=2)


def models_section(params) -> str:
    """Table 4's speeds with Table 5's models, and which phases' trims use each one."""
    uses: dict[int, dict[str, list[int]]] = {}
    for t in trim_table(params):
        for rotor, model in enumerate(t.models, start=1):
            uses.setdefault(model, {}).setdefault(phases.NAMES[t.phase], []).append(rotor)
    rows = []
    for k, m in enumerate(params.models, start=1):
        used = [
            phase if len(rotors) == 4 else f"{phase} (rotors {', '.join(map(str, rotors))})"
            for phase, rotors in uses.get(k, {}).items()
        ]
        rows.append(
            [str(k), ", ".join(used) or "never", f"{m.rpm:g}", f"{m.speed:.2f}", f"{m.K:g}", f"{m.a:g}"]
        )
    header = ["model", "used by the trims of", "Table 4 [rpm]", "[rad/s]", "K", "a [1/s]"]
    return markdown_table(header, rows, left=2)


def trim_section(params=None) -> str:
    """The trim table (`quadcosim trim`) and Table 4 with the models the trims pick."""
    params = params or load_parameters()
    return "\n".join(
        [
            "Table 4 and Table 5, and which rotor of which movement phase uses each model:",
            "",
            models_section(params),
            "",
            "The trims (`quadcosim trim`):",
            "",
            "```",
            trim_text(),
            "```",
        ]
    )


def scenario_error_table(cases: dict[str, Case]) -> str:
    """Maximum error of each group of states, every scenario at its own step."""
    rows = []
    for name, case in cases.items():
        errors = group_errors(max_errors(case.columns, case.reference))
        rows.append(
            [f"`{name}`", f"{case.run.prepared.step * 1e3:g}", f"{case.run.prepared.stop:g}"]
            + [f"{errors[g]:.2e}" for g in GROUPS]
        )
    return markdown_table(["scenario", "h [ms]", "stop [s]"] + list(GROUPS), rows)


# ---------------------------------------------------------------- deviations


@dataclass
class References:
    """Reference solutions of the scenarios with changes, for measuring what a deviation does."""

    checked: object
    prepared: dict = field(default_factory=dict)

    def _prepared(self, name: str):
        if name not in self.prepared:
            scenario = load_scenario(name, QUADROTOR)
            self.prepared[name] = prepare(scenario, RunOptions(), self.checked, QUADROTOR)
        return self.prepared[name]

    def __call__(self, name: str, changes: dict | None = None, variant=None) -> dict[str, np.ndarray]:
        """The reference of scenario `name` on its own step's grid, with `changes` and `variant`."""
        p = self._prepared(name)
        time = np.linspace(0.0, p.stop, round(p.stop / p.step) + 1)
        return reference_for(p, time, changes, variant)

    def settings(self, name: str) -> dict:
        """The flat start values of scenario `name`."""
        return reference_inputs(self._prepared(name))[0]


def _settle3(columns: dict) -> str:
    return " / ".join(_seconds(settling(columns, v, 0.02)) for _, v in ANGLES)


def _diff(a: dict, b: dict, variable: str) -> float:
    return float(np.max(np.abs(a[variable] - b[variable])))


def _fastest(modes: np.ndarray) -> str:
    return f"{modes[0].real:.1f}"


def deviations_section(cases: dict[str, Case], ref: References, params) -> str:
    """Each departure from the paper's letter (docs/model.md) with what it changes, measured."""
    hr = ref("hover-recovery")
    yaw = ref("yaw-step")
    items = []

    letter = ref("hover-recovery", variant=undo("gyro_sign"))
    coupled = max(
        float(np.max(cases[n].columns["body.gyro_torque"])) for n in ("pitch-step", "yaw-step", "gyroscopic")
    )
    items.append(
        "**Gyroscopic term, y row of Eq. 19.** The paper prints I_y q' + (Ix - Iz) p r + Jr Omega p = tau_y; "
        "Euler's equations with the rotor momentum [0, 0, Jr Omega] give - Jr Omega p on the left "
        "(docs/model.md, correction 1). *What it changes:* in the hover recovery theta differs by at most "
        f"{_diff(letter, hr, 'body.theta'):.2e} rad with the paper's sign; 2 % settling roll / pitch / yaw "
        f"{_settle3(letter)} s instead of {_settle3(hr)} s. In tests three to five the gyroscopic torque "
        f"stays below {coupled:.1e} N m, so the sign does not show there."
    )
    letter = ref("hover-recovery", variant=undo("z_inertia"))
    items.append(
        "**Inertia difference, z row of Eq. 19.** The paper prints (Iy - Iz) p q; Euler's equations give "
        f"(Iy - Ix) p q (correction 2), which is zero with Table 2's Ix = Iy = {params.Ix:g} kg m^2. "
        "*What it changes:* in the hover recovery psi differs by at most "
        f"{_diff(letter, hr, 'body.psi'):.2e} rad; settling {_settle3(letter)} s instead of {_settle3(hr)} s."
    )
    letter = ref("hover-recovery", variant=undo("drag_sign"))
    yaw_letter = ref("yaw-step", variant=undo("drag_sign"))
    items.append(
        "**Rotational drag, Eq. 27.** The paper prints M_ad = + r_ad Omega, which feeds energy into any "
        "rotation; the drag here opposes it, - r_ad w (correction 3). *What it changes:* hover recovery "
        f"settling {_settle3(letter)} s instead of {_settle3(hr)} s (roll differs by up to "
        f"{_diff(letter, hr, 'body.phi'):.3f} rad); in test four, without feedback, the yaw rate at "
        f"{yaw['time'][-1]:g} s is {yaw_letter['body.r'][-1]:.3f} rad/s instead of "
        f"{yaw['body.r'][-1]:.3f} rad/s "
        f"(psi {yaw_letter['body.psi'][-1]:.3f} rad instead of {yaw['body.psi'][-1]:.3f} rad): the rotation "
        "grows instead of approaching the drag-limited rate."
    )
    off = {"body.rotor_reaction": False}
    without = ref("hover-recovery", off)
    yaw_without = ref("yaw-step", off)
    hover = ref.settings("phase-hover")
    fast_on, fast_off = linear_modes(hover), linear_modes({**hover, **off})
    items.append(
        "**Reaction of accelerating rotors, Jr Omega'.** It follows from Eq. 17 but is missing in Eq. 19; "
        "it is kept, behind `body.rotor_reaction` (on by default). *What it changes:* hover recovery "
        f"settling {_settle3(hr)} s with it, {_settle3(without)} s without (psi differs by up to "
        f"{_diff(without, hr, 'body.psi'):.4f} rad); test four's psi at {yaw['time'][-1]:g} s is "
        f"{yaw['body.psi'][-1]:.4f} rad with it and {yaw_without['body.psi'][-1]:.4f} rad without. "
        "Linearised at the hover trim with the PD on, the fastest closed-loop mode is "
        f"{_fastest(fast_on)} 1/s with the term and {_fastest(fast_off)} 1/s without: through it the yaw "
        "derivative gain acts on the rotor acceleration, and the loop gets a time constant of "
        f"{-1e3 / fast_on[0].real:.2f} ms (see the co-simulation error below)."
    )
    rad = ref("hover-recovery", {"controller.angle_unit": "rad"})
    items.append(
        "**Units of the gains.** Table 7 gives the PD gains without a unit; they are read per degree "
        '(`controller.angle_unit = "deg"`). *What it changes:* per radian, the hover recovery settles '
        f"(2 %, roll / pitch / yaw) in {_settle3(rad)} s instead of {_settle3(hr)} s."
    )
    chosen = sorted({m for t in trim_table(params) for m in t.models})
    unused = [k for k in range(1, len(params.models) + 1) if k not in chosen]
    interpolated = ref("hover-recovery", {"propulsion.switching": "interpolated"})
    items.append(
        "**Which motor model in which phase.** The paper switches the model by movement phase but "
        "prints no map; each rotor gets the model whose Table 4 speed is nearest its trim speed "
        f"(tables below): models {', '.join(map(str, chosen))} are used, "
        f"{', '.join(map(str, unused)) or 'none'} never. *What it changes:* with the `interpolated` rule "
        f"(K and a linear in speed) instead, the hover recovery settles in {_settle3(interpolated)} s "
        f"instead of {_settle3(hr)} s (roll differs by up to {_diff(interpolated, hr, 'body.phi'):.2e} rad)."
    )
    y = cases["phase-y-translation"].columns
    items.append(
        "**Sign of the y translation.** With Eq. 15 a positive roll tilts the thrust towards -y; Table 1 "
        "pairs phi = 0.087 rad with ydot = +0.45 m/s. `phase-y-translation` keeps the paper's phi: "
        f"vy({y['time'][-1]:g} s) = {y['body.vy'][-1]:.3f} m/s."
    )
    fall = cases["free-fall"].columns
    items.append(
        "**No ground** (as in the paper's test one): the body falls through z = 0; "
        f"z({fall['time'][-1]:g} s) = {fall['body.z'][-1]:.2f} m, vz = {fall['body.vz'][-1]:.3f} m/s "
        f"(terminal speed -m g / t_ad = {-params.m * params.g / params.t_ad:.3f} m/s). "
        "`body.ground = true` adds an inelastic floor."
    )
    trim8 = trim_table(params)[phases.HOVER - 1]
    model = params.models[trim8.models[0] - 1]
    items.append(
        "**Rotor speeds in rad/s.** With Table 5's K/a "
        f"= {model.K / model.a:.1f} rad/s per V (model {trim8.models[0]}), hover "
        f"({trim8.w[0]:.2f} rad/s = {trim8.w[0] / RPM:.1f} rpm) needs {trim8.V[0]:.2f} V of the "
        f"{params.V_max:g} V supply; with the speeds read as rpm it would need "
        f"{trim8.w[0] / RPM * model.a / model.K:.1f} V."
    )
    steepest = max(float(np.max(np.abs(c.columns["body.theta"]))) for c in cases.values())
    items.append(
        "**Attitude as a unit quaternion**, Euler angles as outputs (Eq. 22 is singular at "
        "theta = +-90 deg). *What it changes:* nothing here: the largest |theta| of all the runs of "
        f"this report is {steepest:.3f} rad."
    )
    items.append(
        f"**g = {params.g:g} m/s^2** (the paper gives none) and the units of t_ad (kg/s), r_ad (N m s) and "
        "d (N m s^2) as dimensional analysis requires: the paper's values are used as printed."
    )
    items.append(
        '**Trim equations.** Table 1 gives the conditions; "rotation at 0.087 rad/s" is read as a rate held '
        "against the rotational drag, and a translation balances the weight with the tilted thrust only "
        "(docs/model.md). The resulting speeds are in the trim table; the phase scenarios above start there."
    )
    return "\n".join(f"{k}. {text}" for k, text in enumerate(items, start=1))


# ---------------------------------------------------------------- convergence


def _orders(values) -> str:
    return ", ".join("-" if o is None else f"{o:.3f}" for o in values)


def order_notes(v: Verification, fine: Verification, coarse: Run, fast: float) -> str:
    """What the convergence tables show, with the numbers that explain it."""
    c, r = coarse.columns, reference_for(coarse.prepared, coarse.columns["time"])
    last = c["time"] >= c["time"][-1] - 1.0
    volts = np.concatenate([c[f"controller.V{i}"][last] for i in range(1, 5)])
    products = ", ".join(f"{h * 1e3:g} ms: {h * abs(fast):.2f}" for h in v.steps)
    off = {m: [f"{h * 1e3:g}" for h, ok in zip(v.steps, v.ends_on_reference(m)) if not ok] for m in v.masters}
    listing = "; ".join(f"{m} at {', '.join(hs)} ms" for m, hs in off.items() if hs) or "none"
    below = [
        (m, g, orders)
        for m in v.masters
        for g, orders in v.orders(m).items()
        if np.isfinite(orders["fitted_ended"]) and orders["fitted_ended"] < 1.0
    ]
    fine_steps = ", ".join(f"{h * 1e3:g}" for h in fine.steps)
    lows = "; ".join(
        f"{m} {g.split(' [')[0]}: {o['fitted_ended']:.3f} (successive {_orders(o['successive'][1:])}), "
        f"at {fine_steps} ms {_orders(fine.orders(m)[g]['successive'][1:])}"
        for m, g, o in below
    )
    return "\n".join(
        [
            f"- The closed loop has a fast mode at {fast:.1f} 1/s (rotor reaction times the yaw derivative "
            f"gain, see deviation 4). h times it is {products}: the larger steps do not resolve it, and the "
            "estimates are still on their way to the asymptotic order 1 of a zero-order-hold coupling.",
            "- The last column is the rotor-speed error at the stop time. A run that follows the reference "
            f"ends within {END_TOLERANCE:g} rad/s of it; the runs that do not: {listing}. "
            f"For one, {coarse.prepared.master} at {coarse.prepared.step * 1e3:g} ms: z ends "
            f"{c['body.z'][-1]:.3f} m instead of {r['body.z'][-1]:.3f} m, and over the last second the "
            f"voltages span {volts.min():.2f}..{volts.max():.2f} V where the reference holds "
            f"{float(r['controller.V1'][-1]):.2f} V: a limit cycle, no small perturbation of the reference. "
            'Such rows inflate the order fitted over all steps; "fitted, ended" fits only the runs that '
            "end on the reference.",
            "- Fitted orders (runs that end on the reference) below 1: "
            + (lows or "none")
            + f" (finer steps over 0..{fine.stop:g} s, tables below). An error C h (1 - a h) with a > 0 "
            "gives estimates below 1 that approach it as h falls.",
        ]
    )


#: The paper's open-loop tests with a coupling error (free fall and the trimmed phases have none).
OPEN_LOOP = ("gyroscopic", "pitch-step", "yaw-step")


def open_loop_table(held: dict[str, Verification], ramps: dict[str, Verification]) -> str:
    """Attitude error at 1 ms and the order fitted over the steps, constant against derivatives."""
    group, k = "attitude [rad]", STEPS.index(1e-3)
    rows = [
        [
            name,
            f"{held[name].group_convergence(MASTER)[group][k]:.1e}",
            f"{ramps[name].group_convergence(MASTER)[group][k]:.1e}",
            f"{held[name].orders(MASTER)[group]['fitted']:.2f}",
            f"{ramps[name].orders(MASTER)[group]['fitted']:.2f}",
        ]
        for name in held
    ]
    header = ["scenario", "attitude at 1 ms, constant", "derivatives", "order, constant", "derivatives"]
    return markdown_table(header, rows)


def coupling_section(ramps: Verification, held: dict, open_ramps: dict) -> list[str]:
    """The derivative coupling (`--coupling derivatives`) against the reference."""
    parts = [
        "### The derivative coupling",
        "",
        "The same study with `--coupling derivatives` (docs/orchestrator.md, couplings): every "
        "connection between instances that both support it passes a value and its rate "
        f"(`quadcosim verify hover-recovery --coupling derivatives`), 0..{ramps.stop:g} s:",
        "",
    ]
    for master in ramps.masters:
        parts += [f"{master}, derivatives:", "", convergence_table(ramps, master), ""]
    steps = ", ".join(f"{h * 1e3:g}" for h in STEPS)
    parts += [
        f"The paper's open-loop tests with a coupling error, {MASTER}, the order fitted over {steps} ms "
        "(free fall and the trimmed phases co-simulate to the reference within 2e-7 at every step under "
        "either coupling: they have no coupling error to converge):",
        "",
        open_loop_table(held, open_ramps),
        "",
    ]
    return parts


# ---------------------------------------------------------------- the report


def build_report(out: Path, log: Callable[[str], None] = lambda line: None) -> str:
    """Run everything, write the figures into `out`, return the markdown (figures linked as out.name/)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("*.png"):
        old.unlink()
    figures = out.name
    params = load_parameters()
    checked = load_system(RunOptions(), QUADROTOR)
    cases: dict[str, Case] = {}
    for name in [n for n, _ in PAPER_TESTS] + list(PHASE_SCENARIOS):
        log(f"co-simulation and reference: {name}")
        cases[name] = run_case(name, checked)
        plot_case(cases[name], out / f"{name}.png")
    log("convergence study: hover-recovery")
    v = verify("hover-recovery", MASTERS, STEPS)
    plot_errors(v, out / "hover-recovery-verify.png")
    fine_steps = (STEPS[-1], STEPS[-1] / 2, STEPS[-1] / 4)
    fine = verify("hover-recovery", MASTERS, fine_steps, stop=2.0, step=STEPS[-1])
    coarse = cosimulate(load_scenario("hover-recovery", QUADROTOR), "jacobi", STEPS[0], checked=checked)
    log("convergence study with derivatives: hover-recovery and the open-loop tests")
    ramps = verify("hover-recovery", MASTERS, STEPS, coupling="derivatives")
    held = {name: verify(name, (MASTER,), STEPS) for name in OPEN_LOOP}
    open_ramps = {name: verify(name, (MASTER,), STEPS, coupling="derivatives") for name in OPEN_LOOP}
    log("deviations from the paper: reference variants")
    ref = References(checked)
    fast = float(linear_modes(ref.settings("phase-hover"))[0].real)
    hr = cases["hover-recovery"]
    summary = markdown_table(
        ["quantity", "paper", "this model (co-simulation)", "reference"],
        [
            [
                f"{label} settling, 2 % [s]",
                PAPER_SETTLING[label],
                _seconds(settling(hr.columns, var, 0.02)),
                _seconds(settling(hr.reference, var, 0.02)),
            ]
            for label, var in ANGLES
        ]
        + [
            [
                "gyroscopic torque, test five [N m]",
                f"{PAPER_GYRO_TORQUE:.3e}",
                f"{float(np.max(cases['gyroscopic'].columns['body.gyro_torque'])):.3e}",
                "-",
            ],
            [
                "hover rotor speed [rpm]",
                "Table 4: " + ", ".join(f"{m.rpm:g}" for m in params.models),
                f"{params.hover_speed / RPM:.1f}",
                "-",
            ],
        ],
    )
    parts = [
        "# Reproduction of the paper",
        "",
        "Norouzi Ghazbi, Akbari and Gharib, *Quadrotor: full dynamic modeling, nonlinear simulation and "
        "control of attitudes*, reproduced by the co-simulation of this project's three FMUs. Generated "
        "by `quadcosim report` (quadcosim/verification/report.py) from scratch; every number below comes out of "
        "a run made by it, nothing is tuned towards the paper. The co-simulation uses the built FMUs with "
        f"the {MASTER} master at each scenario's step; the reference is the same closed loop as one ODE, "
        "solved by scipy DOP853 (rtol 1e-10) without FMI (quadcosim/verification/reference.py). In the figures the "
        "reference is the thin black dashed line over each co-simulated curve.",
        "",
        "## Summary",
        "",
        summary,
        "",
        "## The paper's tests",
        "",
    ]
    parts += [case_section(cases[name], heading, figures) for name, heading in PAPER_TESTS]
    parts += [
        "## Hover recovery: settling times",
        "",
        "Released at z = 1 m tilted 10 deg about all three axes, rotors at the hover trim, PD on. The "
        "settling time is the time after which the angle stays within 2 % (5 %) of its initial offset "
        "around its final value (orchestrator.checks.settling_time).",
        "",
        settling_section(hr),
        "",
        "## Gyroscopic torque of test five",
        "",
        gyro_section(cases["gyroscopic"], params),
        "",
        "## Movement phases",
        "",
        "Each scenario starts at its phase's trim (the trim table below) and must hold that phase's motion.",
        "",
        phase_table(cases),
        "",
    ]
    parts += [case_section(cases[name], name, figures) for name in PHASE_SCENARIOS]
    parts += [
        "## Trims next to Table 4",
        "",
        trim_section(params),
        "",
        "## Deviations from the paper and what each changes",
        "",
        "Every place where the model departs from the paper's letter (docs/model.md), with its effect "
        "measured on the reference solution (the paper's letter restored one item at a time, "
        "quadcosim/verification/paper_letter.py) or on the runs above.",
        "",
        deviations_section(cases, ref, params),
        "",
        "## Co-simulation error",
        "",
        f"Maximum error against the reference, every scenario with the {MASTER} master at its own step:",
        "",
        scenario_error_table(cases),
        "",
        f"### Convergence: hover recovery, 0..{v.stop:g} s",
        "",
        f"Maximum error of each state at h = {v.step * 1e3:g} ms (`quadcosim verify hover-recovery`):",
        "",
        error_table(v),
        "",
    ]
    for master in v.masters:
        parts += [
            f"{master}, maximum error of each group and the observed order:",
            "",
            convergence_table(v, master),
            "",
        ]
    parts += [order_notes(v, fine, coarse, fast), ""]
    for master in fine.masters:
        parts += [f"{master} at finer steps, 0..{fine.stop:g} s:", "", convergence_table(fine, master), ""]
    parts += [
        f"![error against time]({figures}/hover-recovery-verify.png)",
        "",
    ]
    parts += coupling_section(ramps, held, open_ramps)
    return "\n".join(parts)


def write_report(out: Path, log: Callable[[str], None] = lambda line: None) -> Path:
    """Write OUT.md and the figures in OUT/; returns the markdown's path."""
    out = Path(out)
    markdown = out.with_suffix(".md")
    text = build_report(out, log)
    markdown.write_text(text)
    return markdown
