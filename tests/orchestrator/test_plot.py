"""A run's figure (quadcosim/orchestrator/results/plot.py): what it draws beside the curves, on made-up
results whose
every mark is known, and on a real failed run."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.collections import FillBetweenPolyCollection, PolyCollection
from matplotlib.patches import Rectangle

from quadcosim.orchestrator.results.checks import Check
from quadcosim.orchestrator.results.figures import Panel
from quadcosim.orchestrator.results.outcome import Outcome
from quadcosim.orchestrator.results.plot import STYLES, plot_result
from quadcosim.orchestrator.results.result import Result

TIME = np.linspace(0.0, 10.0, 1001)


def result(columns, panels, checks=(), settings=None, outcome=None) -> Result:
    r = Result(
        "made-up", "a made-up run", TIME, columns, {}, outcome or Outcome(complete=True), panels=panels
    )
    r.settings = settings or {}
    r.checks = [c.evaluate(TIME, columns[c.variable], TIME[-1]) for c in checks]
    return r


def curves_of(ax):
    """The plotted lines that are curves: as long as the time axis, not dotted setpoints."""
    return [
        line for line in ax.get_lines() if len(line.get_xdata()) == len(TIME) and line.get_linewidth() > 1.2
    ]


def test_coincident_traces_differ_in_colour_and_line_style():
    same = np.full(len(TIME), 200.0)
    panel = Panel("Rotor speeds", "speed [rad/s]", tuple((f"p.w{i}", f"w{i}") for i in range(1, 5)))
    fig = plot_result(result({f"p.w{i}": same for i in range(1, 5)}, (panel,)))
    lines = curves_of(fig.axes[0])
    assert len(lines) == 4
    looks = {(line.get_color(), str(line.get_linestyle()), line.get_linewidth()) for line in lines}
    assert len(looks) == 4  # a later trace never hides an earlier one completely
    assert len({line.get_linewidth() for line in lines}) == len(STYLES)  # nor is it as wide


def test_a_setpoint_follows_its_start_value_and_events():
    panel = Panel(
        "Attitude", "angle [deg]", (("b.theta", "theta"),), 180 / math.pi, {"b.theta": ("c.ref", 0.0)}
    )
    settings = {"start_values": {"c.ref": 0.05}, "events": [{"time": 4.0, "set": "c.ref", "value": 0.1}]}
    fig = plot_result(result({"b.theta": np.zeros(len(TIME))}, (panel,), settings=settings))
    dotted = [line for line in fig.axes[0].get_lines() if line.get_linewidth() == 1.0]
    assert len(dotted) == 1
    y = dotted[0].get_ydata()
    assert y[TIME < 4.0] == pytest.approx(np.degrees(0.05)) and y[TIME >= 4.0] == pytest.approx(
        np.degrees(0.1)
    )
    assert "setpoint" in [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def test_settling_and_final_checks_are_drawn_where_they_apply():
    x = 0.2 * np.exp(-TIME / 0.3)
    checks = [
        Check("settling", "b.phi", {"below": 2.0, "band": 0.02}),
        Check("final", "b.phi", {"target": 0.0, "tolerance": 1e-3}),
        Check("min", "b.phi", {"above": -0.05, "below": None}),
    ]
    panel = Panel("Attitude", "angle [rad]", (("b.phi", "phi"),))
    r = result({"b.phi": x}, (panel,), checks)
    settled = r.checks[0].value
    assert settled == pytest.approx(0.3 * math.log(50), abs=0.01)  # 2 % of the 0.2 rad start
    ax = plot_result(r).axes[0]
    vertical = [line for line in ax.get_lines() if list(line.get_xdata()) == [settled, settled]]
    assert len(vertical) == 1  # the settling time, marked
    assert any(t.get_text() == f"{settled:.3g} s" for t in ax.texts)
    band = next(c for c in ax.collections if isinstance(c, FillBetweenPolyCollection))
    corners = band.get_paths()[0].vertices
    assert corners[:, 0].min() == pytest.approx(settled) and corners[:, 1].max() == pytest.approx(
        0.02 * 0.2, rel=0.01
    )
    bars = [c for c in ax.containers if c.__class__.__name__ == "ErrorbarContainer"]
    assert len(bars) == 1  # the final value's target and tolerance at the end
    bounds = [c for c in ax.collections if c.__class__.__name__ == "LineCollection"]
    assert any(np.allclose(seg[:, 1], -0.05) for c in bounds for seg in c.get_segments())


def test_saturated_stretches_are_shaded_with_their_levels_in_the_legend():
    v = np.clip(14.0 * np.sin(TIME), 0.0, 12.0)  # at 0 V or 12 V about half the time
    panel = Panel("Motor voltages", "voltage [V]", (("c.V1", "V1"),), limits=(0.0, ("c.V_max", 12.0)))
    ax = plot_result(result({"c.V1": v}, (panel,))).axes[0]
    spans = [p for p in ax.patches if isinstance(p, (Rectangle, PolyCollection)) or p.get_alpha()]
    shaded = sum(p.get_path().get_extents(p.get_patch_transform()).width for p in spans)
    at = (v <= 0.0) | (v >= 12.0)
    assert shaded == pytest.approx(at.mean() * 10.0, abs=0.15)  # in data units of time
    assert "at 0 V or 12 V" in [t.get_text() for t in ax.get_legend().get_texts()]
    # a supply voltage given as a start value moves the level
    r = result({"c.V1": np.clip(v, 0.0, 10.0)}, (panel,), settings={"start_values": {"c.V_max": 10.0}})
    assert "at 0 V or 10 V" in [t.get_text() for t in plot_result(r).axes[0].get_legend().get_texts()]


def test_an_early_transient_gets_a_zoom_and_a_slow_one_does_not():
    fast = np.exp(-TIME / 0.2)
    slow = TIME / 10.0
    panels = (Panel("Fast", "x [m]", (("a.x", "x"),)), Panel("Slow", "y [m]", (("a.y", "y"),)))
    fig = plot_result(result({"a.x": fast, "a.y": slow}, panels))
    titles = [ax.get_title(loc="left") for ax in fig.axes]
    assert titles == ["Fast", "first 1.5 s", "Slow"]  # 98 % of the fall by 0.78 s: 1.5 x that, rounded up
    assert fig.axes[1].get_xlim() == pytest.approx((0.0, 1.5))


def test_legends_sit_outside_the_data_and_angles_get_a_radian_axis():
    panel = Panel(
        "Attitude",
        "angle [deg]",
        (("b.phi", "phi"), ("b.theta", "theta")),
        180 / math.pi,
        secondary=("angle [rad]", math.pi / 180),
    )
    fig = plot_result(result({"b.phi": TIME / 50, "b.theta": -TIME / 50}, (panel,)))
    fig.canvas.draw()
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent()
    assert legend.y0 >= ax.get_window_extent().y1 - 1  # above the axes, not over the curves
    assert any(other.get_ylabel() == "angle [rad]" for other in ax.child_axes)


def test_a_failed_runs_figure_says_why_and_where(tmp_path):
    from quadcosim.api import run

    scenario = tmp_path / "brownout.toml"
    scenario.write_text(
        'description = "at 0.3 s the supply voltage is set to -1 V"\nstop_time = 1.0\nstep = 0.001\n'
        'trim = "hover"\n[[events]]\ntime = 0.3\nset = { "controller.V_max" = -1.0 }\n'
    )
    r = run(scenario)
    if r.complete:  # an FMU that ends the run instead of failing it leaves nothing to show here
        pytest.skip(f"the run ended early without an error: {r.outcome}")
    fig = r.plot(tmp_path / "f.png")
    text = fig._supxlabel.get_text().replace("\n", " ")
    assert text.startswith("FAILED at t = 0.3 s: ") and "V_max = -1.0 refused" in text
    red = [line for ax in fig.axes for line in ax.get_lines() if list(line.get_xdata()) == [0.3, 0.3]]
    assert len(red) == len(fig.axes)  # the time it stopped, on every panel
    assert (tmp_path / "f.png").stat().st_size > 10_000
