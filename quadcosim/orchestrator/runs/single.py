"""One FMU alone, as `fmpy simulate` runs it: a system of one instance and its own experiment.

The instance is named after the FMU's model (letters, digits and `_`), its outputs recorded as
`INSTANCE.VARIABLE`; start, stop time and step come from the FMU's DefaultExperiment where it
has them (else 0 s, start + 1 s, and fmpy's choice: a power of ten near a thousandth of the
span), and the user's --stop and --step win over them.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from ..fmi.fmu import read_fmu
from ..systems.system import System
from .scenario import Scenario


def fmu_run(path: str | Path) -> tuple[System, Scenario]:
    """The one-instance system of the FMU at `path`, and the scenario of its DefaultExperiment.

    Parameters:
        path: the FMU file.

    Returns:
        (the System, the Scenario).
    """
    path = Path(path)
    info = read_fmu(path)
    instance = re.sub(r"\W", "_", info.model_name) or "model"
    start, stop, step = info.default_experiment
    start = 0.0 if start is None else start
    stop = start + 1.0 if stop is None or not stop > start else stop
    if step is None or not step > 0:
        step = 10.0 ** (round(math.log10(stop - start)) - 3)
    scenario = Scenario(
        name=path.stem,
        path=path,
        description=info.description or f"{info.model_name} alone",
        stop_time=stop,
        step=step,
        start_time=start,
    )
    return System(instance, {instance: path}, []), scenario
