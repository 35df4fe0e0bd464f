"""Build the native twins of our FMUs: FMI 2.0 and 3.0 co-simulation FMUs written in C, no Python needed.

PropulsionNative, RigidBodyNative and ControllerNative (`MODELS`). Each is generated from the
interface table of its pythonfmu block (quadcosim/fmus/interface/, defaults from
quadcosim/components/), which gives everything the FMU declares: modelDescription.xml, the C
header model.h (value references, kinds, names, start values, checks, derivative orders, GUID, the
model's constants) and documentation/index.html. The FMI functions are shared by all three: the
version-neutral core (core.c, fmu.h) under a thin front end per FMI version (fmi2.c, fmi3.c); the
FMI 3.0 description is the FMI 2.0 one translated by quadcosim/fmus/fmi3/description.py, and its
sources/ has a buildDescription.xml. Each model's physics is its own (propulsion.c, rigid_body.c,
controller.c), following quadcosim/components/ operation for operation.
Value references number the table's variables Reals first, then Integers, Booleans, Strings, each
row's variables consecutive: a row `speed{j}` is the C group VR_SPEED, its k-th variable (0-based)
VR_SPEED + k. The table's derivative orders give canInterpolateInputs and maxOutputDerivativeOrder.
`python -m quadcosim.fmus.native.build [--out DIR] [--fmi 3] [MODEL ...]` builds them; `build_native` one
from Python.
"""

from __future__ import annotations

import argparse
import hashlib
import html
import itertools
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import metadata
from pathlib import Path

import fmpy

from quadcosim import components
from quadcosim.cache import cache_dir
from quadcosim.components import phases
from quadcosim.components.controller import ANGLE_UNITS
from quadcosim.components.parameters import DEFAULT_FILE, Parameters, load_parameters
from quadcosim.components.propulsion import SWITCHING_RULES
from quadcosim.components.rigid_body import COS_THETA_MIN
from quadcosim.fmus import interface
from quadcosim.fmus.fmi3.description import fmi3_description
from quadcosim.fmus.interface.checks import non_negative, positive
from quadcosim.fmus.interface.controller import CONTROLLER
from quadcosim.fmus.interface.propulsion import PROPULSION
from quadcosim.fmus.interface.rigid_body import RIGID_BODY
from quadcosim.fmus.interface.table import Interface, Row, Variable
from quadcosim.fmus.interface.units import UNITS

HERE = Path(__file__).resolve().parent
#: The FMI glue, shared by every model: the version-neutral core, and a front end per FMI version.
GLUE = (HERE / "core.c", HERE / "fmu.h")
FRONT_ENDS = {2: HERE / "fmi2.c", 3: HERE / "fmi3.c"}
FMI_VERSIONS = tuple(FRONT_ENDS)
HEADER_NAME = "model.h"
#: The FMI headers of each version (fmpy's copy of the standard's), shipped in sources/ so that the
#: sources compile alone: a source FMU.
FMI_HEADERS = {
    version: tuple(Path(fmpy.__file__).parent / "c-code" / f"fmi{version}{name}.h"
                   for name in ("Functions", "FunctionTypes", platform))
    for version, platform in ((2, "TypesPlatform"), (3, "PlatformTypes"))
}
#: Compiler options the arithmetic needs: no fused multiply-add, the same roundings as
#: quadcosim/components/ (also in an FMI 3.0 FMU's buildDescription.xml).
FP_OPTIONS = "-ffp-contract=off"
#: Files whose change makes every FMU stale: the glue, this build, the tables and the defaults' sources.
COMMON_SOURCES = (
    *GLUE,
    *FRONT_ENDS.values(),
    Path(__file__).resolve(),
    DEFAULT_FILE,
    *sorted(Path(interface.__file__).resolve().parent.glob("*.py")),
    *sorted(Path(components.__file__).resolve().parent.glob("*.py")),
)
#: Log categories: C enum name, FMI name, what it logs. "logAll" switches every one.
LOG_CATEGORIES = (
    ("LOG_EVENTS", "logEvents", "initialization, reset, and the model's events (a rotor changing model)"),
    ("LOG_STATUS_DISCARD", "logStatusDiscard", "status queries that return fmi2Discard"),
    ("LOG_STATUS_ERROR", "logStatusError", "calls rejected with fmi2Error, naming the variable and value"),
)
#: C kind of each (causality, variability): which states allow setting the variable.
KINDS = {
    ("input", "continuous"): "KIND_INPUT",
    ("input", "discrete"): "KIND_INPUT",
    ("output", "continuous"): "KIND_OUTPUT",
    ("output", "discrete"): "KIND_OUTPUT",
    ("parameter", "fixed"): "KIND_FIXED_PARAMETER",
    ("parameter", "tunable"): "KIND_TUNABLE_PARAMETER",
}
TYPE_ORDER = ("Real", "Integer", "Boolean", "String")  # value references are numbered in this order
#: C check of each Real check function of the tables.
REAL_CHECKS = {positive: "CHECK_POSITIVE", non_negative: "CHECK_NON_NEGATIVE"}
INT_MIN, INT_MAX = -(2**31), 2**31 - 1


