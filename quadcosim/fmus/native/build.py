"""Build PropulsionNative.fmu: the propulsion as a native FMI 2.0 co-simulation FMU written in C.

Propulsion.fmu's interface table (quadcosim/fmus/interface/propulsion.py, defaults from
quadcosim/components/) gives
everything the FMU declares: modelDescription.xml, the C header propulsion_model.h (value
references, start values, names, kinds, GUID) that propulsion.c is compiled with, and
documentation/index.html. Its value references number the table's variables Reals first, then
Integers, then Strings, each row's variables consecutive: a row `speed{j}` is the C group
VR_SPEED, its k-th variable (0-based) VR_SPEED + k.
The table's derivative orders give canInterpolateInputs (the inputs V{i}, ramps within a step)
and maxOutputDerivativeOrder (the outputs w{i}), which the C code implements for those rows only.
`python -m quadcosim.fmus.native.build [--out DIR]` builds it; `build_native` does the same from Python.
"""

from __future__ import annotations

import argparse
import hashlib
import html
import os
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
import uuid
import xml.etree.ElementTree as ET
import zipfile
from importlib.metadata import metadata
from pathlib import Path

import fmpy

from quadcosim import components
from quadcosim.cache import cache_dir
from quadcosim.components import phases
from quadcosim.components.parameters import DEFAULT_FILE, Parameters, load_parameters
from quadcosim.components.propulsion import SWITCHING_RULES
from quadcosim.fmus import interface
from quadcosim.fmus.interface.propulsion import PROPULSION, ROTORS
from quadcosim.fmus.interface.table import Row, Variable
from quadcosim.fmus.interface.units import UNITS

HERE = Path(__file__).resolve().parent
C_SOURCE = HERE / "propulsion.c"
HEADER_NAME = "propulsion_model.h"
MODEL_IDENTIFIER = "PropulsionNative"
#: Files whose change makes the FMU stale: the C code, this build, the table and the defaults' sources.
SOURCES = (
    C_SOURCE,
    Path(__file__).resolve(),
    DEFAULT_FILE,
    *sorted(Path(interface.__file__).resolve().parent.glob("*.py")),
    *sorted(Path(components.__file__).resolve().parent.glob("*.py")),
)

N_ROTORS = len(ROTORS)
#: Log categories: C enum name, FMI name, what it logs. "logAll" switches every one.
LOG_CATEGORIES = (
    ("LOG_EVENTS", "logEvents", "initialization, reset, and every change of a rotor's model"),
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
TYPE_ORDER = ("Real", "Integer", "String")  # value references are numbered in this order
#: The rows whose derivatives the C code implements: input rates (ramps) and output rates.
DERIVATIVE_ROWS = {"input": "V{i}", "output": "w{i}"}


class NativeBuildError(RuntimeError):
    """The native FMU cannot be built; the message names the compiler or file at fault."""


def variables(params: Parameters) -> tuple[Variable, ...]:
    """The FMU's variables in value-reference order: Propulsion's, Reals, Integers, then Strings."""
    table = PROPULSION.table(params).variables
    other = sorted({v.type for v in table} - set(TYPE_ORDER))
    if other:
        raise NativeBuildError(f"variable table: the C code has no {', '.join(other)} variables")
    for variable in table:
        if variable.derivative_order and DERIVATIVE_ROWS.get(variable.causality) != variable.row.name:
            raise NativeBuildError(f"variable table: the C code has no derivatives of {variable.name}")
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


def _dependencies(table: tuple[Variable, ...], names) -> str:
    """ModelStructure dependency list: 1-based indices of `names`, in increasing order."""
    index = {variable.name: k for k, variable in enumerate(table, start=1)}
    return " ".join(str(k) for k in sorted(index[name] for name in names))


def model_description(table: tuple[Variable, ...], guid: str) -> str:
    """modelDescription.xml of the FMU."""
    about = metadata("quadcosim")
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": MODEL_IDENTIFIER,
        "guid": guid,
        "description": "Four first-order DC motors switched between the models of Table 5 "
                       "(native C twin of Propulsion.fmu)",
        "author": about["Author"],
        "version": about["Version"],
        "license": about.get("License-Expression") or about["License"],
        "generationTool": "quadcosim quadcosim/fmus/native/build.py",
        "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0",
    })
    cosim = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": MODEL_IDENTIFIER,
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
    ET.SubElement(ET.SubElement(cosim, "SourceFiles"), "File", {"name": C_SOURCE.name})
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
            typed["start"] = start if variable.type == "String" else _number(start)
        for key, value in (("min", variable.minimum), ("max", variable.maximum)):
            if value is not None:
                typed[key] = _number(value)
        ET.SubElement(element, variable.type, typed)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for variable in table:  # in index order, as ModelStructure must be
        if variable.causality == "output":
            index = _dependencies(table, [variable.name])
            for parent, names in ((outputs, variable.depends), (initial, variable.init_depends)):
                dependencies = _dependencies(table, names)
                ET.SubElement(parent, "Unknown", {"index": index, "dependencies": dependencies})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_array(kind: str, name: str, size: str, items) -> str:
    """A static const C array, several items a line (items contain no spaces)."""
    body = textwrap.fill(", ".join(items), width=100, initial_indent="    ", subsequent_indent="    ",
                         break_long_words=False, break_on_hyphens=False)
    return f"static const {kind} {name}[{size}] = {{\n{body}\n}};\n"


