"""A snapshot of the coupled system: every slave's FMU state and the master's exchange buffers.

The adaptive master saves one before each trial step and restores it to retry; a Simulation
(quadcosim/orchestrator/runs/simulation.py) saves one when its user asks for the state. A save frees the
states of the save before, which no rollback can need any more, and `free` frees the last. A
state is saved into the handle of the save before when there is one (`handles`).

The old state is freed rather than handed back to fmi2GetFMUstate for reuse, which FMI 2.0 allows:
pythonfmu 0.7.0's fmi2GetFMUstate overwrites the pointer with a new state and never releases the
one it was given, so reuse would keep every state ever saved (docs/reliability.md, "Long runs").
"""

from __future__ import annotations

import ctypes

from ..systems.coupling import Node


class Snapshot:
    """FMU states (fmi2GetFMUstate) of the nodes' slaves and copies of their value buffers."""

    def __init__(self, nodes: list[Node]):
        self.nodes = nodes
        self.states = [None] * len(nodes)
        self.live = [b.values for node in nodes for b in node.slave.inputs + node.slave.outputs]
        self.saved = [type(b)() for b in self.live]  # a copy of each live buffer

    def save(self) -> None:
        """Every slave's state now, and the exchange buffers; the states saved before are freed."""
        self.free()
        for k, node in enumerate(self.nodes):
            self.states[k] = node.slave.get_state(self.states[k])
        for live, saved in zip(self.live, self.saved):
            ctypes.memmove(saved, live, ctypes.sizeof(live))

    def restore(self, t: float) -> None:
        """Every slave back to its saved state.

        Parameters:
            t: the communication point the state was taken at [s].
        """
        for k, node in enumerate(self.nodes):
            node.slave.set_state(self.states[k], t)
        for live, saved in zip(self.live, self.saved):
            ctypes.memmove(live, saved, ctypes.sizeof(live))

    def free(self) -> None:
        """fmi2FreeFMUstate of every saved state (the slaves must still be alive)."""
        for k, node in enumerate(self.nodes):
            state = self.states[k]
            if state:
                node.slave.free_state(state)
            if isinstance(state, ctypes.c_void_p):  # a handle kept for good (`handles`): now NULL
                state.value = None
            else:
                self.states[k] = None

    def handles(self) -> list[ctypes.c_void_p]:
        """A handle per slave, kept for good from now on, NULL but while a state is saved in it: the
        compiled kernel's step controller (kernel.c) saves and frees states in them, the Python
        path too. The states saved before are freed.

        Returns:
            The handles (fmi2FMUstate), by node.
        """
        self.free()
        self.states = [node.slave.VERSION.state() for node in self.nodes]
        return self.states