def _propulsion_constants(table: tuple[Variable, ...]) -> list[str]:
    rules = [f"RULE_{rule.upper()}" for rule in SWITCHING_RULES]
    return [
        f"#define N_ROTORS {sum(v.row.name == 'w{i}' for v in table)}",
        f"#define N_MODELS {sum(v.row.name == 'speed{j}' for v in table)}",
        "/* The switching rules, in the order of the String parameter `switching`'s choices. */",
        f"typedef enum {{ {', '.join(rules)}, N_RULES }} Rule;",
    ]


def _rigid_body_constants(table: tuple[Variable, ...]) -> list[str]:
    return [
        f"#define PI {math.pi!r}  /* math.pi */",
        f"#define COS_THETA_MIN {COS_THETA_MIN!r}  /* components/rigid_body.py */",
    ]


def _controller_constants(table: tuple[Variable, ...]) -> list[str]:
    return [
        "/* Factor from radians to each angle_unit, in the order of its choices (ANGLE_UNITS). */",
        _c_array("double", "ANGLE_FACTOR", str(len(ANGLE_UNITS)), map(_number, ANGLE_UNITS.values())),
        *(f"#define PHASE_{name.upper().replace('-', '_')} {phase}" for phase, name in phases.NAMES.items()),
    ]


@dataclass(frozen=True)
class NativeModel:
    """One native FMU: its pythonfmu block's interface, its C physics, and what it says of itself."""

    identifier: str  # model identifier and name, e.g. "PropulsionNative"
    interface: Interface
    c_source: Path  # the physics
    description: str  # modelDescription description
    page: str  # documentation/index.html: what it does (HTML)
    constants: Callable[[tuple[Variable, ...]], list[str]]  # model.h lines of the model's own constants
    n_extra: int = 0  # doubles of the model's own state besides the variables
    feedthrough: bool = False  # outputs depend directly on inputs: evaluated after every set and step
    # InitialUnknowns: exactly the table's init_depends (which then name every parameter an output
    # reads at initialization), or those and, as the pythonfmu blocks declare, every parameter
    exact_initial_dependencies: bool = False

    @property
    def sources(self) -> tuple[Path, ...]:
        """The files whose change makes this FMU stale."""
        return (self.c_source, *COMMON_SOURCES)


