"""Master algorithms: they move values between slaves and step them, nothing else.

At the start and after every event, the coupled system is made consistent: the outputs of
instances without feedthrough are those of their state, and the instances with feedthrough are
given their inputs and asked for their outputs, in stepping order (`communicate`). Gauss-Seidel
(and Jacobi with feedthrough `resolve`) also does so at every communication point t_k. Then a
step:
  - Gauss-Seidel: in stepping order (coupling.py), each instance gets its inputs from the latest
    outputs (of t_k+1 for the instances that already stepped), steps, and its outputs are read;
  - Jacobi (libcosim's fixed-step algorithm, feedthrough `lag`): every instance, feedthrough ones
    included, gets its inputs from the outputs read after the previous step, all step, all outputs
    are read. A feedthrough instance's outputs are thus those of its inputs of t_k, seen by the
    others one step later;
  - Jacobi with feedthrough `resolve` (OMSimulator's SystemWC): at every communication point the
    feedthrough instances are made consistent as Gauss-Seidel makes them, in stepping order (each
    gets its inputs from the outputs of t_k, gives its outputs before it steps); then every other
    instance gets its inputs from those outputs of t_k and all step. So no output of t_k is seen
    late, and no instance sees another's output of t_k+1;
  - adaptive: Gauss-Seidel steps with the step size chosen by step doubling: one step of H and two
    of H/2 from the same saved FMU states; the difference of the exchanged variables, scaled by
    atol + rtol |x|, is the error estimate. A step with error > 1 is rolled back through
    fmi2SetFMUstate and retried smaller (`rejected_steps`). The two half steps are kept; the second
    spans from the midpoint to the step's end itself, so that the FMUs end where the master does.
Step multiples (fixed-step masters): an instance with multiple m steps every m-th macro step over
m h, with its inputs held from its own communication point; its outputs change only at its own
communication points (zero-order hold, like a digital controller sampled at 1/(m h)).
The grid (fixed-step masters): the communication points are t_j = start + j h, and a step from
t_k spans t_(k+m) - t_k (`FixedStep.span`), not m h, so that an FMU that steps to t_k + span
ends on the master's point t_(k+m) exactly, bit for bit, as fmpy does.

Couplings (fixed-step masters): `constant` holds every input over the step, as above. With
`derivatives`, the connections both ends can pass as ramps (coupling.py, `interpolate`) carry a
value and a rate (fmi2SetRealInputDerivatives), the others are held. Each macro step then begins
with the derivative pass at t_k: the instances without feedthrough, then those with, each in
stepping order, get their inputs (Jacobi lagging: every instance; Gauss-Seidel and Jacobi
resolving: those without feedthrough, the others had theirs at the communication point), the
rates of their ramps when every source's derivative is already fresh in the pass, and give their
output derivatives (fmi2GetRealOutputDerivatives). So each derivative is that of the system at
t_k: the body's accelerations use the rotor speeds' rates of t_k, which come from the voltages of
t_k. Then:
  - Gauss-Seidel: in stepping order, an instance whose source stepped already takes the secant
    from its input's value at t_k to that source's new output; any other ramp is the tangent, the
    source's derivative at t_k;
  - Jacobi: every ramp is the tangent at t_k (an extrapolation), all step.
An instance sets its rates once or twice a step (in the pass, and again before it steps when a
secant or a derivative later in the pass changes them); each instance gets its derivatives once.
Without a ramp in the system the plan is that of `constant`, call for call.
"""

from __future__ import annotations

import math
from math import lcm

import numpy as np

from ..errors import RunError, UserError, named
from ..results.outcome import Defect
from ..systems.coupling import Node, interpolate
from ..systems.system import FEEDTHROUGHS
from .defects import Indicator
from .plan import (
    Call,
    Derivatives,
    Entry,
    Get,
    Given,
    Hold,
    Measure,
    Pull,
    Rates,
    Set,
    Slopes,
    Step,
    Tangents,
)
from .snapshot import Snapshot

MASTERS = ("gauss-seidel", "jacobi", "adaptive")
COUPLINGS = ("constant", "derivatives")


