"""The compiled stepping loop (kernel.c): the fixed-step plan run for many steps at a time in C.

Optional. `library()` compiles kernel.c on first use with the C compiler (`$CC`, else `cc`) into
the per-user cache, `<cache>/kernel/<hash of the source>/`, and loads it through ctypes; without a
compiler, or when the compilation fails, it is None and every run takes the Python path. The
environment variable QUADCOSIM_KERNEL chooses: `off` (the Python path always), `on` (the kernel
must build: an error otherwise), unset or `auto` (the kernel when it builds).

Before it is used, the kernel's struct layout (`qc_layout`: the size, offset and kind of every
field of kernel.c's structs) is checked against the ctypes mirrors here (`MIRRORS`, layout.py): a
mismatch is refused as a kernel that does not build is (None; with QUADCOSIM_KERNEL=on a
UserError), in one line naming the struct and the field.

`Kernel.bind` lowers the plan of a FixedStep algorithm (engine/plan.py) once into kernel.c's
operations (`Op`), when it holds only what kernel.c knows: the FMI 2.0 calls of the instances'
call specs (`Instance.call_specs`, fmi/instance.py) exchanging Reals, Integers, Booleans and
Strings, unit conversions of Reals. Anything else (an FMI 3.0 instance's calls, its derivatives
among them, the adaptive master, a kind of entry it does not know) gives None, and the run takes
the Python path. Strings read are copied at once into buffers the kernel keeps per String output
buffer, freed with it; when a recorder keeps Strings the kernel returns at every point, where
the recorder copies them.
Both paths make the same FMI calls with the same arguments in the same order, so their results
are the same bit for bit (tests/orchestrator/test_kernel.py runs both).

A Tolerance (algorithm.py) runs its FixedStep's plan, one phase, under its step controller in C
too (`ToleranceKernel`, kernel.c's qc_tolerate): each try spans the step the controller chose,
the coupling indicator's links give its defects, and a rejected try is undone through the FMUs'
states (fmi2GetFMUstate before each try, into the handles of the Tolerance's Snapshot, and
fmi2SetFMUstate) and a copy of the links, as Tolerance.do_step does it, decision for decision;
the tries come back to the Tolerance's step history. Without the states' calls (an FMU that
cannot give them, or an isolated one) it takes the Python path.

`Kernel.advance` returns to Python at every point where Python has work to do: an event, an
observer's next point (`Observer.next_point`: progress reports, an output grid, a paced run's
every point), a full block of a recorder, Ctrl-C (the SIGINT flag of the execution is read before
every step) and at least every 20 ms of wall time; a failed call is raised as the Python path
raises it, after the points before it were observed. The rows of every Recorder among the
observers (a run's files, and the checks' variables at every point: runs/simulation.py) are
written by the loop, each into its own block (kernel.c's `qc_track`); the one of the last point of
a call is left for the recorder to keep (`Recorder.observe`), so that an event applied there is in
it.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..compiled import build_library
from ..errors import UserError
from ..fmi.instance import CallSpec
from ..systems.coupling import Moves
from .algorithm import (
    BACK_OFF,
    FORGET,
    GROW,
    PI,
    RELAX,
    SAFETY,
    SHRINK,
    UNDER,
    ZIGZAG,
    ZIGZAG_FLOOR,
    Tolerance,
)
from .defects import AMPLITUDE, PERIOD, Link
from .layout import LayoutMismatch, check_layout, read_layout
from .observer import Recorder
from .plan import Derivatives, Entry, Get, Given, Measure, Rates, Set, Step, Transfer

SOURCE = Path(__file__).resolve().parent / "kernel.c"
ENVIRONMENT_VARIABLE = "QUADCOSIM_KERNEL"
MAX_CALL_NS = 20_000_000  # wall time of one call at most (then Ctrl-C is seen even without Python)
(
    OP_COPY_REAL,
    OP_COPY_INT,
    OP_CONVERT,
    OP_SET,
    OP_GET,
    OP_STEP,
    OP_COPY_TEXT,
    OP_GET_TEXT,
    OP_RATES,
    OP_DERIVATIVES,
    OP_SECANT,
    OP_GIVEN,
    OP_DEFECTS,
    OP_GET_STATE,
    OP_SET_STATE,
    OP_FREE_STATE,
) = range(16)


class Texts(ctypes.Structure):
    _fields_ = [
        ("text", ctypes.POINTER(ctypes.c_void_p)),
        ("size", ctypes.POINTER(ctypes.c_size_t)),
        ("n", ctypes.c_int64),
    ]


class Op(ctypes.Structure):
    _fields_ = [
        ("kind", ctypes.c_int32),
        ("slave", ctypes.c_int32),
        ("multiple", ctypes.c_int64),
        ("fn", ctypes.c_void_p),
        ("component", ctypes.c_void_p),
        ("vr", ctypes.c_void_p),
        ("count", ctypes.c_size_t),
        ("values", ctypes.c_void_p),
        ("source", ctypes.c_void_p),
        ("target_index", ctypes.c_int64),
        ("source_index", ctypes.c_int64),
        ("factor", ctypes.c_double),
        ("offset", ctypes.c_double),
        ("texts", ctypes.POINTER(Texts)),
        ("orders", ctypes.c_void_p),
        ("base", ctypes.c_void_p),
        ("base_index", ctypes.c_int64),
    ]


class Part(ctypes.Structure):
    _fields_ = [("source", ctypes.c_void_p), ("offset", ctypes.c_int64), ("size", ctypes.c_int64)]


class Track(ctypes.Structure):
    _fields_ = [
        ("block", ctypes.c_void_p),
        ("row_size", ctypes.c_int64),
        ("rows", ctypes.c_int64),
        ("row", ctypes.c_int64),
        ("parts", ctypes.POINTER(Part)),
        ("n_parts", ctypes.c_int64),
        ("commit_each", ctypes.c_int32),
    ]


class Run(ctypes.Structure):
    _fields_ = [
        ("ops", ctypes.POINTER(Op)),
        ("phases", ctypes.POINTER(ctypes.c_int64)),
        ("period", ctypes.c_int64),
        ("start", ctypes.c_double),
        ("step", ctypes.c_double),
        ("n_steps", ctypes.c_int64),
        ("span", ctypes.c_double),
        ("tracks", ctypes.POINTER(Track)),
        ("n_tracks", ctypes.c_int64),
        ("stop_at", ctypes.c_double),
        ("event_at", ctypes.c_double),
        ("end", ctypes.c_double),
        ("max_ns", ctypes.c_int64),
        ("sigint", ctypes.POINTER(ctypes.c_int)),
        ("n", ctypes.c_int64),
        ("time", ctypes.c_double),
        ("time_ns", ctypes.POINTER(ctypes.c_int64)),
        ("slave_time", ctypes.POINTER(ctypes.c_double)),
        ("done", ctypes.c_int64),
        ("written", ctypes.c_int32),
        ("failed_op", ctypes.c_int64),
        ("status", ctypes.c_int32),
    ]


class Copy(ctypes.Structure):
    _fields_ = [("live", ctypes.c_void_p), ("saved", ctypes.c_void_p), ("size", ctypes.c_int64)]


class Control(ctypes.Structure):
    _fields_ = [
        ("tolerance", ctypes.c_double),
        ("safety", ctypes.c_double),
        ("grow", ctypes.c_double),
        ("shrink", ctypes.c_double),
        ("pi_now", ctypes.c_double),
        ("pi_before", ctypes.c_double),
        ("zigzag_floor", ctypes.c_double),
        ("zigzag_limit", ctypes.c_int64),
        ("back_off", ctypes.c_double),
        ("relax", ctypes.c_double),
        ("under", ctypes.c_double),
        ("forget", ctypes.c_double),
        ("min_step", ctypes.c_double),
        ("max_step", ctypes.c_double),
        ("links", ctypes.c_void_p),
        ("kept", ctypes.c_void_p),
        ("n_links", ctypes.c_int64),
        ("orders", ctypes.c_void_p),
        ("lagged", ctypes.c_void_p),
        ("rollback", ctypes.c_int64),
        ("states", ctypes.c_int64),
        ("n_slaves", ctypes.c_int64),
        ("copies", ctypes.POINTER(Copy)),
        ("n_copies", ctypes.c_int64),
        ("limit", ctypes.c_double),
        ("h", ctypes.c_double),
        ("ceiling", ctypes.c_double),
        ("unstable", ctypes.c_double),
        ("previous", ctypes.c_double),
        ("excess", ctypes.c_double),
        ("signs", ctypes.c_void_p),
        ("zigzag", ctypes.c_void_p),
        ("rejected", ctypes.c_int64),
        ("over", ctypes.c_int64),
        ("history", ctypes.POINTER(ctypes.c_double)),
        ("history_n", ctypes.c_int64),
        ("history_size", ctypes.c_int64),
    ]


#: kernel.c's structs -> their ctypes mirrors, checked against the kernel's layout when it loads.
MIRRORS = {
    "qc_texts": Texts,
    "qc_op": Op,
    "qc_link": Link,
    "qc_part": Part,
    "qc_track": Track,
    "qc_run": Run,
    "qc_copy": Copy,
    "qc_control": Control,
}

_LOADED: dict[str, object] = {}  # the source's hash -> the loaded library (or why it cannot be used)
#: The String copies of each String output buffer the kernel reads, by the buffer's id (freed with it).
_TEXTS: dict[int, Texts] = {}


def library():
    """The kernel's library (ctypes.PyDLL), compiled, loaded and checked on first use; None when it
    cannot be had or QUADCOSIM_KERNEL=off. With QUADCOSIM_KERNEL=on, a kernel that does not build,
    or whose layout does not match the mirrors here, is a UserError."""
    choice = os.environ.get(ENVIRONMENT_VARIABLE, "auto").strip().lower()
    if choice not in ("auto", "on", "off"):
        raise UserError(f"{ENVIRONMENT_VARIABLE}={choice!r}: expected auto, on or off")
    if choice == "off":
        return None
    digest = hashlib.sha256(SOURCE.read_bytes()).hexdigest()
    if digest not in _LOADED:
        try:
            _LOADED[digest] = _load()
        except OSError as error:
            _LOADED[digest] = "does not build: " + " ".join(str(error).split())
        except LayoutMismatch as error:
            _LOADED[digest] = f"does not match kernel.py: {error}"
    found = _LOADED[digest]
    if isinstance(found, str):
        if choice == "on":
            raise UserError(f"{ENVIRONMENT_VARIABLE}=on, but the stepping kernel {found}")
        return None
    return found


def _load():
    """kernel.c built and loaded, its layout checked; OSError when it does not build, LayoutMismatch."""
    # PyDLL: the loop holds the GIL, so that a pythonfmu FMU's call finds it taken by its thread
    dll = ctypes.PyDLL(str(build_library(SOURCE)))
    check_layout(read_layout(dll), MIRRORS)
    advance = dll.qc_advance
    advance.argtypes, advance.restype = [ctypes.POINTER(Run)], ctypes.c_int
    tolerate = dll.qc_tolerate
    tolerate.argtypes, tolerate.restype = [ctypes.POINTER(Run), ctypes.POINTER(Control)], ctypes.c_int
    dll.qc_texts_free.argtypes, dll.qc_texts_free.restype = [ctypes.POINTER(Texts)], None
    dll.qc_control_free.argtypes, dll.qc_control_free.restype = [ctypes.POINTER(Control)], None
    return dll


def _address(array) -> int:
    return ctypes.addressof(array)


class Kernel:
    """A FixedStep plan bound to kernel.c, with the recorders it writes."""

    @classmethod
    def bind(cls, algorithm, observers, sigint) -> Kernel | None:
        """The kernel for this execution.

        Parameters:
            algorithm: the execution's algorithm (a FixedStep's plan runs; a Tolerance's, its
                FixedStep's, under its step controller: ToleranceKernel).
            observers: its observers (the Recorders among them are written by the kernel).
            sigint: its Ctrl-C handler.

        Returns:
            The Kernel, or None: no kernel, or a plan it cannot run.
        """
        plan = getattr(_fixed(algorithm), "plan", None)
        if plan is None:
            return None
        slaves = [node.slave for node in algorithm.nodes]
        recorders = [o for o in observers if isinstance(o, Recorder)]
        dll = library()
        if dll is None:
            return None
        index = {id(s): k for k, s in enumerate(slaves)}
        try:
            phases = [
                [
                    op
                    for entry in phase
                    for op in _lower(dll, entry, -1 if entry.node is None else index[id(entry.node.slave)])
                ]
                for phase in plan
            ]
            if isinstance(algorithm, Tolerance):
                states = _states(algorithm)
                return ToleranceKernel(dll, algorithm, slaves, recorders, sigint, phases, states)
        except _Unsupported:
            return None
        return cls(dll, algorithm, slaves, recorders, sigint, phases)

    def __init__(
        self,
        dll,
        algorithm,
        slaves,
        recorders: list[Recorder],
        sigint,
        phases: list[list[Lowered]],
        more: list[Lowered] = (),
    ):
        """`more`: operations after the phases' (ToleranceKernel's FMU-state calls)."""
        self._dll = dll
        self.algorithm, self.slaves, self.recorders = algorithm, slaves, recorders
        self._fixed = fixed = _fixed(algorithm)
        # Strings recorded: back to Python at every point, where the recorder copies them
        self._every_point = any(recorder.has_texts for recorder in recorders)
        ops = [op for phase in phases for op in phase] + list(more)
        starts = [0]
        for phase in phases:
            starts.append(starts[-1] + len(phase))
        self._ops = (Op * max(1, len(ops)))(*(lowered.op for lowered in ops))
        self._phases = (ctypes.c_int64 * len(starts))(*starts)
        self._time_ns = (ctypes.c_int64 * len(slaves))()
        self._slave_time = (ctypes.c_double * len(slaves))()
        self._functions = [(slaves[o.op.slave], o.function) for o in ops]  # what a failure names
        run = self.run = Run()
        run.ops, run.phases, run.period = self._ops, self._phases, fixed.period
        run.start, run.step = fixed.start, fixed.step
        run.n_steps = -1 if fixed.n_steps == float("inf") else fixed.n_steps
        run.max_ns, run.sigint = MAX_CALL_NS, ctypes.pointer(sigint.flag)
        run.time_ns, run.slave_time = self._time_ns, self._slave_time
        self._kept = []  # each recorder's block and parts, kept alive: the loop writes them
        self._tracks = (Track * max(1, len(recorders)))(*map(self._track, recorders))
        run.tracks, run.n_tracks = self._tracks, len(recorders)
        self._recorded = tuple(zip(self._tracks, recorders))  # views of the array, made once
        self._failure: tuple | None = None  # a failed call after steps that were returned first

    def _track(self, recorder: Recorder) -> Track:
        """The kernel's view of a recorder's block."""
        block, row_size, parts, commit_each = recorder.layout()
        view = (ctypes.c_char * len(block)).from_buffer(block)
        array = (Part * max(1, len(parts)))(*(Part(a, o, s) for a, o, s in parts))
        self._kept.append((view, array))
        return Track(_address(view), row_size, recorder.chunk_rows, 0, array, len(parts), int(commit_each))

    def advance(
        self, t: float, end: float, event_at: float, stop_at: float, limit: float = math.inf
    ) -> float | None:
        """Steps from t while t < end, up to the first point at or past `event_at` or `stop_at`.

        It stops early too at a full block of a recorder, Ctrl-C, or after 20 ms.

        Parameters:
            t: the current time [s].
            end: the time it steps towards [s].
            event_at: the time of the next event [s].
            stop_at: the next point Python has work at (an observer's) [s].
            limit: the latest time a step may reach (a Tolerance's do_step limit; it returns
                there) [s].

        Returns:
            The point reached [s]; None when Ctrl-C came before any step.

        Raises:
            InstanceError: a failed call, as the instance raises for it.
            Terminated: likewise.
        """
        if self._failure is not None:
            slave, function, status = self._failure
            self._failure = None
            slave.failed(function, status)
        run, fixed, slaves, recorded = self.run, self._fixed, self.slaves, self._recorded
        if self._every_point:
            stop_at = -math.inf
        run.time, run.end, run.event_at, run.stop_at, run.n = t, end, event_at, stop_at, fixed.n
        for k, slave in enumerate(slaves):
            self._slave_time[k] = slave.time
            self._time_ns[k] = 0
        for track, recorder in recorded:
            track.row = recorder.slot()
        status = self._steps(limit)
        done = run.done
        fixed.n = run.n
        self.algorithm.steps += done
        for k, slave in enumerate(slaves):
            slave.time = self._slave_time[k]
            slave.time_ns += self._time_ns[k]
        for track, recorder in recorded:
            recorder.written(track.row, bool(run.written))
        if status:
            failure = (*self._functions[run.failed_op], status)
            if not done:
                failure[0].failed(*failure[1:])
            self._failure = failure  # raised at the next call, once the points before it are observed
        return run.time if done else None

    def _steps(self, limit: float) -> int:
        """The loop's call (the run set up); its status."""
        return self._dll.qc_advance(self.run)


class ToleranceKernel(Kernel):
    """A Tolerance's FixedStep plan under its step controller, both in kernel.c (qc_tolerate): the
    same calls, the same arithmetic and the same decisions as Tolerance.do_step, bit for bit. The
    controller's state is the Tolerance's, copied into the kernel's Control before each call and
    back after it (so that a Simulation's saved position holds it)."""

    def __init__(self, dll, tolerance: Tolerance, slaves, recorders, sigint, phases, states: list[Lowered]):
        super().__init__(dll, tolerance, slaves, recorders, sigint, phases, states)
        indicator, n = tolerance.indicator, len(tolerance.indicator)
        self._orders = (ctypes.c_double * max(1, n))(*tolerance.orders)
        self._lagged = (ctypes.c_double * max(1, n))(*map(float, tolerance.lagged))
        self._kept_links = (Link * max(1, n))()
        self._signs = (ctypes.c_double * max(1, n))()
        self._zigzag = (ctypes.c_int64 * max(1, n))()
        self._signs_view = np.ctypeslib.as_array(self._signs)[:n]
        self._zigzag_view = np.ctypeslib.as_array(self._zigzag)[:n]
        snapshot = tolerance.snapshot
        copies = [] if snapshot is None else list(zip(snapshot.live, snapshot.saved))
        self._copies = (Copy * max(1, len(copies)))(
            *(Copy(_address(live), _address(saved), ctypes.sizeof(live)) for live, saved in copies)
        )
        c = self.control = Control()
        c.tolerance, c.safety, c.grow, c.shrink = tolerance.tolerance, SAFETY, GROW, SHRINK
        c.pi_now, c.pi_before = PI
        c.zigzag_floor, c.zigzag_limit, c.back_off, c.relax = ZIGZAG_FLOOR, ZIGZAG, BACK_OFF, RELAX
        c.under, c.forget = UNDER, FORGET
        c.min_step, c.max_step = tolerance.min_step, tolerance.max_step
        c.links, c.kept, c.n_links = _address(indicator.links), _address(self._kept_links), n
        c.orders, c.lagged = _address(self._orders), _address(self._lagged)
        c.rollback, c.n_slaves = int(tolerance.rollback), len(slaves) if tolerance.rollback else 0
        c.states = sum(map(len, phases))  # the first state operation's index
        c.copies, c.n_copies = self._copies, len(copies)
        c.signs, c.zigzag = _address(self._signs), _address(self._zigzag)
        weakref.finalize(self, dll.qc_control_free, c)

    def _steps(self, limit: float) -> int:
        tolerance, c = self.algorithm, self.control
        c.limit, c.h, c.ceiling, c.unstable = limit, tolerance.h, tolerance.ceiling, tolerance.unstable
        c.previous, c.excess = tolerance.previous, tolerance.excess
        c.rejected, c.over = tolerance.rejected_steps, tolerance.over
        self._signs_view[:] = tolerance.signs
        self._zigzag_view[:] = tolerance.zigzag
        status = self._dll.qc_tolerate(self.run, c)
        tolerance.h, tolerance.ceiling, tolerance.unstable = c.h, c.ceiling, c.unstable
        tolerance.previous, tolerance.excess = c.previous, c.excess
        tolerance.rejected_steps, tolerance.over = c.rejected, c.over
        tolerance.signs = self._signs_view.copy()
        tolerance.zigzag = self._zigzag_view.copy()
        if c.history_n:
            tried = np.ctypeslib.as_array(c.history, shape=(c.history_n, 3)).tolist()
            tolerance.history.extend((t, span, bool(accepted)) for t, span, accepted in tried)
            c.history_n = 0
        return status


def _fixed(algorithm):
    """The FixedStep whose plan the kernel runs: the algorithm's own, or a Tolerance's."""
    return algorithm.inner if isinstance(algorithm, Tolerance) else algorithm


#: A node's FMU-state operations, in the order kernel.c finds them (qc_control's `states`).
_STATE_CALLS = ((OP_FREE_STATE, "free_state"), (OP_GET_STATE, "get_state"), (OP_SET_STATE, "set_state"))


def _states(tolerance: Tolerance) -> list[Lowered]:
    """The FMU-state operations of a Tolerance's step controller: per node, in stepping order,
    OP_FREE_STATE, OP_GET_STATE and OP_SET_STATE on the node's handle of its Snapshot (none
    without rollback)."""
    if not tolerance.rollback:
        return []
    specs = [[node.slave.call_specs(kind) for _, kind in _STATE_CALLS] for node in tolerance.nodes]
    if any(spec is None or spec[0].fmi != 2 for calls in specs for spec in calls):
        raise _Unsupported  # before the Snapshot's handles are taken: the Python path keeps its own
    found = []
    for k, (calls, handle) in enumerate(zip(specs, tolerance.snapshot.handles())):
        for (code, _), (spec,) in zip(_STATE_CALLS, calls):
            op = Op(kind=code, slave=k, fn=spec.function, component=spec.component, values=_address(handle))
            found.append(Lowered(op, spec.name))
    return found


#: The copy of an element of each FMI 2.0 value type (fmi2Real, fmi2Integer and fmi2Boolean, fmi2String).
_COPY = {ctypes.c_double: OP_COPY_REAL, ctypes.c_int: OP_COPY_INT, ctypes.c_char_p: OP_COPY_TEXT}


def _copy_kind(dst, src) -> int:
    """The operation that copies an element of array `src` into one of `dst`."""
    if dst._type_ is not src._type_ or dst._type_ not in _COPY:
        raise _Unsupported
    return _COPY[dst._type_]


def _texts(dll, buffer) -> Texts:
    """The String copies of a String output buffer, made once and freed with the buffer."""
    texts = _TEXTS.get(id(buffer))
    if texts is None:
        n = len(buffer)
        texts = _TEXTS[id(buffer)] = Texts((ctypes.c_void_p * n)(), (ctypes.c_size_t * n)(), n)
        weakref.finalize(buffer, _free_texts, dll, id(buffer))
    return texts


def _free_texts(dll, key: int) -> None:
    dll.qc_texts_free(_TEXTS.pop(key))


@dataclass(frozen=True)
class Lowered:
    """One of the kernel's operations, with the FMI function it calls (what a failure names)."""

    op: Op
    function: str


#: The call specs (`Instance.call_specs`) of each kind of entry that makes FMI calls.
_SPECS = {Set: "set", Get: "get", Step: "step", Rates: "rates", Derivatives: "derivatives"}


def _lower(dll, entry: Entry, slave: int) -> list[Lowered]:
    """The kernel's operations of one entry of the plan (its node's slave the `slave`-th), each with
    the FMI function it calls; _Unsupported for an entry kernel.c cannot run."""
    if isinstance(entry, Transfer):
        return _moves(slave, entry.moves, entry.multiple)
    if isinstance(entry, (Given, Measure)):
        return [_indicator(entry, slave)]
    kind = _SPECS.get(type(entry))
    if kind is None:
        raise _Unsupported
    specs = entry.node.slave.call_specs(kind)
    if specs is None or any(spec.fmi != 2 for spec in specs):  # kernel.c makes FMI 2.0 calls only
        raise _Unsupported
    if kind in ("rates", "derivatives"):
        code = OP_RATES if kind == "rates" else OP_DERIVATIVES
        return [Lowered(_call(code, slave, spec, orders=_address(spec.orders)), spec.name) for spec in specs]
    if kind == "step":
        step = specs[0]
        op = Op(
            kind=OP_STEP, slave=slave, multiple=entry.multiple, fn=step.function, component=step.component
        )
        return [Lowered(op, step.name)]
    found = []
    for spec in specs:
        op = _call(OP_SET if kind == "set" else OP_GET, slave, spec)
        if kind == "get" and spec.buffer._type_ is ctypes.c_char_p:
            op.kind, op.texts = OP_GET_TEXT, ctypes.pointer(_texts(dll, spec.buffer))
        elif spec.buffer._type_ not in _COPY:
            raise _Unsupported
        found.append(Lowered(op, spec.name))
    return found


def _call(code: int, slave: int, spec: CallSpec, **more) -> Op:
    """The operation of one batched FMI call of slave index `slave`."""
    return Op(
        kind=code,
        slave=slave,
        fn=spec.function,
        component=spec.component,
        vr=_address(spec.vr),
        count=spec.count,
        values=_address(spec.buffer),
        **more,
    )


def _moves(slave: int, moves: Moves, multiple: int) -> list[Lowered]:
    """The operations of values moved: copies, conversions of Reals, secants (over `multiple` steps)."""
    found = [Lowered(_move(_copy_kind(c.target, c.source), slave, c), "copy") for c in moves.copies]
    for c in moves.conversions:
        if c.target._type_ is not ctypes.c_double or c.source._type_ is not ctypes.c_double:
            raise _Unsupported
        found.append(Lowered(_move(OP_CONVERT, slave, c, factor=c.factor, offset=c.offset), "copy"))
    for c in moves.secants:
        op = Op(
            kind=OP_SECANT,
            slave=slave,
            multiple=multiple,
            values=_address(c.rates),
            target_index=c.k,
            source=_address(c.source),
            source_index=c.i,
            factor=c.factor,
            offset=c.offset,
            base=_address(c.target),
            base_index=c.j,
        )
        found.append(Lowered(op, "secant"))
    return found


def _indicator(entry: Given | Measure, slave: int) -> Lowered:
    """The operation of a coupling indicator's entry (defects.py), on its Links; slave -1 (Measure):
    its time goes to no instance."""
    indicator = entry.indicator
    if not all(
        array._type_ is ctypes.c_double
        for end in indicator.ends
        for array in (end.source, end.input, end.rate, end.derivative)
        if array is not None
    ):
        raise _Unsupported
    links = _address(indicator.links)
    if isinstance(entry, Given):
        op = Op(kind=OP_GIVEN, slave=slave, values=links, target_index=entry.first, count=entry.count)
    else:
        op = Op(
            kind=OP_DEFECTS,
            slave=slave,
            multiple=1,
            values=links,
            count=len(indicator),
            factor=AMPLITUDE,
            base_index=PERIOD,
        )
    return Lowered(op, "defects")


def _move(code: int, slave: int, move, **more) -> Op:
    """The operation of a copy or a conversion `move`: target[j] from source[i]."""
    return Op(
        kind=code,
        slave=slave,
        values=_address(move.target),
        source=_address(move.source),
        target_index=move.j,
        source_index=move.i,
        **more,
    )


class _Unsupported(Exception):
    """A plan entry kernel.c cannot run."""