MODELS = {
    model.identifier: model
    for model in (
        NativeModel(
            "PropulsionNative", PROPULSION, HERE / "propulsion.c",
            "Four first-order DC motors switched between the models of Table 5 "
            "(native C twin of Propulsion.fmu)",
            """The four DC motors of the quadcosim quadrotor, w' = -a w + K V for each rotor, switched between
the models (K, a) of Table 5 by the rule <code>switching</code> (<code>phase</code>: the commanded
movement phase picks each rotor's model; <code>speed</code>: the model whose operating speed is nearest
the rotor's, with hysteresis; <code>interpolated</code>: K and a linear in speed). At the start of each
step each rotor picks its model, then advances exactly: with V clamped to [0, V_max] and
w_ss = K V / a, w &larr; max(w_ss + (w - w_ss) exp(-a h), 0). Outputs have no direct feedthrough.
Inputs can be interpolated: given the rate of V (<code>fmi2SetRealInputDerivatives</code>, order 1)
the voltage is a ramp over the step, clamped, and the step is exact under it; the input then moves
along its ramp and keeps its rate until another is set. <code>fmi2GetRealOutputDerivatives</code>
(order 1) gives w' = -a w + K clamp(V) now, with the model the next step starts with.
Native C twin of the pythonfmu <code>Propulsion.fmu</code>; source in <code>sources/</code>.""",
            _propulsion_constants,
            exact_initial_dependencies=True,
        ),
        NativeModel(
            "RigidBodyNative", RIGID_BODY, HERE / "rigid_body.c",
            "Newton-Euler rigid body of the quadrotor, quaternion attitude by RK4 substeps "
            "(native C twin of RigidBody.fmu)",
            """The rigid body of the quadcosim quadrotor (Norouzi Ghazbi et al., Eqs. 9-27 as corrected in
docs/model.md): thrust b w<sup>2</sup> along body z, drag, rotor torques, gyroscopic and reaction
terms of the rotors. The attitude is a unit quaternion integrated by RK4 substeps of at most
<code>max_substep</code>; Euler angles (psi unwrapped) and Euler rates are outputs. Rotor speeds are
held over a step (their jump gives the reaction impulse on r), or, given their rates
(<code>fmi2SetRealInputDerivatives</code>, order 1), are ramps within it.
<code>fmi2GetRealOutputDerivatives</code> (order 1) gives every output's time derivative now.
No direct feedthrough. The operations are those of quadcosim/components/rigid_body.py in the same
order. Native C twin of the pythonfmu <code>RigidBody.fmu</code>; source in <code>sources/</code>.""",
            _rigid_body_constants,
            n_extra=13 + 4,  # the state (x, v, quaternion, body rates), and the speeds of the last step
        ),
        NativeModel(
            "ControllerNative", CONTROLLER, HERE / "controller.c",
            "PD attitude controller through the virtual inputs, with mixing and clamping "
            "(native C twin of Controller.fmu)",
            """The PD attitude controller of the quadcosim quadrotor (Norouzi Ghazbi et al., Eqs. 28-30,
Table 7): U1 = k (Kp1 (phi_ref - phi) - Kd1 phi_dot) + U1_ff, likewise U2 on theta and U3 on psi
(k converts radians to <code>angle_unit</code>), U4 = U4_trim + U4_ff; the voltages are the mix of U
clamped to [0, V_max]; the movement phase follows the references and offsets unless
<code>phase_cmd</code> sets it. U4_trim is a parameter whose start value is the trim of
quadcosim/components/trim.py, computed when the FMU is built. Algebraic: the outputs depend directly
on the inputs. Inputs can be interpolated (they move along their ramps over a step), and
<code>fmi2GetRealOutputDerivatives</code> (order 1) gives the voltages' and virtual inputs' rates.
Native C twin of the pythonfmu <code>Controller.fmu</code>; source in <code>sources/</code>.""",
            _controller_constants,
            feedthrough=True,
        ),
    )
}  # fmt: skip
DEFAULT_MODEL = "PropulsionNative"
#: The propulsion's physics (kept for callers that knew only it).
C_SOURCE = MODELS[DEFAULT_MODEL].c_source


class NativeBuildError(RuntimeError):
    """The native FMU cannot be built; the message names the compiler or file at fault."""


def native_model(name: str) -> NativeModel:
    """The native model called `name` (a key of MODELS); NativeBuildError naming the known ones."""
    try:
        return MODELS[name]
    except KeyError:
        raise NativeBuildError(f"no native model {name!r} (known: {', '.join(MODELS)})") from None


def _check_of(variable: Variable) -> str | None:
    """Why the C code cannot check `variable` as the table does, or None."""
    check = variable.check
    if check is None or (variable.type == "Real" and check in REAL_CHECKS):
        return None if variable.type != "String" else "a String needs a one_of check"
    if variable.type == "Integer" and hasattr(check, "low"):
        return None
    if variable.type == "String" and hasattr(check, "choices"):
        return None
    return f"no C check for {check.rule!r}"