class Algorithm:
    """Common set-up: the nodes in stepping order and the macro step."""

    name = ""
    coupling = "constant"
    feedthrough = "resolve"  # how direct feedthrough is treated (FEEDTHROUGHS): resolved, but Jacobi's lag

    def __init__(self):
        self.nodes: list[Node] = []
        self.rejected_steps = 0
        self.steps = 0
        self.interpolated: list[str] = []  # the connections passed as ramps (`derivatives`)

    def setup(
        self, nodes: list[Node], start: float, stop: float, step: float, multiples: dict[int, int]
    ) -> None:
        """Bind to the nodes (in stepping order).

        Parameters:
            nodes: the nodes, in stepping order.
            start: the start time [s].
            stop: the stop time [s].
            step: the macro step [s].
            multiples: node index -> its step multiple.
        """
        self.nodes = nodes
        self.start, self.stop, self.step = start, stop, step
        self.multiples = [multiples.get(node.index, 1) for node in nodes]

    def initialize(self) -> None:
        """After initialisation mode: read every output, then make the feedthrough consistent."""
        for node in self.nodes:
            node.slave.get_outputs()
        self.communicate()

    def communicate(self) -> None:
        """Feedthrough instances at their communication point: set inputs, read outputs, in order."""
        for node in self.nodes:
            if node.feedthrough:
                node.pull()
                node.slave.set_inputs()
                node.slave.get_outputs()

    def do_step(self, t: float, limit: float) -> float:
        """Advance the system from t, never beyond `limit`.

        Parameters:
            t: the current time [s].
            limit: the latest time to reach [s].

        Returns:
            The new time [s].
        """
        raise NotImplementedError

    def position(self) -> dict:
        """The counters that say where the algorithm is (for `seek` after a restored state)."""
        return {"steps": self.steps, "rejected_steps": self.rejected_steps}

    def seek(self, position: dict) -> None:
        """Back to a `position` taken before.

        Parameters:
            position: what `position` returned.
        """
        self.__dict__.update(position)

    def close(self) -> None:
        """Free what the algorithm holds in the slaves (they are still alive)."""

    def defects(self) -> list[Defect]:
        """Each Real connection's coupling defect so far (defects.py; none: the adaptive master)."""
        return []

    def step_control(self) -> tuple[str | None, list[tuple[float, float, bool]], int]:
        """How a step over a tolerance is handled (None: no tolerance), the steps tried (t [s], H [s],
        accepted) and how many were kept over it (Tolerance)."""
        return None, [], 0


def _divides(span: float, step: float) -> bool:
    n = round(span / step)
    return n >= 1 and abs(n * step - span) <= 1e-9 * max(1.0, span)


def whole_steps(start: float, stop: float, step: float) -> int:
    """The number of fixed steps of `step` from `start` to `stop`.

    Parameters:
        start: the start time [s].
        stop: the stop time [s].
        step: the step [s].

    Returns:
        The number of steps.

    Raises:
        UserError: `step` does not divide the span, naming the nearest steps of two significant
            digits that do.
    """
    span = stop - start
    if _divides(span, step):
        return round(span / step)
    e = math.floor(math.log10(step))
    fits = [c for d in (e - 2, e - 1, e) for k in range(10, 100) if _divides(span, c := float(f"{k}e{d}"))]
    nearest = [f"{max(c for c in fits if c < step):g} s"] if any(c < step for c in fits) else []
    nearest += [f"{min(c for c in fits if c > step):g} s"] if any(c > step for c in fits) else []
    hint = f": a step of {' or '.join(nearest)} does" if nearest else ""
    raise UserError(f"step {step:g} s does not divide {start:g}..{stop:g} s into whole steps{hint}")


