"""The checked system bound to live slaves: who feeds whom, in which order, through which buffers.

Each `Node` is one slave with its incoming links resolved to (target buffer, index, source
buffer, index[, factor, offset]) tuples, so moving values is a loop over prebuilt tuples.

With the derivative coupling (`interpolate`) a connection is passed as a ramp, a value and its
rate, where both ends can: the source FMU declares maxOutputDerivativeOrder >= 1 (FMI 2.0 or
3.0), the target canInterpolateInputs (FMI 2.0: FMI 3.0 co-simulation has no input derivatives,
so an FMI 3.0 input is always held), both variables are continuous Reals and both instances step
every macro step (a step multiple is a sample and hold). A ramp's rate is the source's output derivative
(a tangent: `tangents`) or, once the source has stepped, the slope from the value the target
has to the source's new one (a secant: `slopes`); a linear transformation scales a derivative
by its factor only. Every other connection holds its value over the step.

The stepping order (Gauss-Seidel) comes from the declared dependencies (FMI 2.0 ModelStructure):
a connection constrains the order only when its source output depends directly on an input of
its instance (feedthrough), because only then must the source compute that output before the
target uses it. Outputs without feedthrough are functions of the state and are valid at t_k
before their instance steps. Among the constraints the order is topological, ties broken by
declaration order. For the default system the only constraining connections are controller ->
propulsion (V1..V4 and phase depend on the controller's inputs), so the order is controller,
propulsion, body. A cycle of such connections is an algebraic loop, which this master rejects.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import UserError
from ..fmi.fmu import Variable
from ..fmi.instance import Instance
from .system import CheckedSystem


@dataclass(frozen=True, eq=False)
class Port:
    """One connection into a node, resolved to buffers: target values[j] = factor * source values[i]
    + offset (or a copy when it does not convert)."""

    connection: str  # "source -> target"
    source: int  # the source node's index
    output: Variable  # the source's variable
    input: Variable  # the target's variable
    dst: object  # the target's input buffer
    j: int
    src: object  # the source's output buffer
    i: int
    factor: float = 1.0
    offset: float = 0.0
    converts: bool = False

    @property
    def link(self) -> tuple:
        """The tuple `pull` loops over."""
        if self.converts:
            return (self.dst, self.j, self.src, self.i, self.factor, self.offset)
        return (self.dst, self.j, self.src, self.i)


def _split(ports) -> tuple[tuple, tuple]:
    """(copies, conversions) of ports."""
    return tuple(p.link for p in ports if not p.converts), tuple(p.link for p in ports if p.converts)


@dataclass
class Node:
    """One slave in the coupled system."""

    index: int
    slave: Instance
    feedthrough: bool  # some output depends directly on some input
    sources: frozenset[int]  # indices of the nodes that feed this one
    copies: tuple = ()  # (target values, j, source values, i)
    conversions: tuple = ()  # (target values, j, source values, i, factor, offset)
    ports: tuple[Port, ...] = ()  # every connection into the node
    ramps: tuple[Port, ...] = ()  # those passed as ramps (`interpolate`)
    held: tuple = ((), ())  # the others, as (copies, conversions)
    rate_links: tuple = ((), ())  # tangents of every ramp: (copies, conversions) of derivatives
    slope_links: tuple = ((), (), ())  # tangents of ramps from sources not stepped yet, and secants
    stepped: frozenset[int] = frozenset()  # sources whose ramps are secants (`interpolate`)
    differentiates: bool = False  # some output feeds a ramp: the node gives its derivatives

    def pull(self) -> None:
        """Copy the sources' current outputs into this slave's input buffers."""
        _move(self.copies, self.conversions)

    def hold(self) -> None:
        """`pull` of the connections that are no ramps (the ramps' values stay those of the step's start)."""
        _move(*self.held)

    def tangents(self) -> None:
        """Each ramp's rate from its source's output derivative [unit/s]."""
        _move(*self.rate_links)

    def slopes(self, t: float, h: float) -> None:
        """Each ramp's rate over the step of h [s] from t: the secant from the value it has to the
        source's new one where the source stepped already (Gauss-Seidel), else the tangent."""
        copies, conversions, secants = self.slope_links
        _move(copies, conversions)
        for rates, k, dst, j, src, i, factor, offset in secants:
            rates[k] = (factor * src[i] + offset - dst[j]) / h


def _move(copies: tuple, conversions: tuple) -> None:
    """target[j] = source[i] for each copy, factor * source[i] + offset for each conversion."""
    for dst, j, src, i in copies:
        dst[j] = src[i]
    for dst, j, src, i, factor, offset in conversions:
        dst[j] = factor * src[i] + offset


def stepping_order(names: list[str], edges: set[tuple[str, str]]) -> list[str]:
    """Topological order of `names` under `edges` (a before b), ties by position in `names`."""
    pending = list(names)
    before = {n: {a for a, b in edges if b == n and a != n} for n in names}
    order: list[str] = []
    while pending:
        ready = [n for n in pending if not before[n] - set(order)]
        if not ready:
            loop = _cycle(pending, edges)
            raise UserError(
                f"algebraic loop {' -> '.join(loop)}: these outputs depend directly on inputs all "
                "the way round; this master does not iterate"
            )
        order.append(ready[0])
        pending.remove(ready[0])
    return order