def variables(params: Parameters, model: NativeModel | None = None) -> tuple[Variable, ...]:
    """The FMU's variables in value-reference order: the table's, Reals, Integers, Booleans, Strings."""
    model = model or MODELS[DEFAULT_MODEL]
    table = model.interface.table(params).variables
    other = sorted({v.type for v in table} - set(TYPE_ORDER))
    if other:
        raise NativeBuildError(f"variable table of {model.identifier}: the C code has no "
                               f"{', '.join(other)} variables")
    for variable in table:
        problem = _check_of(variable)
        if problem:
            raise NativeBuildError(f"variable table of {model.identifier}: {variable.name}: {problem}")
        if variable.derivative_order and variable.type != "Real":
            raise NativeBuildError(f"variable table of {model.identifier}: {variable.name} is not a Real "
                                   "and cannot have derivatives")
    return tuple(sorted(table, key=lambda v: TYPE_ORDER.index(v.type)))  # stable: rows stay together


def _with_derivatives(table: tuple[Variable, ...], causality: str) -> list[Variable]:
    return [v for v in table if v.causality == causality and v.derivative_order > 0]


def macro(row: Row) -> str:
    """The C name of a row's group: its name without the indices, upper case (`w{i}_0`: W_0)."""
    return re.sub(r"\{\w+\}", "", row.name).upper()


def _start(variable: Variable):
    """The start value the FMU declares: none for outputs (calculated at initialization)."""
    return None if variable.causality == "output" else variable.start


def _number(value: float | int) -> str:
    """A start value as text that C and XML read back to the same double (shortest round trip)."""
    return repr(float(value)) if isinstance(value, float) else str(value)


def _xml_value(variable: Variable, value) -> str:
    if variable.type == "Boolean":
        return "true" if value else "false"
    return value if variable.type == "String" else _number(value)


def _dependencies(table: tuple[Variable, ...], names) -> str:
    """ModelStructure dependency list: 1-based indices of `names`, in increasing order."""
    index = {variable.name: k for k, variable in enumerate(table, start=1)}
    return " ".join(str(k) for k in sorted(index[name] for name in names))


def model_description(model: NativeModel, table: tuple[Variable, ...], guid: str, fmi: int = 2) -> str:
    """modelDescription.xml of the FMU in FMI version `fmi` (2 or 3)."""
    about = metadata("quadcosim")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": model.identifier,
        "guid": guid,
        "description": model.description,
        "author": about["Author"],
        "version": about["Version"],
        "license": about.get("License-Expression") or about["License"],
        "generationTool": "quadcosim quadcosim/fmus/native/build.py",
        "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0",
    })
    cosim = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model.identifier,
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": str(bool(_with_derivatives(table, "input"))).lower(),
        "maxOutputDerivativeOrder": str(max((v.derivative_order for v in _with_derivatives(table, "output")),
                                            default=0)),
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false",
    })
    files = ET.SubElement(cosim, "SourceFiles")
    for name in _c_files(model, 2):
        ET.SubElement(files, "File", {"name": name})
    units = ET.SubElement(root, "UnitDefinitions")
    for name in sorted({variable.unit for variable in table} - {None}):
        ET.SubElement(ET.SubElement(units, "Unit", {"name": name}), "BaseUnit",
                      {key: str(value) for key, value in UNITS[name].items()})
    categories = ET.SubElement(root, "LogCategories")
    for _, name, text in LOG_CATEGORIES + (("", "logAll", "all of the above"),):
        ET.SubElement(categories, "Category", {"name": name, "description": text})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stopTime": "1.0", "stepSize": "0.001"})
    model_variables = ET.SubElement(root, "ModelVariables")
    for vr, variable in enumerate(table):
        attributes = {"name": variable.name, "valueReference": str(vr), "description": variable.description,
                      "causality": variable.causality, "variability": variable.variability}
        if variable.causality == "output":
            attributes["initial"] = "calculated"
        element = ET.SubElement(model_variables, "ScalarVariable", attributes)
        typed = {}
        if variable.unit is not None:
            typed["unit"] = variable.unit
        start = _start(variable)
        if start is not None:
            typed["start"] = _xml_value(variable, start)
        for key, value in (("min", variable.minimum), ("max", variable.maximum)):
            if value is not None:
                typed[key] = _number(value)
        ET.SubElement(element, variable.type, typed)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    exact = model.exact_initial_dependencies
    parameters = [v.name for v in table if v.causality == "parameter" and not exact]
    for variable in table:  # in index order, as ModelStructure must be
        if variable.causality == "output":
            index = _dependencies(table, [variable.name])
            known = dict.fromkeys((*variable.init_depends, *parameters))
            for parent, names in ((outputs, variable.depends), (initial, known)):
                dependencies = _dependencies(table, names)
                ET.SubElement(parent, "Unknown", {"index": index, "dependencies": dependencies})
    if fmi == 3:
        root = _fmi3(root, len(table))
    return _xml(root)


