"""FMI 3.0 co-simulation FMUs written in C, as another tool would deliver them: to test the master
on FMI 3.0 FMUs that are not ours.

  - Terminator3 (`build_terminator3`): y' = u [m/s] from y0 [m], t_out = time [s]; the step that
    reaches the parameter t_end [s] ends the simulation as the parameter `ending` says
    (c_fmus/terminator3.c): 1 terminateSimulation (with an early return at t_end when allowed),
    2 fmi3Discard with terminateSimulation at t_end, 3 an early return at t_end, allowed or not.
  - Types3 (`build_types3`): an input and an output of each FMI 3.0 scalar type (Float32, Float64,
    Int8 .. UInt64, Boolean, String, Binary, the Enumeration `Mode`), each output following its
    input with direct feedthrough, the UInt32 output `steps` (none), the tunable parameter `gain`
    and two array outputs, a_out[3] (Float64) and m_out[2, 2] (Int16) (c_fmus/types3.c). Outputs
    and inputs of a type match, so two instances can be wired output -> input.
  - Motors3 (`build_motors3`): c_fmus.MOTORS (the contract of the Propulsion: V1..V4 [V], phase,
    w1..w4 [rad/s], w1_0..w4_0 [rad/s]) as FMI 3.0 Float64s and an Int32, which gives the first
    derivatives of w1..w4 through fmi3GetOutputDerivatives (maxOutputDerivativeOrder 1,
    c_fmus/motors3.c).

Each FMU is one small C model over one skeleton of the FMI 3.0 co-simulation API
(c_fmus/fmi3_cosimulation.c, c_fmus/model3.h: every argument checked, errors answer fmi3Error with
a logged message, FMU states can be got, set and freed, output derivatives given up to the
model's `derivative_order`, every FMI 3.0 function exported, as fmpy loads them all). The
variables below are the one source of the modelDescription.xml (units, TypeDefinitions,
ModelStructure Output and InitialUnknown with dependencies, DefaultExperiment,
maxOutputDerivativeOrder) and of the C header variables.h (gcc -std=c99 -Werror, fmpy's FMI 3.0
headers). A variable's value reference is its position, 0 being the independent variable `time`
that FMI 3.0 requires. They are built and cached as the FMI 2.0 ones are
(tests/support/c_fmus.py, `build`).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import fmpy

from quadcosim.orchestrator.fmi.fmu3 import TYPES
from tests.support import c_fmus
from tests.support.c_fmus import MODE_ITEMS, _c_string

SKELETON = ("fmi3_cosimulation.c", "model3.h")
#: The other FMI 3.0 functions are stubs that take their arguments and answer fmi3Error.
COMPILE = (*c_fmus.COMPILE, "-Wno-unused-parameter")
#: A C double holds every value of these types exactly: their range is checked with min and max.
NARROW = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Enumeration")
#: The C Type of model3.h of each FMI 3.0 type, and the array of Values it is kept in.
STORAGE = {"Enumeration": "int64", **{t: t.lower() for t in (
    "Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean",
    "String", "Binary")}}  # fmt: skip


@dataclass(frozen=True)
class Variable(c_fmus.Variable):
    """One variable of a C FMI 3.0 FMU: c_fmus.Variable's fields, with `type` an FMI 3.0 type
    (Enumeration: of the model's one enumeration type), a Binary's `start` as hexadecimal text,
    causality `independent` too, and `shape`, an array's dimensions."""

    shape: tuple[int, ...] = ()

    @property
    def variability(self) -> str:
        if self.causality == "parameter":
            return "tunable" if self.tunable else "fixed"
        return "continuous" if self.type.startswith("Float") else "discrete"

    @property
    def size(self) -> int:
        return math.prod(self.shape)


TIME = Variable("time", "Float64", "independent", "simulation time", unit="s")


def model(identifier: str, description: str, variables: tuple[Variable, ...], **more) -> c_fmus.Model:
    """A C FMI 3.0 FMU (a c_fmus.Model): its variables after `time`, the independent variable."""
    return c_fmus.Model(identifier, description, (TIME, *variables), **more)


def _float(name, causality, description, unit, start=None, **more) -> Variable:
    return Variable(name, "Float64", causality, description, start, unit, **more)


def as_fmi3(variable: c_fmus.Variable) -> Variable:
    """An FMI 2.0 C FMU's variable as FMI 3.0's: a Real a Float64, an Integer an Int32."""
    kind = {"Real": "Float64", "Integer": "Int32"}.get(variable.type, variable.type)
    fields = {f.name: getattr(variable, f.name) for f in dataclasses.fields(variable)}
    return Variable(**{**fields, "type": kind})


#: Terminator3: c_fmus.TERMINATOR's variables, and how its step to t_end ends.
TERMINATOR_T_END, TERMINATOR_U = c_fmus.TERMINATOR_T_END, c_fmus.TERMINATOR_U
TERMINATOR3 = model(
    "Terminator3",
    c_fmus.TERMINATOR.description,
    (
        *map(as_fmi3, c_fmus.TERMINATOR.variables),
        Variable("ending", "Int32", "parameter", "how the step to t_end ends: 1 terminateSimulation, 2 "
                 "fmi3Discard and terminateSimulation, 3 an early return", 1, minimum=1, maximum=3),
    ),
    stop_time=c_fmus.TERMINATOR.stop_time,
    step_size=c_fmus.TERMINATOR.step_size,
)  # fmt: skip

#: Types3's scalar types (name prefix, type) and the start values of its inputs and parameter:
#: near the ends of each range, so that a value cut to another width shows.
SCALARS = (("f32", "Float32"), ("f64", "Float64"), ("i8", "Int8"), ("u8", "UInt8"), ("i16", "Int16"),
           ("u16", "UInt16"), ("i32", "Int32"), ("u32", "UInt32"), ("i64", "Int64"), ("u64", "UInt64"),
           ("b", "Boolean"), ("s", "String"), ("x", "Binary"), ("e", "Enumeration"))  # fmt: skip
TYPES3_START = {
    "f32_in": 0.5, "f64_in": 0.25, "i8_in": -100, "u8_in": 200, "i16_in": -30000, "u16_in": 60000,
    "i32_in": -2_000_000_000, "u32_in": 4_000_000_000, "i64_in": -9_000_000_000_000_000_000,
    "u64_in": 18_000_000_000_000_000_000, "b_in": True, "s_in": "step", "x_in": "00ff10", "e_in": 2,
    "gain": 1.0,
}  # fmt: skip


def _items(type_name: str) -> dict:
    """The min and max of an Enumeration of Mode's items."""
    return {"minimum": 1, "maximum": len(MODE_ITEMS)} if type_name == "Enumeration" else {}


TYPES3 = model(
    "Types3",
    "One input and output of each FMI 3.0 scalar type, the outputs from the inputs, time and the steps "
    "done, and two array outputs",
    (
        *(Variable(f"{p}_in", t, "input", f"the input of {p}_out", TYPES3_START[f"{p}_in"],
                   unit="s" if p == "f64" else None, **_items(t))
          for p, t in SCALARS),
        *(Variable(f"{p}_out", t, "output", f"{p}_in and the time or the steps done (c_fmus/types3.c)",
                   unit="s" if p == "f64" else None, depends=(f"{p}_in",), initial_depends=(f"{p}_in",),
                   **_items(t))
          for p, t in SCALARS),
        Variable("steps", "UInt32", "output", "steps done"),
        _float("a_out", "output", "time, 2 time, 3 time", "s", shape=(3,)),
        Variable("m_out", "Int16", "output", "steps, -steps; 2 steps, -2 steps", shape=(2, 2)),
        Variable("gain", "Float64", "parameter", "factor of the time in f64_out", TYPES3_START["gain"],
                 tunable=True),
    ),
    stop_time=1.0,
    step_size=0.125,  # a double: t + h is the next point exactly, whether a host passes h or the difference
    enumeration=("Mode", MODE_ITEMS),
)  # fmt: skip

#: Motors3: Motors' variables in FMI 3.0 types, with the rotor speeds' derivatives.
MOTORS3 = model(
    "Motors3",
    c_fmus.MOTORS.description + "; the first derivatives of w1..w4",
    tuple(map(as_fmi3, c_fmus.MOTORS.variables)),
    stop_time=c_fmus.MOTORS.stop_time,
    step_size=c_fmus.MOTORS.step_size,
    derivative_order=1,
)


def _text(value) -> str:
    """A start value as modelDescription.xml writes it."""
    if isinstance(value, bool):
        return str(value).lower()
    return repr(float(value)) if isinstance(value, float) else str(value)


def model_description(model: c_fmus.Model, token: str) -> str:
    """The FMU's modelDescription.xml (FMI 3.0)."""
    root = ET.Element("fmiModelDescription", fmiVersion="3.0", modelName=model.identifier,
                      instantiationToken=token, description=model.description,
                      generationTool="quadcosim tests/support/c_fmus3.py", variableNamingConvention="flat")
    ET.SubElement(root, "CoSimulation", modelIdentifier=model.identifier, needsExecutionTool="false",
                  canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUState="true",
                  canSerializeFMUState="false", providesDirectionalDerivative="false",
                  canHandleVariableCommunicationStepSize="true",
                  maxOutputDerivativeOrder=str(model.derivative_order),
                  providesIntermediateUpdate="false", canReturnEarlyAfterIntermediateUpdate="false",
                  hasEventMode="false")
    c_fmus.unit_definitions(root, model)
    if model.enumeration is not None:
        name, items = model.enumeration
        kind = ET.SubElement(ET.SubElement(root, "TypeDefinitions"), "EnumerationType", name=name)
        for value, item in enumerate(items, start=1):
            ET.SubElement(kind, "Item", name=item, value=str(value))
    c_fmus.categories_and_experiment(root, model)
    listed = ET.SubElement(root, "ModelVariables")
    for vr, variable in enumerate(model.variables):
        element = ET.SubElement(listed, variable.type, name=variable.name, valueReference=str(vr),
                                description=variable.description, causality=variable.causality,
                                variability=variable.variability)
        if variable.type == "Enumeration":
            element.set("declaredType", model.enumeration[0])
        if variable.causality == "output":
            element.set("initial", "calculated")
        for key, value in (("unit", variable.unit), ("min", variable.minimum), ("max", variable.maximum)):
            if value is not None:
                element.set(key, value if key == "unit" else _text(value))
        if variable.start is not None and variable.type in ("String", "Binary"):
            ET.SubElement(element, "Start", value=str(variable.start))
        elif variable.start is not None:
            element.set("start", _text(variable.start))
        for extent in variable.shape:
            ET.SubElement(element, "Dimension", start=str(extent))
    structure = ET.SubElement(root, "ModelStructure")
    vrs = {variable.name: vr for vr, variable in enumerate(model.variables)}
    for part, attribute in (("Output", "depends"), ("InitialUnknown", "initial_depends")):
        for variable in model.variables:
            if variable.causality == "output":
                dependencies = sorted(vrs[name] for name in getattr(variable, attribute))
                ET.SubElement(structure, part, valueReference=str(vrs[variable.name]),
                              dependencies=" ".join(map(str, dependencies)))
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _bound(variable: Variable, value: float | None, high: bool) -> str:
    """A C double of the variable's min (or max, `high`): the declared one, else its type's (only
    where a double holds every value), else an infinity."""
    if value is not None:
        return repr(float(value))
    kind = TYPES.get(variable.type)
    if variable.type in NARROW and kind.kind == "Integer":
        return repr(float(kind.high if high else kind.low))
    return "INFINITY" if high else "-INFINITY"


def _start(variable: Variable, at: int) -> str:
    """The C statement that sets the variable's start value."""
    field = STORAGE[variable.type]
    if variable.type == "String":
        return f"strcpy((v)->string[{at}], {_c_string(variable.start)});"
    if variable.type == "Binary":
        data = bytes.fromhex(variable.start)
        text = "".join(f"\\x{b:02x}" for b in data)
        size = len(data)
        return f'(v)->binary[{at}].size = {size}; memcpy((v)->binary[{at}].bytes, "{text}", {size});'
    if variable.type == "Boolean":
        literal = "fmi3True" if variable.start else "fmi3False"
    elif variable.type in ("Int64", "UInt64"):
        literal = f"{variable.start}{'U' if variable.type == 'UInt64' else ''}LL"
    else:
        literal = repr(variable.start) + ("f" if variable.type == "Float32" else "")
    return f"(v)->{field}[{at}] = {literal};"


def c_header(model: c_fmus.Model, token: str) -> str:
    """variables.h: the model's variables for model3.h (counts, value references, the table,
    START_VALUES)."""
    lines = [f"/* variables.h of {model.identifier}: written by tests/support/c_fmus3.py; do not edit. */",
             f"#define MODEL_NAME {_c_string(model.identifier)}", f"#define MODEL_TOKEN {_c_string(token)}",
             f"#define N_VARIABLES {len(model.variables)}",
             f"#define MAX_OUTPUT_DERIVATIVE_ORDER {model.derivative_order}"]
    if model.enumeration is not None:
        lines.append(f"#define N_{model.enumeration[0].upper()}_ITEMS {len(model.enumeration[1])}")
    counts: dict[str, int] = {}
    rows, starts = [], []
    for vr, variable in enumerate(model.variables):
        field = STORAGE[variable.type]
        at = counts.get(field, 0)
        counts[field] = at + variable.size
        unit = f" [{variable.unit}]" if variable.unit else ""
        lines += [f"#define VR_{variable.name.upper()} {vr}  /* {variable.name}{unit}, {variable.type} "
                  f"{variable.causality} */", f"#define AT_{variable.name.upper()} {at}"]
        bounds = f"{_bound(variable, variable.minimum, False)}, {_bound(variable, variable.maximum, True)}"
        rows.append(f"    {{{_c_string(variable.name)}, T_{field.upper()}, {variable.kind}, {at}, "
                    f"{variable.size}, {bounds}}},")
        if variable.start is not None:
            starts.append(_start(variable, at))
    lines += [f"#define N_{name.upper()} {counts.get(name, 0)}" for name in dict.fromkeys(STORAGE.values())]
    lines += ["static const Variable VARIABLES[N_VARIABLES] = {", *rows, "};",
              "#define START_VALUES(v) do { \\", *(f"    {s} \\" for s in starts), "} while (0)"]
    return "\n".join(lines) + "\n"


FMI3 = c_fmus.Standard(SKELETON, COMPILE, model_description, c_header, fmpy.platform_tuple)


def build_terminator3(folder: Path | str | None = None) -> Path:
    """Terminator3.fmu (see the module's docstring and c_fmus/terminator3.c)."""
    return c_fmus.build(TERMINATOR3, folder, FMI3)


def build_types3(folder: Path | str | None = None) -> Path:
    """Types3.fmu (see the module's docstring and c_fmus/types3.c)."""
    return c_fmus.build(TYPES3, folder, FMI3)


def build_motors3(folder: Path | str | None = None) -> Path:
    """Motors3.fmu (see the module's docstring and c_fmus/motors3.c)."""
    return c_fmus.build(MOTORS3, folder, FMI3)


def main(argv: list[str]) -> int:
    """`python -m tests.support.c_fmus3 FOLDER`: the three FMUs into FOLDER."""
    if len(argv) != 1:
        print("usage: python -m tests.support.c_fmus3 FOLDER", file=sys.stderr)
        return 2
    for make in (build_terminator3, build_types3, build_motors3):
        print(make(argv[0]))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
