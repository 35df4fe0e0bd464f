"""A run's files: the CSV written by the recorder, the JSON of settings and figures, reading back."""

from __future__ import annotations

import json
import platform
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

from .execution import Outcome


def versions() -> dict[str, str]:
    """Versions of the software a run used."""
    result = {"python": sys.version.split()[0], "platform": platform.platform()}
    for package in ("quadcosim", "fmpy", "pythonfmu", "numpy"):
        try:
            result[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            result[package] = "not installed"
    return result


def write_json(path: Path, settings: dict, outcome: Outcome, checks: list[dict]) -> None:
    """`settings`, `figures` (INTERFACES.md) and the checks' results."""
    figures = {
        "wall_time_s": outcome.wall_time_s,
        "steps": outcome.steps,
        "rejected_steps": outcome.rejected_steps,
        "time_per_fmu_s": outcome.time_per_fmu_s,
        "complete": outcome.complete,
        "end_time_s": outcome.end_time,
    }
    if not outcome.complete:
        figures["error"] = outcome.error
    document = {"settings": settings, "figures": figures, "checks": checks}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document, indent=2, default=str) + "\n")


def load_csv(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a result CSV by name (`time` first)."""
    path = Path(path)
    with open(path) as f:
        header = f.readline().strip().split(",")
        if not f.readline():  # the header alone: the run failed before its first point
            return {name: np.zeros(0) for name in header}
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(header)}