class FixedStep(Algorithm):
    """Gauss-Seidel or Jacobi with a fixed macro step and per-instance step multiples.

    The work of each macro step is precomputed per phase n mod lcm(multiples): `plan[p]` is what
    phase p does in order, typed entries (plan.py): `Pull` (the node's input copies), `Set` (its
    fmi2Set* calls), `Step` (its fmi2DoStep over its multiple of the step) and `Get` (its fmi2Get*
    calls); with the derivative coupling also `Hold` (the copies of the connections that are no
    ramps), `Tangents` and `Slopes` (the ramps' rates; a slope's secant over the step), `Rates`
    (fmi2SetRealInputDerivatives) and `Derivatives` (fmi2GetRealOutputDerivatives). A timed entry
    is called with the time and its span of the step. The Python path runs it as bound methods
    (`calls`, no look-ups in the step loop), the compiled kernel (kernel.py) as C operations.
    Jacobi with `resolve` needs no entry of its own: its feedthrough nodes take Gauss-Seidel's
    entries (`_resolved`).
    """

    def __init__(self, jacobi: bool = False, coupling: str = "constant", resolve: bool = False):
        super().__init__()
        if coupling not in COUPLINGS:
            raise UserError(f"coupling {coupling!r}: expected one of {', '.join(COUPLINGS)}")
        self.jacobi = jacobi
        self.coupling = coupling
        self.name = "jacobi" if jacobi else "gauss-seidel"
        self.resolve = resolve or not jacobi  # Gauss-Seidel always resolves feedthrough
        self.feedthrough = "resolve" if self.resolve else "lag"

    def _resolved(self, node: Node) -> bool:
        """Whether the node is made consistent at its communication points (a feedthrough node,
        unless Jacobi lags): its inputs set and outputs read there, not around its step."""
        return node.feedthrough and self.resolve

    def setup(self, nodes, start, stop, step, multiples):
        super().setup(nodes, start, stop, step, multiples)
        if math.isinf(stop):  # no stop time: step as long as asked
            n_steps = math.inf
        else:
            n_steps = whole_steps(start, stop, step)
        self.n_steps = n_steps
        self.n = 0
        self.period = lcm(*self.multiples)
        if self.period > 10_000:
            raise UserError(f"step multiples {self.multiples} repeat only every {self.period} steps")
        if self.coupling == "derivatives":
            every = {node.index for node, m in zip(nodes, self.multiples) if m == 1}
            self.interpolated = interpolate(nodes, every, self._stepped_before())
        self._first, self._rated = self._derivative_pass()
        phases = [self._phase(p) for p in range(self.period)]
        self.indicator = Indicator(nodes, _inputs_change_before_the_end(phases))
        self.plan = [self._measured(phase) for phase in phases]
        self.calls = [tuple(Call.of(entry) for entry in phase) for phase in self.plan]

    def _stepped_before(self) -> dict[int, frozenset[int]]:
        """Gauss-Seidel: per node, the nodes that step every macro step before it and are read at
        once (their outputs are then those of t_k+1); Jacobi: none."""
        if self.jacobi:
            return {}
        found, before = {}, set()
        for node, m in zip(self.nodes, self.multiples):
            found[node.index] = frozenset(before)
            if not node.feedthrough and m == 1:
                before.add(node.index)
        return found

    def _derivative_pass(self) -> tuple[list[Entry], set[int]]:
        """The entries of the derivative pass that begins every macro step (none without ramps),
        and the nodes that set their rates in it."""
        joined = [n for n in self.nodes if n.ramps or n.differentiates]
        entries, fresh, rated = [], set(), set()
        for node in [n for n in joined if not n.feedthrough] + [n for n in joined if n.feedthrough]:
            if not self._resolved(node):
                entries += [Pull(node), Set(node)]
            if node.ramps and node.differentiates and {p.source for p in node.ramps} <= fresh:
                entries += [Tangents(node), Rates(node)]
                rated.add(node.index)
            if node.differentiates:
                entries.append(Derivatives(node))
                fresh.add(node.index)
        return entries, rated

    def _phase(self, p: int) -> tuple[Entry, ...]:
        """The entries of macro steps n = p mod period, in order."""
        pulls, steps, gets, after = list(self._first), [], [], []
        joined = {entry.node.index for entry in self._first}
        changed: set[int] = set()  # Gauss-Seidel: nodes whose outputs are already those of t_k+1
        for k, node in enumerate(self.nodes):
            m = self.multiples[k]
            if p % m:
                continue
            read_now = not node.feedthrough and m == 1
            # a ramp's rate from a derivative later in the pass, or a secant: set before the step
            late = node.ramps and (node.index not in self._rated or node.stepped)
            rates = [Slopes(node), Rates(node)] if late else []
            if self.jacobi:  # every input from the outputs read at t_k: all set before anyone steps
                if node.index not in joined and not self._resolved(node):
                    pulls += [Pull(node), Set(node)]
                pulls += rates
                steps.append(Step(node, m))
                if m == 1 and not self._resolved(node):
                    gets.append(Get(node))
            else:
                if node.index in joined:  # inputs set in the pass; a ramp keeps its value of t_k
                    if node.sources & changed and node.held:
                        steps += [Hold(node), Set(node)]
                # feedthrough instances got their inputs in `communicate`; again only if a source moved on
                elif not node.feedthrough or node.sources & changed:
                    steps += [Pull(node), Set(node)]
                steps += rates
                steps.append(Step(node, m))
                if read_now:
                    steps.append(Get(node))
                    changed.add(node.index)
        q = (p + 1) % self.period
        for k, node in enumerate(self.nodes):  # a slower instance's outputs change at its own next point
            if not self._resolved(node) and self.multiples[k] > 1 and q % self.multiples[k] == 0:
                after.append(Get(node))
        for k, node in enumerate(self.nodes):
            if self._resolved(node) and q % self.multiples[k] == 0:
                after += [Pull(node), Set(node), Get(node)]
        return tuple(pulls + steps + gets + after)

    def _measured(self, phase: tuple[Entry, ...]) -> tuple[Entry, ...]:
        """A phase with the coupling indicator's entries (defects.py): `Given` right before a node
        steps whose inputs change again before the step ends, `Measure` at the end; the FMI calls
        and the values they see are unchanged."""
        indicator, found = self.indicator, []
        if not len(indicator):
            return phase
        for entry in phase:
            if isinstance(entry, Step) and entry.node.index in indicator.noted:
                found.append(Given(entry.node, indicator, *indicator.first[entry.node.index]))
            found.append(entry)
        return (*found, Measure(indicator))

    def communicate(self) -> None:
        for k, node in enumerate(self.nodes):
            if node.feedthrough and self.n % self.multiples[k] == 0:
                node.pull()
                node.slave.set_inputs()
                node.slave.get_outputs()
        self.indicator.rebase()  # the producers' outputs of the point, as the next step starts from

    def defects(self) -> list[Defect]:
        return self.indicator.defects()

    def position(self) -> dict:
        return {**super().position(), "n": self.n, "defects": self.indicator.state()}

    def seek(self, position: dict) -> None:
        position = dict(position)
        self.indicator.restore(position.pop("defects"))
        super().seek(position)

    def span(self, n: int, m: int) -> float:
        """The span of a step of m macro steps from point n: t_(n+m) - t_n, the points t_j = start +
        j h (as fmpy computes them), n + m cut at the last step; kernel.c's span_of is its twin.

        So t_n + span lands on the grid point t_(n+m) itself (the difference of two points within
        a factor 2 of each other is exact), where t_n + m h can miss it by a rounding.

        Parameters:
            n: the macro step's number (the point it starts from).
            m: the step multiple.

        Returns:
            The span [s].
        """
        start, h = self.start, self.step
        return (start + min(n + m, self.n_steps) * h) - (start + n * h)

    def do_step(self, t: float, limit: float) -> float:
        n, span = self.n, self.span
        for call in self.calls[n % self.period]:
            if call.multiple:
                call.fn(t, span(n, call.multiple))
            else:
                call.fn()
        self.n = n + 1
        self.steps += 1
        return self.start + self.n * self.step


