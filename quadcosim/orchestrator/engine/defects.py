"""The coupling indicator: per connection, how far what its consumer was given over each macro step
is from what its producer's output turned out to be (docs/orchestrator.md, the coupling indicator).

Over a macro step [t_k, t_k+1] of span H, a connection's consumer is given u(t) = g + r (t - t_k):
held (r = 0), a tangent or a secant (the derivative coupling). Its producer's output, as the master
sees it (converted to the consumer's unit), is y_k at t_k and y_k+1 at t_k+1. The defect of the step:
  - held or tangent: max(|g - y_k|, |g + r H - y_k+1|). Jacobi holds y_k, so it is off at t_k+1
    by y_k+1 - y_k; Gauss-Seidel gives a later consumer y_k+1 over the whole step, so it is off by the
    same at t_k;
  - secant (it meets y_k and y_k+1 by construction): |y_k+1 - y_k - H y'_k| / 4, with y'_k the
    producer's output derivative at t_k. That is the tangent's miss at t_k+1, H^2 y''/2 for a
    smooth output; the secant's own largest miss, at mid-step, is H^2 |y''| / 8, a quarter of it.
The connection's scale is s = max(nominal, largest |y| so far): the nominal is the consumer input's
declared one, else the producer output's times |factor|, else 1 (FMI's default). Per connection the
record keeps the largest defect and the end of its step, the sum of squares, and an oscillation
test: the step-to-step change (y_k+1 - y_k) / s reverses sign with |change| > AMPLITUDE at most
PERIOD steps after its last reversal, SUSTAINED times in a row (a limit cycle at a few macro steps'
period, such as a bang-bang between two clamps). `defects` scales the largest and the RMS by the
scale at the end (the largest |y| of the run): a signal leaving 0 is not off by all of itself.

kernel.c's OP_GIVEN and OP_DEFECTS measure each step as it ends, on the `Link` records. The Python
path notes each step's buffers in a row of a block (`noter`, `measure`) and computes a full block
at once with numpy (`flush`): the same operations on the same doubles, the sums in the same order,
so both paths give the same records bit for bit, at a few per cent of either loop. Only scalar Real
connections are measured (a Boolean, Integer or String has no defect to scale).
"""

from __future__ import annotations

import ctypes
import math
import struct
from dataclasses import dataclass

import numpy as np

from ..results.outcome import Defect
from ..systems.coupling import Node, Port

#: Oscillation: a change counts when |change| / s exceeds AMPLITUDE; reversals at most PERIOD steps
#: apart (an oscillation of at most 2 PERIOD macro steps a period) SUSTAINED times in a row.
AMPLITUDE = 0.01
PERIOD = 8
SUSTAINED = 50
#: The verdict: a connection whose RMS scaled defect exceeds RMS_LIMIT is not resolved
#: (docs/orchestrator.md derives it), judged over JUDGED_STEPS macro steps at least. A resolved
#: run's RMS is its transients' (a voltage leaving its clamp within a step: defects near 1), which
#: weigh sqrt(k / n) over n steps, and a line rising from 0 over n steps, held, has 1/n whatever
#: the step: a shorter run cannot tell a resolved signal from one that is not (its oscillation is
#: still judged).
RMS_LIMIT = 0.1
JUDGED_STEPS = 200
#: The Python path's pending steps, computed at once (`Indicator.flush`).
BLOCK = 1024
_PACK = struct.Struct("=dd").pack_into  # a row's t and span