def _fmi3(fmi2: ET.Element, time_reference: int) -> ET.Element:
    """The FMI 3.0 description of the FMI 2.0 one `fmi2` (quadcosim/fmus/fmi3/description.py), with
    the output derivatives FMI 3.0 keeps (it has no input derivatives)."""
    root = fmi3_description(fmi2, time_reference, fmi2.get("generationTool"))
    order = fmi2.find("CoSimulation").get("maxOutputDerivativeOrder")
    root.find("CoSimulation").set("maxOutputDerivativeOrder", order)
    return root


def _xml(root: ET.Element) -> str:
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def build_description(model: NativeModel) -> str:
    """sources/buildDescription.xml of the FMI 3.0 FMU: the C files, their language and options."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": model.identifier})
    files = ET.SubElement(configuration, "SourceFileSet", {"language": "C99", "compilerOptions": FP_OPTIONS})
    for name in _c_files(model, 3):
        ET.SubElement(files, "SourceFile", {"name": name})
    ET.SubElement(configuration, "Library", {"name": "m"})
    return _xml(root)


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_array(kind: str, name: str, size: str, items) -> str:
    """A static const C array, several items a line; at least one item (C has no empty arrays):
    0 when there are none."""
    lines, line = [], ""
    for item in list(items) or ["0"]:
        if line and len(line) + len(item) + 2 > 96:
            lines.append(line + ",")
            line = ""
        line = f"{line}, {item}" if line else item
    body = "\n".join(f"    {text}" for text in [*lines, line])
    return f"static const {kind} {name}[{size}] = {{\n{body}\n}};\n"


def _integer_range(variable: Variable) -> tuple[int, int]:
    """The range of an Integer: its check's, else its declared min and max, else any int."""
    if variable.check is not None:
        return variable.check.low, variable.check.high
    low, high = variable.minimum, variable.maximum
    return (INT_MIN if low is None else int(low)), (INT_MAX if high is None else int(high))


def _rule(variable: Variable) -> str | None:
    """The rule a value of `variable` must follow: its check's, or the range of an Integer output."""
    if variable.check is not None:
        return variable.check.rule
    if variable.type == "Integer" and (variable.minimum, variable.maximum) != (None, None):
        return "must be in {}..{}".format(*_integer_range(variable))
    return None


def _rate_unit(unit: str | None) -> str:
    """The unit of a rate of a variable in `unit`: V -> V/s, rad/s -> rad/s2."""
    if unit is None:
        return "1/s"
    return unit[:-2] + "/s2" if unit.endswith("/s") else unit + "/s"


def _size(count: int) -> str:
    return str(max(count, 1))