class Adaptive(Algorithm):
    """Gauss-Seidel with the communication step chosen by step doubling and rollback of rejects."""

    name = "adaptive"

    def __init__(
        self, rtol: float = 1e-4, atol: float = 1e-6, min_step: float = 1e-7, max_step: float | None = None
    ):
        super().__init__()
        self.rtol, self.atol, self.min_step, self.max_step = rtol, atol, min_step, max_step
        self.snapshot: Snapshot | None = None  # made by setup

    def setup(self, nodes, start, stop, step, multiples):
        if any(m != 1 for m in multiples.values()):
            raise UserError(
                "the adaptive master steps every instance together: step multiples need "
                f"{named('master', 'gauss-seidel', 'jacobi')}",
                "master",
                "adaptive",
            )
        missing = [n.slave.name for n in nodes if not n.slave.info.can_get_and_set_state]
        if missing:
            raise UserError(
                f"{named('master', 'adaptive')} rolls back rejected steps through fmi2GetFMUstate/"
                "fmi2SetFMUstate, which "
                + ", ".join(
                    f"{name} ({next(n.slave.info.label() for n in nodes if n.slave.name == name)})"
                    for name in missing
                )
                + " does not offer (canGetAndSetFMUstate is false); use "
                + named("master", "gauss-seidel", "jacobi"),
                "master",
                "adaptive",
            )
        super().setup(nodes, start, stop, step, multiples)
        self.h = step
        self.max_step = self.max_step or 100.0 * step
        self.snapshot = Snapshot(nodes)
        links = [m for node in nodes for m in node.links.copies + node.links.conversions]
        self.watch = []  # (view of a Real output buffer, indices of its connected outputs)
        for node in nodes:
            real = node.slave.output_batch("Real")
            used = sorted({m.i for m in links if real is not None and m.source is real.values})
            if used:
                self.watch.append((np.ctypeslib.as_array(real.values), np.array(used)))

    def position(self) -> dict:
        return {**super().position(), "h": self.h}

    def close(self) -> None:
        if self.snapshot is not None:
            self.snapshot.free()

    def _gauss_seidel(self, t: float, h: float):
        for node in self.nodes:
            if not node.feedthrough:
                node.pull()
                node.slave.set_inputs()
            node.slave.do_step(t, h)
            if not node.feedthrough:
                node.slave.get_outputs()
        self.communicate()

    def _exchanged(self):
        return np.concatenate([view[idx] for view, idx in self.watch]) if self.watch else np.zeros(0)

    def do_step(self, t: float, limit: float) -> float:
        while True:
            H = min(self.h, limit - t)
            landing = limit - (t + H) < 1e-3 * H  # do not leave a sliver before the limit
            if landing:
                H = limit - t
            end = limit if landing else t + H
            self.snapshot.save()
            self._gauss_seidel(t, H)
            big = self._exchanged()
            self.snapshot.restore(t)
            mid = t + H / 2
            self._gauss_seidel(t, H / 2)
            self._gauss_seidel(mid, end - mid)  # lands on `end` itself, not on mid + H / 2
            small = self._exchanged()
            scale = self.atol + self.rtol * np.maximum(np.abs(big), np.abs(small))
            error = float(np.max(np.abs(big - small) / scale)) if big.size else 0.0
            if not math.isfinite(error):
                error = math.inf
            factor = 0.9 / math.sqrt(error) if error > 0 else 2.0  # the local coupling error is O(H^2)
            if error <= 1.0:
                self.h = min(self.max_step, H * min(2.0, factor))
                self.steps += 1
                return end
            if H <= self.min_step:
                raise RunError(
                    f"adaptive master: error estimate {error:.3g} x tolerance at t = {t:.9g} s with the "
                    f"smallest step {self.min_step:g} s"
                )
            self.snapshot.restore(t)
            self.rejected_steps += 1
            self.h = max(self.min_step, H * max(0.2, factor))