class Link(ctypes.Structure):
    """One measured connection: where its values are (set once), then its record (kernel.c's qc_link)."""

    _fields_ = [
        ("source", ctypes.c_void_p),  # the producer's output buffer (fmi2Real)
        ("source_index", ctypes.c_int64),
        ("factor", ctypes.c_double),  # y = factor * output + offset, in the consumer's unit
        ("offset", ctypes.c_double),
        ("input", ctypes.c_void_p),  # the consumer's input buffer
        ("input_index", ctypes.c_int64),
        ("rate", ctypes.c_void_p),  # a ramp's rate buffer; NULL: held
        ("rate_index", ctypes.c_int64),
        ("derivative", ctypes.c_void_p),  # a secant's producer output derivative buffer; NULL: none
        ("derivative_index", ctypes.c_int64),
        ("nominal", ctypes.c_double),  # the scale's floor
        ("noted", ctypes.c_int64),  # 1: its consumer's Given notes g and r; 0: read as the step ends
        # the record
        ("given", ctypes.c_double),  # g, at the consumer's last step
        ("given_rate", ctypes.c_double),  # r
        ("last", ctypes.c_double),  # y_k
        ("scale", ctypes.c_double),  # s
        ("largest", ctypes.c_double),  # the largest defect [the consumer's unit]
        ("at", ctypes.c_double),  # the end of its step [s]
        ("squares", ctypes.c_double),  # the sum of the squared defects
        ("steps", ctypes.c_int64),
        ("sign", ctypes.c_int64),  # of the last change that counted (0: none yet)
        ("since", ctypes.c_int64),  # steps since the last reversal
        ("run", ctypes.c_int64),  # reversals in a row, each within PERIOD steps of the one before
        ("longest", ctypes.c_int64),
        # kernel.c's step controller (qc_tolerate) reads the last step's: the Python path peeks instead
        ("defect", ctypes.c_double),  # the last step's defect [the consumer's unit]
        ("change", ctypes.c_double),  # its (y_k+1 - y_k) / s
    ]


@dataclass(frozen=True)
class _Ends:
    """The buffers of one Link as the Python path reads them (ctypes arrays, any Real type)."""

    source: ctypes.Array
    i: int
    factor: float
    offset: float
    input: ctypes.Array
    j: int
    rate: ctypes.Array | None
    k: int
    derivative: ctypes.Array | None
    d: int


def _kind(node: Node, port: Port) -> str:
    if all(port is not p for p in node.ramps):
        return "held"
    return "secant" if port.source in node.stepped else "tangent"


def _nominal(port: Port) -> float:
    if port.input.nominal is not None:
        return port.input.nominal
    if port.output.nominal is not None and port.factor != 0:
        return port.output.nominal * abs(port.factor)
    return 1.0


