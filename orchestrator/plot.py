"""The figure of a run, laid out like the paper's: position, attitude, rotor speeds, voltages."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (after choosing the file-only backend)
import numpy as np  # noqa: E402

#: (title, y label, [(column, legend)], scale to the plotted unit)
PANELS = (
    ("Position", "position [m]", [("body.x", "x"), ("body.y", "y"), ("body.z", "z")], 1.0),
    (
        "Attitude",
        "angle [deg]",
        [("body.phi", "phi"), ("body.theta", "theta"), ("body.psi", "psi")],
        180.0 / np.pi,
    ),
    ("Rotor speeds", "speed [rad/s]", [(f"propulsion.w{i}", f"w{i}") for i in range(1, 5)], 1.0),
    ("Motor voltages", "voltage [V]", [(f"controller.V{i}", f"V{i}") for i in range(1, 5)], 1.0),
)


def plot_run(columns: dict[str, np.ndarray], path: Path, title: str) -> None:
    """Four panels against time [s]; other systems get their first recorded outputs instead."""
    t = columns["time"]
    panels = [p for p in PANELS if any(name in columns for name, _ in p[2])]
    if not panels:
        names = [n for n in columns if n != "time"][:8]
        panels = [("Outputs", "value [SI]", [(n, n) for n in names], 1.0)]
    rows = (len(panels) + 1) // 2
    fig, axes = plt.subplots(
        rows, 2 if len(panels) > 1 else 1, figsize=(11, 3.6 * rows), sharex=True, squeeze=False
    )
    for ax, (heading, ylabel, curves, scale) in zip(axes.flat, panels):
        for name, legend in curves:
            if name in columns:
                ax.plot(t, columns[name] * scale, label=legend, linewidth=1.2)
        ax.set_title(heading)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