#: The step controller (Tolerance): an accepted step's largest scaled defect may reach TOL; the next
#: step aims at SAFETY * TOL; a step grows at most GROW times and shrinks at least SHRINK times.
SAFETY = 0.5
GROW = 2.0
SHRINK = 0.2
#: The PI step control's exponents (Gustafsson's, as Hairer, Norsett and Wanner give them): with
#: E_k = max_c (d_c / (SAFETY TOL))^(1 / p_c), the step over the one that gives SAFETY * TOL of the
#: connection that limits it, the factor is E_k^-0.7 E_k-1^0.4, so that the step does not
#: oscillate about the coupling's stability limit (the I part alone, E_k^-1, does).
PI = (0.7, 0.4)
#: The stability guard: a connection whose scaled change (y_k+1 - y_k) / s, above ZIGZAG_FLOOR TOL,
#: reverses sign ZIGZAG kept steps in a row oscillates at the step's own period (the coupling is
#: unstable at that step): the steps are held below BACK_OFF times it, a ceiling that rises by
#: RELAX a kept step, but never above UNDER times the step that oscillated last, a memory that fades
#: by FORGET a kept step (twice as far in 1,400 steps), so that a limit that moved is found again.
#: Without the memory the ceiling came back to the unstable step every 12 steps, and Jacobi's
#: settled voltages chattered (0.39 V of total variation over the hover recovery's last 5 s).
ZIGZAG_FLOOR = 1e-3
ZIGZAG = 3
BACK_OFF = 0.8
RELAX = 1.02
UNDER = 0.9
FORGET = 1.0005


#: A tolerance's step limits without `min_step` and `max_step`: these times the first step. A step
#: far above the coupling's stability limit (for Jacobi on the quadrotor, 2.5 ms) lets an unstable
#: mode grow so fast in a quiet stretch that the stability guard sees it only as a burst: under
#: Jacobi at 100 first steps the phase rotations' body rates erred by 2.2 and 3.7 TOL (0.5 and 0.24
#: at 10).
MIN_STEP = 1e-3
MAX_STEPS = 10.0


def step_limits(step: float, min_step: float | None, max_step: float | None) -> tuple[float, float]:
    """A tolerance's smallest and largest step [s], the defaults filled in.

    Parameters:
        step: the first step [s].
        min_step: the smallest step given [s] (None: MIN_STEP step).
        max_step: the largest step given [s] (None: MAX_STEPS step).

    Returns:
        (min_step, max_step) [s].
    """
    return min_step or step * MIN_STEP, max_step or step * MAX_STEPS