def c_header(table: tuple[Variable, ...], guid: str) -> str:
    """propulsion_model.h: the table as C (value references, kinds, names, starts, enums)."""
    by_type = {kind: [v for v in table if v.type == kind] for kind in TYPE_ORDER}
    groups: dict[Row, list[int]] = {}  # row -> the value references of its variables
    for vr, variable in enumerate(table):
        groups.setdefault(variable.row, []).append(vr)
    lines = [
        f"/* {HEADER_NAME}: written by quadcosim/fmus/native/build.py from its variable table; "
        "do not edit. */",
        "#ifndef PROPULSION_MODEL_H",
        "#define PROPULSION_MODEL_H",
        "",
        f"#define MODEL_GUID {_c_string(guid)}",
        f"#define N_ROTORS {N_ROTORS}",
        f"#define N_MODELS {sum(macro(v.row) == 'SPEED' for v in table)}",
        f"#define N_PHASES {len(phases.PHASES)}",
        f"#define N_VARIABLES {len(table)}",
        f"#define N_REALS {len(by_type['Real'])}  /* Reals have value references 0 .. N_REALS-1 */",
        f"#define VR_FIRST_INTEGER {len(by_type['Real'])}",
        f"#define N_INTEGERS {len(by_type['Integer'])}",
        "",
        "/* First value reference of each group; the group's k-th variable (0-based) is VR_<group> + k.",
        "   phaseP_modelI is VR_PHASE_MODEL + (P-1)*N_ROTORS + (I-1). */",
    ]
    for row, vrs in groups.items():
        names = [table[vr].name for vr in vrs]
        span = names[0] if len(names) == 1 else f"{names[0]}..{names[-1]}"
        unit = f" [{row.unit}]" if row.unit else ""
        lines.append(f"#define VR_{macro(row)} {vrs[0]}  /* {span}{unit}, {row.type} {row.causality} */")
    kinds = sorted(set(KINDS.values()), key=list(KINDS.values()).index)
    rules = [f"RULE_{rule.upper()}" for rule in SWITCHING_RULES]
    lines += [
        "",
        "/* Which states allow setting a variable (modelDescription causality and variability). */",
        f"typedef enum {{ {', '.join(kinds)} }} Kind;",
        "/* The switching rules, as the String parameter `switching` names them. */",
        f"typedef enum {{ {', '.join(rules)}, N_RULES }} Rule;",
        "/* Log categories; \"logAll\" stands for all of them. */",
        f"typedef enum {{ {', '.join(c for c, _, _ in LOG_CATEGORIES)}, N_CATEGORIES }} Category;",
        f"#define RULE_START RULE_{next(v.start for v in table if v.name == 'switching').upper()}",
        "",
        _c_array("char *const", "VARIABLE_NAMES", "N_VARIABLES", (_c_string(v.name) for v in table)),
        _c_array("Kind", "VARIABLE_KIND", "N_VARIABLES",
                 (KINDS[v.causality, v.variability] for v in table)),
        "/* Start values by value reference; outputs (calculated at initialization) hold 0 here. */",
        _c_array("double", "REAL_START", "N_REALS",
                 (_number(0.0 if _start(v) is None else _start(v)) for v in by_type["Real"])),
        _c_array("int", "INTEGER_START", "N_INTEGERS",
                 (_number(0 if _start(v) is None else _start(v)) for v in by_type["Integer"])),
        "/* Inputs: the order of input derivatives taken; outputs: of output derivatives given; else 0. */",
        _c_array("int", "DERIVATIVE_ORDER", "N_VARIABLES", (str(v.derivative_order) for v in table)),
        *(f"#define {macro} {_c_string(', '.join(v.name for v in _with_derivatives(table, causality)))}"
          for macro, causality in (("INTERPOLATED", "input"), ("DIFFERENTIATED", "output"))),
        _c_array("char *const", "RULE_NAMES", "N_RULES", map(_c_string, SWITCHING_RULES)),
        _c_array("char *const", "CATEGORY_NAMES", "N_CATEGORIES",
                 (_c_string(name) for _, name, _ in LOG_CATEGORIES)),
        "#endif",
        "",
    ]
    return "\n".join(lines)


def documentation(table: tuple[Variable, ...]) -> str:
    """documentation/index.html: what the FMU does and its variables with units."""
    rows = "\n".join(
        "<tr>" + "".join(f"<td>{html.escape(str(cell))}</td>" for cell in (
            v.name, v.type, v.causality, v.variability,
            "" if _start(v) is None else _start(v), v.unit or "-", v.description)) + "</tr>"
        for v in table)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{MODEL_IDENTIFIER}</title></head>
