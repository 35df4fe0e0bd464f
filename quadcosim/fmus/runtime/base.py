"""SlaveBase, the base of the three quadcosim pythonfmu slaves, and `once`.

A subclass declares its variables in __init__ with `declare(table)` (its interface table), and
implements `build` (physics objects from the parameters), `evaluate` (outputs from the current
values without advancing time), `advance` (one communication step, under the inputs' `ramps()`)
and `output_derivatives`.
"""

from __future__ import annotations

from collections.abc import Callable

from pythonfmu import DefaultExperiment, Fmi2Slave

from .batched import BatchedAccess
from .derivatives import Derivatives
from .description import VERSION, Declarations
from .lifecycle import Lifecycle
from .state import SavedState
from .values import CheckedValues

_ONCE: dict[str, object] = {}


def once(key: str, make: Callable[[], object]):
    """`make()` of the first instance, shared by every later instance of this FMU version.

    A slave script cannot keep such a value: pythonfmu 0.7.0 executes the script's source again at
    every instantiation. And it must not read files then: the modules stay those of the extraction
    that first loaded this FMU version, whose directory a host may have deleted since.
    """
    if key not in _ONCE:
        _ONCE[key] = make()
    return _ONCE[key]


class SlaveBase(BatchedAccess, Derivatives, SavedState, Lifecycle, CheckedValues, Declarations, Fmi2Slave):
    """A pythonfmu slave with checked values, a complete modelDescription, whole-state saves, input
    rates and output derivatives."""

    author = "The quadcosim developers"
    license = "MIT"
    version = VERSION
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.001)

    #: True when outputs depend directly on inputs (they are then recomputed on get after a set).
    feedthrough = False

    def build(self) -> None:
        """Make the physics objects from the parameters alone, objects no step changes (at
        initialization, and after a restore that changes the parameters: state.py)."""

    def evaluate(self) -> None:
        """Compute the outputs from the current values, without advancing time."""
        raise NotImplementedError

    def advance(self, h: float) -> None:
        """Advance the state and the outputs by one communication step of h seconds."""
        raise NotImplementedError