class Tolerance(Algorithm):
    """Gauss-Seidel or Jacobi with each macro step chosen so that every Real connection's scaled
    coupling defect (defects.py, the indicator's own definition and scale) stays within a tolerance.

    A step of H from t runs FixedStep's plan (its single phase: no step multiples) with span H; the
    indicator then gives each connection's defect d_c of the step, scaled by its scale. A held
    value's defect is O(H), a ramp's O(H^2) (order p_c 1 or 2), so the step that would give
    SAFETY * TOL is H (SAFETY * TOL / d_c)^(1 / p_c); the next step is that of the PI control
    (PI), the smallest over the connections, within [H / 5, 2 H], the step limits and the
    stability guard's ceiling (ZIGZAG). Under Jacobi lagging, a link from a feedthrough producer
    carries a lag too: that producer's outputs are those of its inputs of the point before, off by
    about their change over a step, O(H), which a ramp's defect does not see; its step control
    takes max(d_c, |change_c|) at order 1. The lag is set by the step before (no retry of this one
    removes it), so it chooses the next step but rejects none. With max d_c > TOL the step is
    rejected: when every FMU can get and set its state, the system goes back to t (Snapshot) and
    retries the smaller step; else it is kept and only the next step is smaller (`rollback` says
    which). docs/orchestrator.md derives the global bound on the outputs this local one gives, and
    its assumptions.

    Attributes:
        history: per step tried, (t [s], H [s], accepted).
        rollback: rejected steps are retried (every FMU can get and set its state).
        over: the steps kept with max d_c > TOL (at the smallest step, or without rollback).
    """

    def __init__(
        self,
        jacobi: bool,
        tolerance: float,
        min_step: float | None = None,
        max_step: float | None = None,
        coupling: str = "derivatives",
        resolve: bool = False,
    ):
        super().__init__()
        if not (tolerance > 0 and math.isfinite(tolerance)):
            raise UserError(f"tolerance = {tolerance!r}: must be a finite number > 0", "tolerance", tolerance)
        self.inner = FixedStep(jacobi=jacobi, coupling=coupling, resolve=resolve)
        self.name, self.coupling = self.inner.name, coupling
        self.tolerance, self.min_step, self.max_step = tolerance, min_step, max_step
        self.history: list[tuple[float, float, bool]] = []
        self.rollback = False
        self.over = 0
        self.snapshot: Snapshot | None = None

    def setup(self, nodes, start, stop, step, multiples):
        if any(m != 1 for m in multiples.values()):
            raise UserError(
                "tolerance: the step controller steps every instance together; step multiples need a "
                "fixed step",
                "tolerance",
                self.tolerance,
            )
        fixed = [n.slave for n in nodes if not n.slave.info.can_handle_variable_step]
        if fixed:
            raise UserError(
                f"tolerance: {fixed[0].name} ({fixed[0].info.label()}) cannot take variable communication "
                "steps (canHandleVariableCommunicationStepSize is false); run it without a tolerance",
                "tolerance",
                self.tolerance,
            )
        super().setup(nodes, start, stop, step, multiples)
        self.min_step, self.max_step = step_limits(step, self.min_step, self.max_step)
        self.h = min(max(step, self.min_step), self.max_step)
        self.inner.setup(nodes, start, math.inf, step, multiples)
        self.interpolated = self.inner.interpolated
        self.indicator = self.inner.indicator
        self.calls = self.inner.calls[0]
        # Jacobi lagging: a feedthrough producer's outputs are those of its inputs of the point before
        feedthrough = {n.index for n in nodes if n.feedthrough and not self.inner.resolve}
        self.lagged = np.array([source in feedthrough for source in self.indicator.sources], dtype=bool)
        orders = np.array([1.0 if kind == "held" else 2.0 for kind in self.indicator.kinds])
        self.orders = np.where(self.lagged, 1.0, orders)
        self.rollback = all(n.slave.info.can_get_and_set_state for n in nodes)
        self.snapshot = Snapshot(nodes) if self.rollback else None
        self.ceiling = self.max_step  # the stability guard's
        self.unstable = math.inf  # the step it saw oscillate last, faded
        self.previous = self.excess = 1.0  # the PI control's (`_try`)
        self.signs = np.zeros(len(self.indicator))  # of each link's last change that counted
        self.zigzag = np.zeros(len(self.indicator), dtype=int)  # its reversals in a row
        self.changes = np.zeros(len(self.indicator))  # each link's scaled change over the last step

    def communicate(self) -> None:
        self.inner.communicate()

    def defects(self) -> list[Defect]:
        return self.inner.defects()

    def position(self) -> dict:
        return {
            **super().position(),
            "h": self.h,
            "history": list(self.history),
            "over": self.over,
            "defects": self.indicator.state(),
            "ceiling": self.ceiling,
            "unstable": self.unstable,
            "previous": self.previous,
            "signs": self.signs.copy(),
            "zigzag": self.zigzag.copy(),
        }

    def seek(self, position: dict) -> None:
        position = dict(position)
        self.inner.seek({"n": 0, "steps": 0, "rejected_steps": 0, "defects": position.pop("defects")})
        super().seek(position)

    def close(self) -> None:
        if self.snapshot is not None:
            self.snapshot.free()

    def step_control(self) -> tuple[str | None, list[tuple[float, float, bool]], int]:
        if self.rollback:
            how = "a step over the tolerance is rejected and retried from the saved FMU states"
        else:
            cannot = next(n.slave.name for n in self.nodes if not n.slave.info.can_get_and_set_state)
            how = (
                f"only the next step is controlled: {cannot} cannot get and set its FMU state, so a step "
                "over the tolerance is kept"
            )
        return how, self.history, self.over

    def _try(self, t: float, span: float) -> tuple[float, float]:
        """One step of `span` from t through FixedStep's plan; its largest defect in TOLs, and the
        next step of the PI control (before the limits)."""
        for call in self.calls:
            if call.multiple:
                call.fn(t, span)
            else:
                call.fn()
        d, self.changes = self.indicator.peek()
        if not d.size:
            return 0.0, span * GROW
        ratio = d / self.tolerance
        # a lagging link's lag, its change over the step, set by the step before: no retry of
        # this one removes it, the next step's size does (order 1)
        lag = np.where(self.lagged, np.abs(self.changes), 0.0) / self.tolerance
        if not (np.isfinite(ratio).all() and np.isfinite(lag).all()):
            return math.inf, span * SHRINK
        # the step over the one that gives SAFETY * TOL, of the connection that limits it
        x = np.maximum(ratio, lag) / SAFETY
        self.excess = max(1e-12, float(np.max(np.where(self.orders == 2.0, np.sqrt(x), x))))
        factor = self.excess ** -PI[0] * self.previous ** PI[1]
        return float(ratio.max()), span * min(GROW, max(SHRINK, factor))

    def do_step(self, t: float, limit: float) -> float:
        before = math.inf  # the defect of the try before, in TOLs
        while True:
            H = min(self.h, limit - t)
            landing = limit - (t + H) < 1e-3 * H  # no sliver before the limit
            end = limit if landing else t + H
            if self.rollback:
                self.snapshot.save()
            self.indicator.make_room()  # the step's row stays pending (for `peek`) until it is kept
            error, proposed = self._try(t, end - t)
            self.h = min(self.max_step, max(self.min_step, proposed))
            smallest = end - t <= self.min_step * (1 + 1e-9)
            # a retry whose defect the smaller step did not reduce is kept: Jacobi's feedthrough
            # outputs are those of the inputs of the point before, a lag the step before set
            stuck = error > 0.9 * before
            if error <= 1.0 or smallest or stuck or not self.rollback:
                self.history.append((t, end - t, True))
                self.over += error > 1.0
                self.steps += 1
                self.previous = self.excess
                self._guard(end - t)
                return end
            self.history.append((t, end - t, False))
            before = error
            self.snapshot.restore(t)
            self.indicator.drop()
            self.rejected_steps += 1

    def _guard(self, span: float) -> None:
        """The stability guard after a kept step of `span`: a step-period oscillation of a
        connection (its change reversing sign ZIGZAG steps in a row) sets the ceiling below the
        step, which otherwise rises again, under the step that oscillated last (faded); the next
        step stays under it."""
        counted = np.abs(self.changes) > ZIGZAG_FLOOR * self.tolerance
        signs = np.where(counted, np.sign(self.changes), 0.0)
        reversed_ = counted & (signs == -self.signs)
        self.zigzag = np.where(reversed_, self.zigzag + 1, np.where(counted, 0, self.zigzag))
        self.signs = np.where(counted, signs, self.signs)
        if self.zigzag.size and self.zigzag.max() >= ZIGZAG:
            self.unstable = span
            self.ceiling = max(self.min_step, BACK_OFF * span)
            self.zigzag[:] = 0
        else:
            self.unstable *= FORGET
            self.ceiling = min(self.max_step, self.ceiling * RELAX, UNDER * self.unstable)
        self.h = min(self.h, self.ceiling)