def c_header(model: NativeModel, table: tuple[Variable, ...], guid: str) -> str:
    """model.h: the table as C (value references, kinds, names, starts, checks, the model's constants)."""
    by_type = {kind: [v for v in table if v.type == kind] for kind in TYPE_ORDER}
    first = dict(zip(TYPE_ORDER, itertools.accumulate((len(by_type[t]) for t in TYPE_ORDER), initial=0)))
    groups: dict[Row, list[int]] = {}  # row -> the value references of its variables
    for vr, variable in enumerate(table):
        groups.setdefault(variable.row, []).append(vr)
    macros = [macro(row) for row in groups]
    if len(set(macros)) != len(macros):
        raise NativeBuildError(f"variable table of {model.identifier}: two rows give the C group "
                               f"{next(m for m in macros if macros.count(m) > 1)}")
    strings = by_type["String"]
    max_choices = max((len(v.check.choices) for v in strings), default=1)
    lines = [
        f"/* {HEADER_NAME} of {model.identifier}: written by quadcosim/fmus/native/build.py from its "
        "variable table; do not edit. */",
        "#ifndef MODEL_H",
        "#define MODEL_H",
        "",
        f"#define MODEL_GUID {_c_string(guid)}",
        f"#define N_VARIABLES {len(table)}",
        f"#define N_REALS {len(by_type['Real'])}  /* Reals have value references 0 .. N_REALS-1 */",
        *(line for kind in TYPE_ORDER[1:] for line in (
            f"#define VR_FIRST_{kind.upper()} {first[kind]}",
            f"#define N_{kind.upper()}S {len(by_type[kind])}")),
        f"#define N_EXTRA {model.n_extra}  /* doubles of the model's own state */",
        f"#define FEEDTHROUGH {int(model.feedthrough)}  /* outputs depend directly on inputs */",
        f"#define N_PHASES {len(phases.PHASES)}",
        "",
        "/* First value reference of each group; the group's k-th variable (0-based) is VR_<group> + k. */",
    ]
    for row, vrs in groups.items():
        names = [table[vr].name for vr in vrs]
        span = names[0] if len(names) == 1 else f"{names[0]}..{names[-1]}"
        unit = f" [{row.unit}]" if row.unit else ""
        lines.append(f"#define VR_{macro(row)} {vrs[0]}  /* {span}{unit}, {row.type} {row.causality} */")
    kinds = sorted(set(KINDS.values()), key=list(KINDS.values()).index)
    lines += [
        "",
        "/* Which states allow setting a variable (modelDescription causality and variability). */",
        f"typedef enum {{ {', '.join(kinds)} }} Kind;",
        "/* The checks of Real values besides being finite (the interface table's). */",
        f"typedef enum {{ CHECK_NONE, {', '.join(REAL_CHECKS.values())} }} Check;",
        "/* Log categories; \"logAll\" stands for all of them. */",
        f"typedef enum {{ {', '.join(c for c, _, _ in LOG_CATEGORIES)}, N_CATEGORIES }} Category;",
        "",
        _c_array("char *const", "VARIABLE_NAMES", "N_VARIABLES", (_c_string(v.name) for v in table)),
        _c_array("Kind", "VARIABLE_KIND", "N_VARIABLES",
                 (KINDS[v.causality, v.variability] for v in table)),
        "/* The rule a refused value breaks (the table's check), or NULL. */",
        _c_array("char *const", "CHECK_RULE", "N_VARIABLES",
                 (_c_string(_rule(v)) if _rule(v) else "NULL" for v in table)),
        "/* Start values by value reference; outputs (calculated at initialization) hold 0 here. */",
        _c_array("double", "REAL_START", "N_REALS",
                 (_number(0.0 if _start(v) is None else _start(v)) for v in by_type["Real"])),
        _c_array("Check", "REAL_CHECK", "N_REALS",
                 (REAL_CHECKS.get(v.check, "CHECK_NONE") for v in by_type["Real"])),
        _c_array("char *const", "RATE_UNIT", "N_REALS",
                 (_c_string(_rate_unit(v.unit)) for v in by_type["Real"])),
        _c_array("int", "INTEGER_START", _size(len(by_type["Integer"])),
                 (_number(0 if _start(v) is None else _start(v)) for v in by_type["Integer"])),
        "/* The range an Integer set must lie in. */",
        _c_array("int", "INTEGER_LOW", _size(len(by_type["Integer"])),
                 (_c_int(_integer_range(v)[0]) for v in by_type["Integer"])),
        _c_array("int", "INTEGER_HIGH", _size(len(by_type["Integer"])),
                 (_c_int(_integer_range(v)[1]) for v in by_type["Integer"])),
        _c_array("int", "BOOLEAN_START", _size(len(by_type["Boolean"])),
                 (str(int(bool(_start(v)))) for v in by_type["Boolean"])),
        "/* Strings take one of their choices; a String variable holds the index of its choice. */",
        f"#define MAX_CHOICES {max_choices}",
        _c_array("int", "STRING_START", _size(len(strings)),
                 (str(v.check.choices.index(v.start)) for v in strings)),
        _c_array("int", "N_CHOICES", _size(len(strings)), (str(len(v.check.choices)) for v in strings)),
        _c_array("char *const", "STRING_CHOICES", f"{_size(len(strings))}][MAX_CHOICES",
                 ("{" + ", ".join(map(_c_string, v.check.choices)) + "}" for v in strings)),
        "/* Inputs: the order of input derivatives taken; outputs: of output derivatives given; else 0. */",
        _c_array("int", "DERIVATIVE_ORDER", "N_VARIABLES", (str(v.derivative_order) for v in table)),
        *(f"#define {name} {_c_string(', '.join(v.name for v in _with_derivatives(table, causality)))}"
          for name, causality in (("INTERPOLATED", "input"), ("DIFFERENTIATED", "output"))),
        _c_array("char *const", "CATEGORY_NAMES", "N_CATEGORIES",
                 (_c_string(name) for _, name, _ in LOG_CATEGORIES)),
        f"/* The constants of {model.c_source.name}. */",
        *model.constants(table),
        "#endif",
        "",
    ]
    return "\n".join(lines)


