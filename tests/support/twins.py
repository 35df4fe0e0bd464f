"""A pythonfmu slave class driven in-process and its native twin driven through fmpy, side by side:
the same calls to both, and every output and output derivative of each (tests/fmus/test_native_*)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import fmpy
import pytest
from fmpy.fmi1 import FMICallException

from tests.support.fmus_host import OK, Instance


class PythonSlave:
    """A slave class of quadcosim/fmus/slaves/ as the FMU runs it, without FMI in between."""

    def __init__(self, cls, **values):
        self.slave = cls(instance_name="python")
        self.slave.setup_experiment(0.0)
        self.slave.enter_initialization_mode()
        self.set(**values)
        self.slave.exit_initialization_mode()
        self.partner = {self.slave.interpolated[k]: vr for vr, k in self.slave._rate_of.items()}
        self.time = 0.0

    def set(self, **values) -> None:
        for name, value in values.items():
            self.slave._set(name, value)
        assert not self.slave.errors, self.slave.errors

    def set_rates(self, **rates) -> None:
        self.slave._set_rates([self.partner[n] for n in rates], list(rates.values()))

    def step(self, h: float) -> None:
        assert self.slave.do_step(self.time, h)
        self.time += h

    def get(self, *names) -> list:
        return [self.slave._output(n) for n in names]

    def derivatives(self, *names) -> list[float]:
        values = self.slave._derivatives()
        return [values[n] for n in names]


class NativeFmu(Instance):
    """A native FMU through fmpy, with the calls of PythonSlave."""

    def __init__(self, path: Path, **values):
        super().__init__(path, "native")
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()

    def set_rates(self, **rates) -> None:
        refs = [self.variables[n].valueReference for n in rates]
        self.fmu.setRealInputDerivatives(refs, [1] * len(refs), list(rates.values()))

    def step(self, h: float) -> None:
        assert super().step(h) == 0, self.messages

    def derivatives(self, *names) -> list[float]:
        refs = [self.variables[n].valueReference for n in names]
        return list(self.fmu.getRealOutputDerivatives(refs, [1] * len(refs)))


#: Relative difference allowed where the arithmetic is not the same (Python's math.hypot is its own,
#: not the C library's); values within the smallest normal double of each other count as equal.
RELATIVE = 1e-12


def differences(names, python: list, native: list, inexact=()) -> list[str]:
    """The values that differ: those named in `inexact` by more than RELATIVE (of the larger), the
    others in any bit (the sign of a zero included; two NaNs are the same)."""
    found = []
    for name, a, b in zip(names, python, native):
        same = a == b and math.copysign(1.0, a) == math.copysign(1.0, b)
        if same or (math.isnan(a) and math.isnan(b)):
            continue
        if name in inexact and abs(a - b) <= max(RELATIVE * max(abs(a), abs(b)), sys.float_info.min):
            continue
        found.append(f"{name}: python {a!r}, native {b!r}")
    return found


def refuses_as_python(slave_class, fmu, name: str, value, rule: str, watched: tuple, **inputs) -> None:
    """The native twin `fmu` refuses `name = value` as the pythonfmu block's slave does (its error
    ends with `rule`): fmi2Error with a message naming the variable and the rule, the `watched`
    values unchanged; after it, the instance initialises and steps (with `inputs` set) as usual."""
    python = slave_class(instance_name="python")
    python._set(name, value)
    assert python.errors[name].endswith("finite" if rule == "must be finite" else rule)
    native = Instance(fmu)
    try:
        native.fmu.setupExperiment(startTime=0.0)
        native.fmu.enterInitializationMode()
        before = native.get(*watched)
        with pytest.raises(FMICallException):
            native.set(**{name: value})
        assert any(f"{name} = " in m and rule in m for _, _, m in native.messages), native.messages
        assert native.get(*watched) == before
        native.fmu.exitInitializationMode()
        if inputs:
            native.set(**inputs)
        assert native.step(0.01) == OK
    finally:
        native.free()


def valgrind_native_host(host_source: str, fmus: dict[str, Path], platform: str, folder: Path) -> None:
    """A C host of tests/support/ (native_host.c, native_host3.c) run under valgrind over three rounds
    of the whole lives of `fmus` (name -> FMU) in one process: no error, no leak.

    Parameters:
        host_source: the host's file name in tests/support/.
        fmus: the native FMUs, by model identifier.
        platform: the binaries/ folder of their libraries (fmpy.platform, fmpy.platform_tuple).
        folder: where the host is compiled and the FMUs extracted.
    """
    host = folder / Path(host_source).stem
    headers = Path(fmpy.__file__).parent / "c-code"
    source = Path(__file__).with_name(host_source)
    done = subprocess.run(["gcc", "-Wall", "-Werror", "-std=c99", "-g", "-I", str(headers), "-o", str(host),
                           str(source), "-ldl", "-lm"], capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stderr
    arguments = []
    for name, fmu in fmus.items():
        unzipped = Path(fmpy.extract(str(fmu), unzipdir=str(folder / name)))
        library = unzipped / "binaries" / platform / f"{name}{fmpy.sharedLibraryExtension}"
        arguments += [str(library), fmpy.read_model_description(str(fmu)).guid]
    command = ["valgrind", "--error-exitcode=99", "--leak-check=full",
               "--errors-for-leak-kinds=definite,indirect,possible", str(host), "3", *arguments]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "ERROR SUMMARY: 0 errors" in result.stderr, result.stderr[-3000:]