class Indicator:
    """The coupling indicator of a FixedStep run: one Link per Real connection.

    Attributes:
        links: the Links, node by node in stepping order, each node's ports in order.
        names: each link's connection, "source -> target".
        sources: each link's producer, its node index.
        kinds: each link's coupling: "held", "tangent" or "secant".
        first: node index -> (its first link, its number of links).
        noted: the nodes whose inputs change before a step ends: what they are given is noted
            right before they step (plan.Given); the others' is read at the step's end.
    """

    def __init__(self, nodes: list[Node], noted: set[int]):
        by_index = {node.index: node for node in nodes}
        ends, names, kinds, self.first, self.sources = [], [], [], {}, []
        self.noted = {node.index for node in nodes if node.index in noted}
        for node in nodes:
            ports = [p for p in node.ports if _real(p)]
            self.first[node.index] = (len(ends), len(ports))
            for port in ports:
                kind = _kind(node, port)
                source = by_index[port.source].slave
                rate = node.slave.rates if kind != "held" else None
                derivative = source.derivatives if kind == "secant" else None
                ends.append(
                    _Ends(
                        port.src,
                        port.i,
                        port.factor,
                        port.offset,
                        port.dst,
                        port.j,
                        rate.values if rate else None,
                        rate.names.index(port.input.name) if rate else 0,
                        derivative.values if derivative else None,
                        derivative.names.index(port.output.name) if derivative else 0,
                    )
                )
                names.append(port.connection)
                kinds.append(kind)
                self.sources.append(port.source)
        self.ends, self.names, self.kinds = tuple(ends), names, kinds
        self.links = (Link * max(1, len(ends)))()
        nominals = [_nominal(p) for node in nodes for p in node.ports if _real(p)]
        self.pairs = tuple((end, self.links[k]) for k, end in enumerate(ends))  # the Python path's
        for end, link, nominal in zip(ends, self.links, nominals):
            link.source, link.source_index = ctypes.addressof(end.source), end.i
            link.factor, link.offset = end.factor, end.offset
            link.input, link.input_index = ctypes.addressof(end.input), end.j
            link.rate = ctypes.addressof(end.rate) if end.rate is not None else None
            link.rate_index = end.k
            link.derivative = ctypes.addressof(end.derivative) if end.derivative is not None else None
            link.derivative_index = end.d
            link.nominal = link.scale = nominal
        for node in nodes:
            first, count = self.first[node.index]
            for link in self.links[first : first + count]:
                link.noted = int(node.index in self.noted)
        self._pending(nodes)

    def _pending(self, nodes: list[Node]) -> None:
        """The Python path's block of pending steps: per row the step's t and span [s], a flag per
        node (it noted its inputs), the bytes of the buffers `noter` and `measure` note."""
        parts: list[ctypes.Array] = []

        def part(array: ctypes.Array | None) -> int | None:
            if array is None:
                return None
            found = next((k for k, p in enumerate(parts) if p is array), None)
            if found is None:
                parts.append(array)
                found = len(parts) - 1
            return found

        given: dict[int, tuple[int, list[int]]] = {}  # a node's first link -> (its flag, its parts)
        self._columns = []  # per link: (part, index) of its input, rate, source, derivative; its flag
        for node in nodes:
            first, count = self.first[node.index]
            if not count:
                continue
            flag, mine = len(given) if node.index in self.noted else None, set()
            for end in self.ends[first : first + count]:
                input_at = (part(end.input), end.j)
                rate_at = (part(end.rate), end.k) if end.rate is not None else None
                derivative_at = (part(end.derivative), end.d) if end.derivative is not None else None
                self._columns.append((input_at, rate_at, (part(end.source), end.i), derivative_at, flag))
                mine |= {input_at[0]} | ({rate_at[0]} if rate_at else set())
            if flag is not None:
                given[first] = (flag, sorted(mine))
        noted = {k for _, ks in given.values() for k in ks}
        offsets, size = {}, 16 + max(8, -(-len(given) // 8) * 8)
        for k, array in enumerate(parts):
            offsets[k] = size
            size += -(-ctypes.sizeof(array) // 8) * 8
        self._size, self._full, self._base = size, size * BLOCK, 0  # the next row's first byte
        self._block = bytearray(size * BLOCK)
        self._rows = memoryview(self._block)

        def copy(k: int) -> tuple[memoryview, int, int]:
            return memoryview(parts[k]).cast("B"), offsets[k], offsets[k] + ctypes.sizeof(parts[k])

        self._noting = {
            first: self._note(16 + flag, [copy(k) for k in ks]) for first, (flag, ks) in given.items()
        }
        self._factors = (np.array([e.factor for e in self.ends]), np.array([e.offset for e in self.ends]))
        self._secants = np.array([c for c, e in enumerate(self.ends) if e.derivative is not None], dtype=int)
        self._ends_parts = [copy(k) for k in range(len(parts)) if k not in noted]
        self._t = np.ndarray((BLOCK,), np.float64, self._block, 0, (size,))
        self._span = np.ndarray((BLOCK,), np.float64, self._block, 8, (size,))
        self._flags = np.ndarray((BLOCK, max(1, len(given))), np.uint8, self._block, 16, (size, 1))
        self._views = [
            np.ndarray((BLOCK, len(p)), p._type_, self._block, offsets[k], (size, ctypes.sizeof(p._type_)))
            for k, p in enumerate(parts)
        ]

    def _note(self, flag: int, parts: list[tuple[memoryview, int, int]]):
        """The function that copies `parts` into the pending row and sets its byte `flag`."""

        def note() -> None:
            rows, base = self._rows, self._base
            rows[base + flag] = 1
            for values, a, b in parts:
                rows[base + a : base + b] = values

        return note

    def __len__(self) -> int:
        return len(self.ends)

    def rebase(self) -> None:
        """y_k from the producers' outputs now (the start, or after an event changed them)."""
        self.flush()
        for end, link in self.pairs:
            y = end.factor * end.source[end.i] + end.offset
            link.last = y
            a = abs(y)
            if a > link.scale:
                link.scale = a

    def noter(self, first: int):
        """The Python path's note of what a node is given over its step, its input and rate buffers
        copied into the pending step's row right before it steps (plan.Given calls it).

        Parameters:
            first: the node's first link.

        Returns:
            The function, without arguments.
        """
        return self._noting[first]

    def measure(self, t: float, span: float) -> None:
        """The Python path: the step from t ends, every output read; its row is complete (the
        defects of a full block of rows are computed at once, `flush`).

        Parameters:
            t: the step's start [s].
            span: the step [s].
        """
        rows, base = self._rows, self._base
        _PACK(rows, base, t, span)
        for values, a, b in self._ends_parts:
            rows[base + a : base + b] = values
        self._base = base = base + self._size
        if base == self._full:
            self.flush()

    def make_room(self) -> None:
        """The Python path: compute the pending steps now if the next one would fill the block, so
        that the next step stays pending until the step controller keeps it (algorithm.Tolerance:
        a rejected step is dropped, `drop`)."""
        if self._base + self._size == self._full:
            self.flush()

    def drop(self) -> None:
        """The Python path: forget the last step measured (one the step controller rejects and
        retries, algorithm.Tolerance, after `make_room`); it was pending, never in the records."""
        self._base -= self._size
        self._flags[self._base // self._size] = 0

    def peek(self) -> tuple[np.ndarray, np.ndarray]:
        """The Python path: each link's defect of the last step measured, scaled by its scale then
        (the step controller's, algorithm.Tolerance), by the records' own formula (`_defects`), and
        its change (y_k+1 - y_k) / s, the oscillation test's; the records are unchanged. Every node
        must step every macro step (no step multiples), so that the last row holds what each
        consumer was given.

        Returns:
            (the scaled defects, the scaled changes), by link.
        """
        n = self._base // self._size
        if not n:
            return np.zeros(len(self.ends)), np.zeros(len(self.ends))
        links = [link for _, link in self.pairs]
        factor, offset = self._factors
        ys = factor * self._gather(2, n) + offset
        last = ys[-2] if n > 1 else np.array([x.last for x in links])
        scale = np.maximum(np.array([x.scale for x in links]), np.abs(ys).max(axis=0))
        g, r = self._gather(0, n, n - 1)[0], self._gather(1, n, n - 1)[0]
        slopes = factor * self._gather(3, n, n - 1)[0] if self._secants.size else None
        e = _defects(g, r, last, ys[-1], self._span[n - 1], self._secants, slopes)
        return e / scale, (ys[-1] - last) / scale

    def flush(self) -> None:
        """The Python path: the pending steps' defects into the records, as kernel.c's OP_DEFECTS does
        them one step at a time (the same operations on the same doubles, sums in the same order),
        here a block of rows by every link at once."""
        n, self._base = self._base // self._size, 0
        if not n:
            return
        links = [link for _, link in self.pairs]
        t, span = self._t[:n], self._span[:n, None]
        factor, offset = self._factors
        y = factor * self._gather(2, n) + offset
        g, r = self._given(n, links)
        last0, scale0, squares0 = np.array([(x.last, x.scale, x.squares) for x in links]).T
        last = np.vstack((last0, y[:-1]))
        scale = np.maximum.accumulate(np.vstack((scale0, np.abs(y))), axis=0)[1:]
        slopes = factor * self._gather(3, n) if self._secants.size else None
        e = _defects(g, r, last, y, span, self._secants, slopes)
        k = np.argmax(e, axis=0)
        if np.isnan(e).any():  # as C's comparisons: a NaN defect is never the largest
            k = np.argmax(np.where(np.isnan(e), -np.inf, e), axis=0)
        top = e[k, np.arange(len(links))]
        squares = np.cumsum(np.vstack((squares0, e * e)), axis=0)[-1]
        change = (y - last) / scale
        counted = np.abs(change) > AMPLITUDE
        for c, link in enumerate(links):
            if top[c] > link.largest:
                link.largest, link.at = top[c], t[k[c]] + span[k[c], 0]
            link.squares = squares[c]
            link.steps += n
            since = link.since
            if counted[:, c].any():
                rows = np.flatnonzero(counted[:, c])
                signs = np.where(change[rows, c] > 0, 1, -1)
                reversals = rows[signs == -np.concatenate(([link.sign], signs[:-1]))]
                before, run, longest = -since, link.run, link.longest  # the row of the last reversal
                for row in reversals.tolist():
                    run = run + 1 if row - before <= PERIOD else 1
                    longest = max(longest, run)
                    before = row
                since = -before
                link.sign, link.run, link.longest = int(signs[-1]), run, longest
            link.since = since + n
            link.last, link.scale, link.given, link.given_rate = y[-1, c], scale[-1, c], g[-1, c], r[-1, c]
        self._flags[:n] = 0  # a slower node notes its inputs in its own rows only

    def _gather(self, which: int, n: int, first: int = 0) -> np.ndarray:
        """Rows first..n-1 of each link's input (which 0), rate (1), source (2) or derivative (3),
        as float64 by link (0 where it has none)."""
        # 1, 3: not every link has one
        found = (np.empty if which in (0, 2) else np.zeros)((n - first, len(self._columns)))
        for c, places in enumerate(self._columns):
            if places[which] is not None:
                part, i = places[which]
                found[:, c] = self._views[part][first:n, i]
        return found

    def _given(self, n: int, links: list[Link]) -> tuple[np.ndarray, np.ndarray]:
        """What each link's consumer was given over each pending step: g and r, by link. A noted
        link's values are those of the last row where its node stepped (before the block: its record's)."""
        g, r = self._gather(0, n), self._gather(1, n)
        fills = {}
        for c, link in enumerate(links):
            flag = self._columns[c][4]
            if flag is None:  # read as each step ended
                continue
            if flag not in fills:
                noted = np.where(self._flags[:n, flag] != 0, np.arange(n), -1)
                fills[flag] = np.maximum.accumulate(noted)
            noted = fills[flag]
            g[:, c] = np.where(noted >= 0, g[noted, c], link.given)
            r[:, c] = np.where(noted >= 0, r[noted, c], link.given_rate)
        return g, r

    def state(self) -> bytes:
        """The records, to be restored by `restore` (a saved Simulation state)."""
        self.flush()
        return bytes(self.links)

    def restore(self, state: bytes) -> None:
        """Back to the records of `state`.

        Parameters:
            state: what `state` returned.
        """
        ctypes.memmove(self.links, state, len(state))
        self._base = 0  # the pending steps came after it

    def defects(self) -> list[Defect]:
        """Each connection's record so far."""
        self.flush()
        return [
            Defect(
                connection=name,
                coupling=kind,
                largest=link.largest / link.scale,
                rms=math.sqrt(link.squares / link.steps) / link.scale if link.steps else 0.0,
                at=link.at if link.largest > 0 else None,
                oscillating=link.longest >= SUSTAINED,
                scale=link.scale,
                steps=link.steps,
            )
            for name, kind, (_, link) in zip(self.names, self.kinds, self.pairs)
        ]


def _defects(
    g: np.ndarray,
    r: np.ndarray,
    last: np.ndarray,
    y: np.ndarray,
    span,
    secants: np.ndarray,
    slopes: np.ndarray | None,
) -> np.ndarray:
    """The defect of each step and link (module docstring), unscaled: a held value's or a tangent's
    max(|g - y_k|, |g + r H - y_k+1|), a secant's the larger of it and |y_k+1 - y_k - H y'_k| / 4.

    Parameters:
        g: what the consumer was given at t_k, by (row and) link.
        r: its rate (0: held).
        last: y_k.
        y: y_k+1.
        span: H [s] (by row, as a column, for rows).
        secants: the columns of the secant links.
        slopes: y'_k, in the consumer's unit per second (used at `secants`; None: no secant).

    Returns:
        The defects, shaped as y.
    """
    e = np.abs(g - last)
    miss = np.abs(g + r * span - y)
    e = np.where(miss > e, miss, e)
    b = secants
    if b.size:
        bend = np.abs(y[..., b] - last[..., b] - span * slopes[..., b]) / 4.0
        e[..., b] = np.where(bend > e[..., b], bend, e[..., b])
    return e


def _real(port: Port) -> bool:
    """A scalar Real connection (one the indicator measures)."""
    return all(v.kind == "Real" and not v.shape for v in (port.output, port.input))


def verdict(defects: list[Defect]) -> str | None:
    """Why the coupling of a run with these records is not resolved, in one line; None: it is.

    Parameters:
        defects: the records.

    Returns:
        The reason, naming the worst connection, or None.
    """
    oscillating = [d for d in defects if d.oscillating]
    if oscillating:
        worst = max(oscillating, key=lambda d: d.rms)
        return (
            f"{worst.connection} oscillates at the macro step's own period (RMS defect {worst.rms:.3g} "
            f"of its scale {worst.scale:.3g}): the step does not resolve it"
        )
    over = [d for d in defects if d.rms > RMS_LIMIT and d.steps >= JUDGED_STEPS]
    if over:
        worst = max(over, key=lambda d: d.rms)
        return (
            f"{worst.connection}: RMS defect {worst.rms:.3g} of its scale {worst.scale:.3g}, over "
            f"{RMS_LIMIT:g}: the step does not resolve it"
        )
    return None
