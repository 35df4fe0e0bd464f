"""The figure of a sweep: a heat map of one metric over a two-parameter grid, a line over one.

Failed runs are drawn as grey cells (heat map) or red crosses on the bottom edge (line); a metric that is
infinite (a variable that never settled) is drawn like a failure but labelled `inf`. Other designs
(three or more parameters, random samples with grids) get no figure: the table is the result.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 (after choosing the file-only backend)
import numpy as np  # noqa: E402

from .params import Parameter  # noqa: E402

#: Up to this many cells, every cell of a heat map shows its value.
ANNOTATE_CELLS = 144


def _label(column: str, units: dict[str, str | None]) -> str:
    """A column's name with its unit: a parameter's or a check's variable's (`units`: variable ->
    unit), seconds for settling and wall times; "[-]" for a variable without one."""
    if column.startswith("settling.") or column.endswith("_s"):
        return f"{column} [s]"
    for name in (column, column.partition(".")[2]):  # a parameter, or KIND.VARIABLE[.WINDOW]
        variable = next((v for v in units if name == v or name.startswith(f"{v}.")), None)
        if variable is not None:
            return f"{column} [{units[variable] or '-'}]"
    return column


def _value(row: dict, metric: str) -> float:
    value = row.get(metric) if row["complete"] else None
    return math.nan if value is None else float(value)


def draw(
    rows: list[dict],
    parameters: list[Parameter],
    metric: str,
    path: Path,
    title: str,
    units: dict[str, str | None] | None = None,
) -> Path | None:
    """Write the figure that suits the design to `path`.

    Parameters:
        rows: the table's rows.
        parameters: the swept parameters.
        metric: the column drawn.
        path: the PNG file.
        title: the figure's title.
        units: variable -> unit, to label the axes (default: none).

    Returns:
        `path`; None when no figure suits the design.
    """
    units = units or {}
    if len(parameters) == 2 and not any(p.random for p in parameters):
        heat_map(rows, parameters[0].name, parameters[1].name, metric, path, title, units)
    elif len(parameters) == 1:
        line_plot(rows, parameters[0].name, metric, path, title, units)
    else:
        return None
    return path


def _axis(values) -> list:
    distinct = list(dict.fromkeys(values))
    try:
        return sorted(distinct)
    except TypeError:  # mixed types: keep the order given
        return distinct


def heat_map(rows: list[dict], x: str, y: str, metric: str, path: Path, title: str, units=None) -> None:
    """`metric` over x (columns) and y (rows), one cell per run.

    Parameters:
        rows: the table's rows.
        x: the parameter of the columns.
        y: the parameter of the rows.
        metric: the column drawn.
        path: the PNG file.
        title: the figure's title.
        units: variable -> unit, to label the axes (default: none).
    """
    xs, ys = _axis(r[x] for r in rows), _axis(r[y] for r in rows)
    z = np.full((len(ys), len(xs)), np.nan)
    labels = {}
    for row in rows:
        i, j = ys.index(row[y]), xs.index(row[x])
        value = _value(row, metric)
        if math.isfinite(value):
            z[i, j] = value
            labels[i, j] = f"{value:.3g}"
        else:
            labels[i, j] = "failed" if not row["complete"] else "inf" if value == math.inf else "n/a"
    fig, ax = plt.subplots(figsize=(1.2 + 0.75 * max(len(xs), 4), 1.2 + 0.6 * max(len(ys), 4)))
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
    image = ax.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap=cmap)
    units = units or {}
    fig.colorbar(image, ax=ax, label=_label(metric, units))
    ax.set_xticks(range(len(xs)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in xs], rotation=45)
    ax.set_yticks(range(len(ys)), [f"{v:.4g}" if isinstance(v, float) else str(v) for v in ys])
    if z.size <= ANNOTATE_CELLS:
        for (i, j), text in labels.items():
            r, g, b, _ = cmap(image.norm(z[i, j])) if math.isfinite(z[i, j]) else cmap.get_bad()
            dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
            ax.text(j, i, text, ha="center", va="center", fontsize="x-small", color="w" if dark else "k")
    ax.set_xlabel(_label(x, units))
    ax.set_ylabel(_label(y, units))
    ax.set_title(f"{title}: {metric}")
    _save(fig, path)


def line_plot(rows: list[dict], x: str, metric: str, path: Path, title: str, units=None) -> None:
    """`metric` against x, runs sorted by x; failed runs as red crosses on the bottom edge.

    Parameters:
        rows: the table's rows.
        x: the parameter.
        metric: the column drawn.
        path: the PNG file.
        title: the figure's title.
        units: variable -> unit, to label the axes (default: none).
    """
    ordered = sorted(rows, key=lambda r: r[x])
    good = [(r[x], _value(r, metric)) for r in ordered if math.isfinite(_value(r, metric))]
    bad = [r[x] for r in ordered if not math.isfinite(_value(r, metric))]
    fig, ax = plt.subplots(figsize=(7, 4))
    if good:
        ax.plot(*zip(*good), marker="o", markersize=3, linewidth=1.2, label=metric)
    if bad:
        ax.plot(
            bad,
            [0.0] * len(bad),
            "x",
            color="tab:red",
            transform=ax.get_xaxis_transform(),
            clip_on=False,
            label="failed or not finite",
        )
    units = units or {}
    ax.set_xlabel(_label(x, units))
    ax.set_ylabel(_label(metric, units))
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1), fontsize="small")
    _save(fig, path)


def _save(fig, path: Path) -> None:
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