def _c_int(value: int) -> str:
    return "(-2147483647 - 1)" if value == INT_MIN else str(value)


def documentation(model: NativeModel, table: tuple[Variable, ...]) -> str:
    """documentation/index.html: what the FMU does and its variables with units."""
    rows = "\n".join(
        "<tr>" + "".join(f"<td>{html.escape(str(cell))}</td>" for cell in (
            v.name, v.type, v.causality, v.variability,
            "" if _start(v) is None else _start(v), v.unit or "-", v.description)) + "</tr>"
        for v in table)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{model.identifier}</title></head>
<body>
<h1>{model.identifier}</h1>
<p>{model.page}</p>
<table border="1">
<tr><th>name</th><th>type</th><th>causality</th><th>variability</th><th>start</th><th>unit</th>
<th>description</th></tr>
{rows}
</table>
</body></html>
"""


def _c_files(model: NativeModel, fmi: int) -> tuple[str, ...]:
    """The names of the C files compiled into the FMI `fmi` FMU (in sources/)."""
    return GLUE[0].name, FRONT_ENDS[fmi].name, model.c_source.name


def _c_sources(model: NativeModel, fmi: int) -> dict[str, str]:
    """The C files of the FMU's sources/ by name but model.h: the FMI headers, the glue, the physics."""
    paths = (*FMI_HEADERS[fmi], *GLUE, FRONT_ENDS[fmi], model.c_source)
    return {path.name: path.read_text(encoding="utf-8") for path in paths}


def fmu_guid(model: NativeModel, table: tuple[Variable, ...], fmi: int = 2) -> str:
    """GUID from a hash of the C sources, the header and the description: changes only with them."""
    text = "".join(_c_sources(model, fmi).values()) + c_header(model, table, "")
    text += model_description(model, table, "", fmi)
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"quadcosim/{model.identifier}/{digest}")) + "}"


def _compile(model: NativeModel, fmi: int, source_dir: Path, library: Path) -> None:
    """Compile the C files of sources/ (and its headers only) into `library` with $CC (default gcc),
    warnings as errors."""
    compiler = os.environ.get("CC", "gcc")
    if shutil.which(compiler) is None:
        raise NativeBuildError(f"C compiler {compiler!r} not found: install gcc or set CC to a C compiler")
    command = [
        compiler, "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-std=c99",
        FP_OPTIONS,
        "-fvisibility=hidden",  # export the fmi2 functions only
        "-I", str(source_dir), "-o", str(library),
        *(str(source_dir / name) for name in _c_files(model, fmi)), "-lm",
    ]
    library.parent.mkdir(parents=True)
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0 or result.stderr.strip():
        lines = result.stderr.strip().splitlines() or [f"exit status {result.returncode}"]
        first = next((line for line in lines if "error" in line), lines[0])
        raise NativeBuildError(f"{compiler} could not compile {model.c_source}: {first}")