def _inputs_change_before_the_end(phases: list[tuple[Entry, ...]]) -> set[int]:
    """The nodes whose input buffers some phase changes after they stepped in it, or in a phase where
    they do not step (Gauss-Seidel's feedthrough nodes, pulled again at t_k+1): what they were given
    must be noted before they step. The others still hold it when the step ends."""
    found = set()
    for phase in phases:
        stepped = set()
        for entry in phase:
            if isinstance(entry, Step):
                stepped.add(entry.node.index)
            elif isinstance(entry, (Pull, Hold, Tangents, Slopes)) and entry.node.index in stepped:
                found.add(entry.node.index)
        stepping = {entry.node.index for entry in phase if isinstance(entry, Step)}
        found |= {e.node.index for e in phase if isinstance(e, (Pull, Hold, Tangents, Slopes))} - stepping
    return found


def make_algorithm(
    master: str,
    rtol: float = 1e-4,
    atol: float = 1e-6,
    coupling: str = "constant",
    feedthrough: str | None = None,
    tolerance: float | None = None,
    min_step: float | None = None,
    max_step: float | None = None,
) -> Algorithm:
    """The algorithm of a master's name, a coupling (the adaptive master's is constant) and a
    treatment of direct feedthrough (Jacobi's choice; the others resolve it).

    Parameters:
        master: the master: "gauss-seidel", "jacobi" or "adaptive" (MASTERS).
        rtol: the adaptive master's relative tolerance.
        atol: the adaptive master's absolute tolerance.
        coupling: the coupling: "constant" or "derivatives" (COUPLINGS).
        feedthrough: "lag" or "resolve" (FEEDTHROUGHS); None: the master's own (Jacobi: lag).
        tolerance: Gauss-Seidel or Jacobi with the step chosen for this scaled coupling defect
            (Tolerance; None: a fixed step).
        min_step: the tolerance's smallest step [s] (None: MIN_STEP of the first step).
        max_step: the tolerance's largest step [s] (None: MAX_STEPS first steps).

    Returns:
        The Algorithm.

    Raises:
        UserError: an unknown master or feedthrough, a coupling the adaptive master cannot use,
            feedthrough "lag" for a master that resolves it, or a tolerance for the adaptive master.
    """
    if feedthrough is not None and feedthrough not in FEEDTHROUGHS:
        raise UserError(
            f"{named('feedthrough', feedthrough)}: expected one of {', '.join(FEEDTHROUGHS)}",
            "feedthrough",
            feedthrough,
        )
    if feedthrough == "lag" and master in ("gauss-seidel", "adaptive"):
        raise UserError(
            f"{named('master', master)} resolves direct feedthrough in stepping order at every "
            f"communication point: {named('feedthrough', 'lag')} needs {named('master', 'jacobi')}",
            "feedthrough",
            feedthrough,
        )
    if tolerance is not None and master in ("gauss-seidel", "jacobi"):
        jacobi, resolve = master == "jacobi", feedthrough == "resolve"
        return Tolerance(jacobi, tolerance, min_step, max_step, coupling, resolve)
    if tolerance is not None:
        raise UserError(
            f"{named('tolerance', tolerance)} chooses the step of "
            f"{named('master', 'gauss-seidel', 'jacobi')}, not of {named('master', master)} (it has its "
            "own rtol and atol)",
            "tolerance",
            tolerance,
        )
    if master == "gauss-seidel":
        return FixedStep(jacobi=False, coupling=coupling)
    if master == "jacobi":
        return FixedStep(jacobi=True, coupling=coupling, resolve=feedthrough == "resolve")
    if master == "adaptive":
        if coupling != "constant":
            raise UserError(
                f"{named('master', 'adaptive')} holds every input constant over its trial steps: "
                f"{named('coupling', coupling)} needs {named('master', 'gauss-seidel', 'jacobi')}",
                "coupling",
                coupling,
            )
        return Adaptive(rtol=rtol, atol=atol)
    raise UserError(f"{named('master', master)}: expected one of {', '.join(MASTERS)}", "master", master)