def _cycle(names: list[str], edges: set[tuple[str, str]]) -> list[str]:
    succ = {n: [b for a, b in edges if a == n and b in names] for n in names}
    path, seen = [names[0]], {names[0]}
    while True:
        nxt = succ[path[-1]][0]
        if nxt in seen:
            return path[path.index(nxt) :] + [nxt]
        path.append(nxt)
        seen.add(nxt)


def couple(checked: CheckedSystem, slaves: dict[str, Instance]) -> tuple[list[Node], list[str]]:
    """Configure every slave's batches and resolve the links; returns (nodes in order, order)."""
    infos = checked.infos
    names = list(checked.system.instances)
    connected = {}
    for link in checked.links:
        connected.setdefault(link.connection.target.instance, []).append(link)
    for name in names:
        info = infos[name]
        targets = {link.connection.target.variable for link in connected.get(name, [])}
        slaves[name].configure([v for v in info.inputs if v.name in targets], info.outputs)
    edges = {
        (link.connection.source.instance, link.connection.target.instance)
        for link in checked.links
        if infos[link.connection.source.instance].dependencies[link.connection.source.variable]
    }
    order = stepping_order(names, edges)
    index = {name: k for k, name in enumerate(order)}
    nodes = []
    for name in order:
        ports = []
        target = slaves[name]
        for link in connected.get(name, []):
            c = link.connection
            source = slaves[c.source.instance]
            src_batch = next(b for b in source.outputs if c.source.variable in b.names)
            dst_batch = next(b for b in target.inputs if c.target.variable in b.names)
            ports.append(
                Port(
                    str(c),
                    index[c.source.instance],
                    infos[c.source.instance].variables[c.source.variable],
                    infos[name].variables[c.target.variable],
                    dst_batch.values,
                    dst_batch.names.index(c.target.variable),
                    src_batch.values,
                    src_batch.names.index(c.source.variable),
                    link.factor,
                    link.offset,
                    link.converts,
                )
            )
        copies, conversions = _split(ports)
        nodes.append(
            Node(
                index[name],
                target,
                infos[name].has_feedthrough,
                frozenset(p.source for p in ports),
                copies,
                conversions,
                tuple(ports),
                held=(copies, conversions),
            )
        )
    return nodes, order


def can_ramp(source: Node, target: Node, port: Port) -> bool:
    """True when both ends of `port` can pass it as a ramp (maxOutputDerivativeOrder >= 1 at the
    source, FMI 2.0 or 3.0; canInterpolateInputs at the target, FMI 2.0 only; continuous scalar
    Reals at both, FMI 3.0's Float32 and Float64)."""
    ends = (port.output, port.input)
    return (
        source.slave.info.max_output_derivative_order >= 1
        and target.slave.info.can_interpolate_inputs
        and all(v.kind == "Real" and not v.shape and v.variability == "continuous" for v in ends)
    )


def interpolate(nodes: list[Node], every_step: set[int], stepped: dict[int, frozenset[int]]) -> list[str]:
    """Pass as ramps the connections both ends can pass so, between instances that step every macro
    step (node indices `every_step`): the slaves' derivative batches are configured and each node's
    ramps resolved; a ramp from a source in `stepped[target index]` takes the secant. Returns the
    connections passed as ramps."""
    by_index = {node.index: node for node in nodes}
    ramps = {
        node.index: [
            p
            for p in node.ports
            if {p.source, node.index} <= every_step and can_ramp(by_index[p.source], node, p)
        ]
        for node in nodes
    }
    for node in nodes:
        inputs = [p.input for p in ramps[node.index]]
        fed = {p.output.name: p.output for n in nodes for p in ramps[n.index] if p.source == node.index}
        outputs = [v for v in node.slave.info.outputs if v.name in fed]
        node.differentiates = bool(outputs)
        if inputs or outputs:
            node.slave.configure_derivatives(inputs, outputs)
    for node in nodes:
        mine = ramps[node.index]
        node.ramps = tuple(mine)
        node.held = _split([p for p in node.ports if all(p is not q for q in mine)])
        node.stepped = stepped.get(node.index, frozenset()) & {p.source for p in mine}
        tangents = [_rate(node, by_index[p.source], p) for p in mine]
        node.rate_links = _split_rates(tangents)
        later = [r for r, p in zip(tangents, mine) if p.source not in node.stepped]
        secants = tuple(
            (rates, k, p.dst, p.j, p.src, p.i, p.factor, p.offset)
            for (rates, k, *_), p in zip(tangents, mine)
            if p.source in node.stepped
        )
        node.slope_links = (*_split_rates(later), secants)
    return [p.connection for node in nodes for p in node.ramps]


def _rate(target: Node, source: Node, port: Port) -> tuple:
    """(the rate's buffer, index, the source's derivatives, index, factor, converts) of a ramp."""
    rates, derivatives = target.slave.rates, source.slave.derivatives
    k, i = rates.names.index(port.input.name), derivatives.names.index(port.output.name)
    return rates.values, k, derivatives.values, i, port.factor, port.converts


def _split_rates(tangents: list[tuple]) -> tuple[tuple, tuple]:
    """(copies, conversions) of tangents; a conversion scales a derivative by its factor only."""
    copies = tuple((r, k, d, i) for r, k, d, i, _, converts in tangents if not converts)
    conversions = tuple((r, k, d, i, factor, 0.0) for r, k, d, i, factor, converts in tangents if converts)
    return copies, conversions