def _zip(root: Path, fmu: Path) -> None:
    """Zip the directory `root` into `fmu` (fixed timestamps, atomic replace)."""
    partial = fmu.with_suffix(".fmu.partial")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(root).as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            archive.writestr(info, path.read_bytes(), zipfile.ZIP_DEFLATED)
    os.replace(partial, fmu)


def is_up_to_date(fmu: Path, model: NativeModel | None = None) -> bool:
    """True when `fmu` exists and is newer than every source it is built from."""
    model = model or MODELS[DEFAULT_MODEL]
    return fmu.exists() and fmu.stat().st_mtime > max(source.stat().st_mtime for source in model.sources)


def default_out(name: str = DEFAULT_MODEL, fmi: int = 2) -> Path:
    """The folder of the per-user cache the FMI `fmi` FMU `name` is built in by default."""
    return cache_dir() / "build" / (name if fmi == 2 else f"{name}-fmi{fmi}")


def build_native(out_dir: Path | str | None = None, name: str = DEFAULT_MODEL, fmi: int = 2) -> Path:
    """Build `out_dir`/`name`.fmu (a key of MODELS), an FMI `fmi` (2 or 3) FMU, unless it is newer
    than its sources; returns its path. Default folder: `default_out(name, fmi)`.
    """
    model = native_model(name)
    if fmi not in FRONT_ENDS:
        versions = " or ".join(map(str, FMI_VERSIONS))
        raise NativeBuildError(f"fmi = {fmi!r}: the native FMUs are FMI {versions}")
    out_dir = default_out(name, fmi) if out_dir is None else Path(out_dir)
    fmu = out_dir / f"{model.identifier}.fmu"
    if is_up_to_date(fmu, model):
        return fmu
    table = variables(load_parameters(), model)
    guid = fmu_guid(model, table, fmi)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="native-fmu-") as tmp:
        root = Path(tmp)
        sources = root / "sources"
        sources.mkdir()
        for file_name, text in _c_sources(model, fmi).items():
            (sources / file_name).write_text(text, encoding="utf-8")
        (sources / HEADER_NAME).write_text(c_header(model, table, guid), encoding="utf-8")
        if fmi == 3:
            (sources / "buildDescription.xml").write_text(build_description(model), encoding="utf-8")
        library = f"{model.identifier}{fmpy.sharedLibraryExtension}"
        platform = fmpy.platform if fmi == 2 else fmpy.platform_tuple
        _compile(model, fmi, sources, root / "binaries" / platform / library)
        description = model_description(model, table, guid, fmi)
        (root / "modelDescription.xml").write_text(description, encoding="utf-8")
        (root / "documentation").mkdir()
        (root / "documentation" / "index.html").write_text(documentation(model, table), encoding="utf-8")
        _zip(root, fmu)
    return fmu


def build_all(out_dir: Path | str | None = None, fmi: int = 2) -> dict[str, Path]:
    """Build every native FMU in FMI version `fmi` (into `out_dir`, default each one's
    `default_out`); name -> path."""
    return {name: build_native(out_dir, name, fmi) for name in MODELS}


def main(argv: list[str] | None = None) -> int:
    """`python -m quadcosim.fmus.native.build [--out DIR] [MODEL ...]`: build the FMUs, print their paths."""
    parser = argparse.ArgumentParser(
        prog="python -m quadcosim.fmus.native.build", description=__doc__.splitlines()[0]
    )
    parser.add_argument("models", nargs="*", metavar="MODEL", help=f"of {', '.join(MODELS)} (default: all)")
    parser.add_argument("--out", type=Path, help="output folder (default: each one's in the cache)")
    parser.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=2, help="FMI version (default: 2)")
    args = parser.parse_args(argv)
    try:
        for name in args.models or MODELS:
            print(build_native(args.out, name, args.fmi))
    except NativeBuildError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