<body>
<h1>{MODEL_IDENTIFIER}</h1>
<p>The four DC motors of the quadcosim quadrotor, w' = -a w + K V for each rotor, switched between
the models (K, a) of Table 5 by the rule <code>switching</code> (<code>phase</code>: the commanded
movement phase picks each rotor's model; <code>speed</code>: the model whose operating speed is nearest
the rotor's, with hysteresis; <code>interpolated</code>: K and a linear in speed). At the start of each
step each rotor picks its model, then advances exactly: with V clamped to [0, V_max] and
w_ss = K V / a, w &larr; max(w_ss + (w - w_ss) exp(-a h), 0). Outputs have no direct feedthrough.
Inputs can be interpolated: given the rate of V (<code>fmi2SetRealInputDerivatives</code>, order 1)
the voltage is a ramp over the step, clamped, and the step is exact under it; the input then moves
along its ramp and keeps its rate until another is set. <code>fmi2GetRealOutputDerivatives</code>
(order 1) gives w' = -a w + K clamp(V) now, with the model the next step starts with.
Native C twin of the pythonfmu <code>Propulsion.fmu</code>; source in <code>sources/</code>.</p>
<table border="1">
<tr><th>name</th><th>type</th><th>causality</th><th>variability</th><th>start</th><th>unit</th>
<th>description</th></tr>
{rows}
</table>
</body></html>
"""


def fmu_guid(c_source: str, table: tuple[Variable, ...]) -> str:
    """GUID from a hash of the C source, the header and the description: changes only with them."""
    text = c_source + c_header(table, "") + model_description(table, "")
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"quadcosim/{MODEL_IDENTIFIER}/{digest}")) + "}"


def _compile(source_dir: Path, library: Path) -> None:
    """Compile sources/propulsion.c into `library` with $CC (default gcc), warnings as errors."""
    compiler = os.environ.get("CC", "gcc")
    if shutil.which(compiler) is None:
        raise NativeBuildError(f"C compiler {compiler!r} not found: install gcc or set CC to a C compiler")
    headers = Path(fmpy.__file__).parent / "c-code"
    command = [
        compiler, "-shared", "-fPIC", "-O2", "-Wall", "-Wextra", "-Werror", "-std=c99",
        # no fused multiply-add: the same roundings as quadcosim/components/propulsion.py
        "-ffp-contract=off",
        "-fvisibility=hidden",  # export the fmi2 functions only
        "-I", str(headers), "-I", str(source_dir), "-o", str(library), str(source_dir / C_SOURCE.name), "-lm",
    ]
    library.parent.mkdir(parents=True)
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0 or result.stderr.strip():
        lines = result.stderr.strip().splitlines() or [f"exit status {result.returncode}"]
        first = next((line for line in lines if "error" in line), lines[0])
        raise NativeBuildError(f"{compiler} could not compile {C_SOURCE}: {first}")


def _zip(root: Path, fmu: Path) -> None:
    """Zip the directory `root` into `fmu` (fixed timestamps, atomic replace)."""
    partial = fmu.with_suffix(".fmu.partial")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            info = zipfile.ZipInfo(path.relative_to(root).as_posix(), date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            archive.writestr(info, path.read_bytes(), zipfile.ZIP_DEFLATED)
    os.replace(partial, fmu)


def is_up_to_date(fmu: Path) -> bool:
    """True when `fmu` exists and is newer than every source it is built from."""
    return fmu.exists() and fmu.stat().st_mtime > max(source.stat().st_mtime for source in SOURCES)


def default_out() -> Path:
    """The folder of the per-user cache the FMU is built in by default."""
    return cache_dir() / "build" / MODEL_IDENTIFIER


def build_native(out_dir: Path | str | None = None) -> Path:
    """Build `out_dir`/PropulsionNative.fmu unless it is newer than its sources; returns its path.

    Default folder: `default_out()`.
    """
    out_dir = default_out() if out_dir is None else Path(out_dir)
    fmu = out_dir / f"{MODEL_IDENTIFIER}.fmu"
    if is_up_to_date(fmu):
        return fmu
    table = variables(load_parameters())
    c_source = C_SOURCE.read_text(encoding="utf-8")
    guid = fmu_guid(c_source, table)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="propulsion-native-") as tmp:
        root = Path(tmp)
        sources = root / "sources"
        sources.mkdir()
        (sources / C_SOURCE.name).write_text(c_source, encoding="utf-8")
        (sources / HEADER_NAME).write_text(c_header(table, guid), encoding="utf-8")
        library = f"{MODEL_IDENTIFIER}{fmpy.sharedLibraryExtension}"
        _compile(sources, root / "binaries" / fmpy.platform / library)
        (root / "modelDescription.xml").write_text(model_description(table, guid), encoding="utf-8")
        (root / "documentation").mkdir()
        (root / "documentation" / "index.html").write_text(documentation(table), encoding="utf-8")
        _zip(root, fmu)
    return fmu


def main(argv: list[str] | None = None) -> int:
    """`python -m quadcosim.fmus.native.build [--out DIR]`: build the FMU, print its path."""
    parser = argparse.ArgumentParser(
        prog="python -m quadcosim.fmus.native.build", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--out", type=Path, help=f"output folder (default {default_out()})")
    args = parser.parse_args(argv)
    try:
        print(build_native(args.out))
    except NativeBuildError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
