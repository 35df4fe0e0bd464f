"""What saving and restoring the FMU state of our three pythonfmu FMUs costs: before and after.

    python benchmarks/fmu_state.py [--calls N] [--rounds R] [--runs K] [--out FILE]

The tolerance master (issue 24) saves every FMU's state before every macro step (a free of the
save before, then a get: engine/snapshot.py) and restores them to retry a rejected step. Per FMU
(propulsion, body, controller), built as the runs use them and driven through the orchestrator's
Instance (quadcosim/orchestrator/fmi), initialized and stepped ten times at 1 ms from its start
values, this times, best of R rounds of N calls each [us]:

- `get_free_us`: one fmi2GetFMUstate and one fmi2FreeFMUstate (the save, per FMU and step);
- `set_us`: one fmi2SetFMUstate of a state saved at the same point (the retry, per FMU);
- `python_get_us`, `python_set_us`: the slave's `_get_fmu_state` (its result released) and
  `_set_fmu_state` alone, called from Python: our share of the two above;
- `floor_get_free_us`: get and free through Instance with a `_get_fmu_state` that returns at
  once, and `floor_ctypes_get_free_us`: the same two C calls made directly: what pythonfmu 0.7.0
  (a method call from C++, its log buffer walked, the object released) and ctypes cost alone, and
  what Instance's Python adds.

"before" is the slave's state code as it was (quadcosim/fmus/runtime/state.py at 9256961, with
pythonfmu's own JSON serialization), kept below as the baseline only and put into the FMU's loaded
class for its measurement; "after" is the FMU's own. Both are measured in one process on the same
FMUs, in turn. The file also says whether both serialize a state to the same bytes and whether a
restore by each steps on to the same outputs, bit for bit.

Then the hover recovery with `tolerance=1e-4` (the tolerance master, Gauss-Seidel) and with the
step-doubling adaptive master (which rejects more) runs K times under each, in turn: the best
stepping time (Outcome.wall_time_s), the time inside the FMUs at that run, and whether both give
the same results (a SHA-256 of the time and every column).

Writes benchmarks/fmu_state_results.json (default) and prints the table with the ratios
before / after.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import gc
import hashlib
import json
import sys
from pathlib import Path
from time import perf_counter

if __package__ in (None, ""):  # run as a script: make the repository importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np

import quadcosim
from quadcosim.fmus.build import ensure_built
from quadcosim.orchestrator.fmi.fmu import extract_fmu, read_fmu
from quadcosim.orchestrator.fmi.instance import _FATAL, open_instance
from quadcosim.orchestrator.fmi.instance2 import Fmi2Instance

RESULTS = Path(__file__).resolve().parent / "fmu_state_results.json"
#: FMU model name -> the instance name the quadrotor's system gives it.
INSTANCES = {"Propulsion": "propulsion", "RigidBody": "body", "Controller": "controller"}
STEP = 1e-3
STEPS = 10  # before the measurements: a state with a moving body, rates and models


# -- the baseline: the code of this path before this change (9256961) --------------------------
# quadcosim/fmus/runtime/state.py's SavedState, with pythonfmu's own JSON serialization
def _thawed(value):
    if isinstance(value, list):
        return tuple(_thawed(item) for item in value)
    if isinstance(value, dict):
        return {key: _thawed(item) for key, item in value.items()}
    return value


def _state_names(self) -> list[str]:
    return [*self.specs, "time", "initialized", "errors", "dirty", "input_rates", *self.state_attributes]


def _get_fmu_state(self) -> dict:
    state = {name: getattr(self, name) for name in _state_names(self)}
    state["errors"] = dict(self.errors)
    return state


def _set_fmu_state(self, state: dict) -> None:
    for name in _state_names(self):
        setattr(self, name, _thawed(state[name]))
    if self.initialized:
        self._guarded("restore", self.build)


SLAVE_BEFORE = {
    "_get_fmu_state": _get_fmu_state,
    "_set_fmu_state": _set_fmu_state,
    "_fmu_state_to_bytes": staticmethod(lambda state: json.dumps(state).encode("utf-8")),
    "_fmu_state_from_bytes": staticmethod(lambda data: json.loads(data.decode("utf-8"))),
}


# quadcosim/orchestrator/fmi/instance.py's Instance.get_state, set_state and free_state
def _get_state(self, state=None):
    state = self.VERSION.state() if state is None else state
    self._call(self.VERSION.name(f"Get{self.VERSION.state_name}"), ctypes.byref(state))
    return state


def _set_state(self, state, time: float) -> None:
    self._call(self.VERSION.name(f"Set{self.VERSION.state_name}"), state)
    self.time = time


def _free_state(self, state) -> None:
    alive = self._component is not None and not self.dead and self._fmu.unzipDirectory not in _FATAL
    if alive and state:
        self._call(self.VERSION.name(f"Free{self.VERSION.state_name}"), ctypes.byref(state))


INSTANCE_BEFORE = {"get_state": _get_state, "set_state": _set_state, "free_state": _free_state}
#: A save that costs nothing of ours: what is left is pythonfmu's, ctypes' and Instance's.
FLOOR = {"_get_fmu_state": lambda self: ()}


def before(slave_classes: list[type]) -> list[tuple[type, dict]]:
    """The patches that put the baseline in place of the slaves' and Instance's own code."""
    return [*((cls, SLAVE_BEFORE) for cls in slave_classes), (Fmi2Instance, INSTANCE_BEFORE)]


@contextlib.contextmanager
def patched(patches: list[tuple[type, dict]]):
    """Each class with these methods in place of those it inherits, for a while."""
    for cls, methods in patches:
        for name, method in methods.items():
            if name in vars(cls):
                raise RuntimeError(f"{cls.__name__}.{name} is its own: it cannot be put back")
            setattr(cls, name, method)
    try:
        yield
    finally:
        for cls, methods in patches:
            for name in methods:
                delattr(cls, name)  # back to the inherited one


# -- the FMUs ---------------------------------------------------------------------------------
def started(model: str, path: Path):
    """(Instance, its slave object, its slave class): initialized, stepped STEPS times."""
    info = read_fmu(path)
    instance = open_instance(INSTANCES[model], info)
    instance.instantiate(0.0, None)
    instance.enter_initialization_mode()
    instance.exit_initialization_mode()
    for k in range(STEPS):
        instance.do_step(k * STEP, STEP)
    script = (extract_fmu(info) / "resources" / "slavemodule.txt").read_text().strip()
    cls = getattr(sys.modules[script], model)  # the class the FMU's library made its slave of
    slaves = [o for o in gc.get_objects() if type(o) is cls]  # the one pythonfmu holds
    if len(slaves) != 1:
        raise RuntimeError(f"{model}: {len(slaves)} live slaves of the FMU's class, expected 1")
    return instance, slaves[0], cls


def best_us(action, calls: int, rounds: int) -> float:
    """The best of `rounds` rounds of `calls` calls of `action`, per call [us]."""
    best = float("inf")
    for _ in range(rounds):
        t0 = perf_counter()
        for _ in range(calls):
            action()
        best = min(best, (perf_counter() - t0) / calls)
    return 1e6 * best


def costs(instance, slave, t: float, calls: int, rounds: int) -> dict[str, float]:
    """The four costs of the variant in place [us]."""

    def get_free():
        instance.free_state(instance.get_state())

    state = instance.get_state()
    python_state = slave._get_fmu_state()
    found = {
        "get_free_us": best_us(get_free, calls, rounds),
        "set_us": best_us(lambda: instance.set_state(state, t), calls, rounds),
        "python_get_us": best_us(slave._get_fmu_state, calls, rounds),
        "python_set_us": best_us(lambda: slave._set_fmu_state(python_state), calls, rounds),
    }
    instance.free_state(state)
    return found


def floor(instance, cls: type, calls: int, rounds: int) -> dict[str, float]:
    """get+free with a `_get_fmu_state` that returns at once: through Instance before and after,
    and the two C calls made directly [us]."""
    get, free = instance._dll.fmi2GetFMUstate, instance._dll.fmi2FreeFMUstate
    component, handle = instance._component, instance.VERSION.state()
    pointer = ctypes.byref(handle)

    def get_free():
        instance.free_state(instance.get_state())

    with patched([(cls, FLOOR), (Fmi2Instance, INSTANCE_BEFORE)]):
        old = best_us(get_free, calls, rounds)
    with patched([(cls, FLOOR)]):
        new = best_us(get_free, calls, rounds)
        direct = best_us(lambda: (get(component, pointer), free(component, pointer)), calls, rounds)
    return {"floor_get_free_before_us": old, "floor_get_free_us": new, "floor_ctypes_get_free_us": direct}


def outputs_after_restore(instance, state, t: float) -> list:
    """Every output after a restore of `state` and one step."""
    instance.set_state(state, t)
    instance.do_step(t, STEP)
    return [instance.get_value(v.name) for v in instance.info.outputs]


def same_behaviour(instance, slave, cls, t: float) -> dict[str, bool]:
    """Whether before and after serialize this state alike and step on alike from it."""
    with patched(before([cls])):
        before_bytes = cls._fmu_state_to_bytes(slave._get_fmu_state())
    after_bytes = cls._fmu_state_to_bytes(slave._get_fmu_state())
    state = instance.get_state()
    with patched(before([cls])):
        old = outputs_after_restore(instance, state, t)
    new = outputs_after_restore(instance, state, t)
    instance.set_state(state, t)
    instance.free_state(state)
    return {
        "same_serialized_bytes": before_bytes == after_bytes,
        "same_outputs_after_restore": old == new,
    }


# -- the hover recovery with rollbacks ----------------------------------------------------------
#: Name in the results -> quadcosim.run keywords of the hover recovery.
ROLLBACKS = {
    "hover_recovery_tolerance_1e-4": {"tolerance": 1e-4},
    "hover_recovery_adaptive": {"master": "adaptive"},
}


def hover_recovery(options: dict) -> tuple[float, float, str, int, int]:
    """(stepping time [s], time inside the FMUs [s], digest, steps, rejected) of one run."""
    result = quadcosim.run("hover-recovery", **options)
    outcome = result.outcome
    if not outcome.complete:
        raise RuntimeError(f"hover-recovery with {options} failed: {outcome.error}")
    digest = hashlib.sha256(np.asarray(result.time).tobytes())
    for name, column in result.columns.items():
        digest.update(name.encode() + np.asarray(column).tobytes())
    inside = sum(outcome.time_per_fmu_s.values())
    return outcome.wall_time_s, inside, digest.hexdigest(), outcome.steps, outcome.rejected_steps


def runs(classes: list[type], options: dict, count: int) -> dict[str, dict]:
    """Each variant's best run of `count` (taken in turn) and whether their results are the same."""
    found: dict[str, list] = {"before": [], "after": []}
    for _ in range(count):
        for name, patches in (("before", before(classes)), ("after", [])):
            with patched(patches):
                found[name].append(hover_recovery(options))
    table = {}
    for name, rounds in found.items():
        wall, inside, digest, steps, rejected = min(rounds)
        table[name] = {"wall_time_s": wall, "inside_fmus_s": inside, "steps": steps, "rejected": rejected,
                       "digest": digest[:16]}  # fmt: skip
    table["same_results"] = len({r[2] for rounds in found.values() for r in rounds}) == 1
    table["wall_time_ratio"] = table["before"]["wall_time_s"] / table["after"]["wall_time_s"]
    table["inside_fmus_ratio"] = table["before"]["inside_fmus_s"] / table["after"]["inside_fmus_s"]
    return table


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000, help="calls per round (default 3000)")
    parser.add_argument("--rounds", type=int, default=7, help="rounds, the best kept (default 7)")
    parser.add_argument("--runs", type=int, default=5, help="hover recoveries per variant (0: none)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="the JSON file to write")
    args = parser.parse_args(argv)

    results: dict[str, dict] = {"calls": args.calls, "rounds": args.rounds, "per_fmu": {}}
    classes = []
    for model, path in ensure_built().items():
        instance, slave, cls = started(model, path)
        classes.append(cls)
        t = instance.time
        with patched(before([cls])):
            old = costs(instance, slave, t, args.calls, args.rounds)
        new = costs(instance, slave, t, args.calls, args.rounds)
        entry = {"before": old, "after": new, **floor(instance, cls, args.calls, args.rounds)}
        entry.update(same_behaviour(instance, slave, cls, t))
        entry["ratios"] = {key: old[key] / new[key] for key in old}
        results["per_fmu"][INSTANCES[model]] = entry
        instance.free()
    per_fmu = results["per_fmu"].values()
    results["per_step"] = {  # the three FMUs' save (tolerance master: every step) and retry
        f"{key}_{name}_us": sum(e[name][f"{key}_us"] for e in per_fmu)
        for key in ("get_free", "set")
        for name in ("before", "after")
    }
    steps = results["per_step"]
    steps["get_free_ratio"] = steps["get_free_before_us"] / steps["get_free_after_us"]
    steps["set_ratio"] = steps["set_before_us"] / steps["set_after_us"]
    for key, options in ROLLBACKS.items() if args.runs else ():
        results[key] = runs(classes, options, args.runs)
    args.out.write_text(json.dumps(results, indent=2) + "\n")

    print(f"{'per call [us]':28s} {'before':>8s} {'after':>8s} {'ratio':>6s}")
    for fmu, entry in results["per_fmu"].items():
        for key in entry["before"]:
            b, a = entry["before"][key], entry["after"][key]
            print(f"{fmu + ' ' + key:28s} {b:8.2f} {a:8.2f} {b / a:6.2f}")
        old, new = entry["floor_get_free_before_us"], entry["floor_get_free_us"]
        print(f"{fmu + ' floor get_free_us':28s} {old:8.2f} {new:8.2f} {old / new:6.2f}")
        print(f"{fmu + ' C calls alone':28s} {entry['floor_ctypes_get_free_us']:8.2f}")
        print(f"{fmu + ' same bytes, same outputs':28s} {entry['same_serialized_bytes']}, "
              f"{entry['same_outputs_after_restore']}")  # fmt: skip
    for key in ("get_free", "set"):
        old, new = steps[f"{key}_before_us"], steps[f"{key}_after_us"]
        print(f"{'three FMUs ' + key + '_us':28s} {old:8.2f} {new:8.2f} {old / new:6.2f}")
    for key in ROLLBACKS if args.runs else ():
        hover = results[key]
        for name in ("before", "after"):
            h = hover[name]
            print(f"{key}, {name}: {h['wall_time_s']:.3f} s, inside FMUs {h['inside_fmus_s']:.3f} s, "
                  f"{h['steps']} steps ({h['rejected']} rejected)")  # fmt: skip
        print(f"  ratios before/after: wall {hover['wall_time_ratio']:.2f}, inside FMUs "
              f"{hover['inside_fmus_ratio']:.2f}; same results: {hover['same_results']}")  # fmt: skip
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
