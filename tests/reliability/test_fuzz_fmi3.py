"""Fault table, row "fuzzing" (docs/reliability.md): FMI 3.0 modelDescriptions from a grammar.

Each document describes a co-simulation FMU of the independent `time` and one to five variables
of FMI 3.0's scalar types (Float32, Float64, the eight integers, Boolean, String, Binary,
Enumeration), each an input, output, parameter or local, with a start, bounds and a unit where
the standard allows them, and its ModelStructure. It is good but for at most one planned fault
that the standard forbids and that would make a run wrong or impossible: a value reference or name
twice, a value outside its type, an undefined unit or type, an unknown value reference in the
ModelStructure, a missing required attribute, an unknown element, a Clock (not supported).
The document goes into a hollow FMU (tests/support/faults.py) and through `read_fmu` and
`check_system`: a good one must pass, a faulty one must be refused in one line (`outcome`).
"""

from __future__ import annotations

import shutil
import tempfile
import zipfile
from contextlib import contextmanager
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from quadcosim.orchestrator.fmi.fmu import read_fmu
from quadcosim.orchestrator.systems.system import System, check_system
from tests.reliability.test_fuzz import FUZZ, as_bytes, outcome
from tests.support import c_fmus3, faults

pytestmark = pytest.mark.slow  # fuzzing
IDENTIFIER = "Fuzzed3"
INTEGERS = {f"{'' if signed else 'U'}Int{bits}": (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed
            else (0, 2**bits - 1) for bits in (8, 16, 32, 64) for signed in (True, False)}  # fmt: skip
FLOATS = ("Float32", "Float64")
TYPES = (*FLOATS, *INTEGERS, "Boolean", "String", "Binary", "Enumeration")
UNITS = ("m", "s", "m/s")
ITEMS = 3  # the Enumeration type Mode has items 1..3
FAULTS = (
    "value reference twice",
    "name twice",
    "causality",
    "start outside its type",
    "undefined unit",
    "undefined type",
    "unknown structure reference",
    "no value reference",
    "no instantiation token",
    "no model identifier",
    "unknown element",
    "input without start",
    "clock",
    "version",
)


@st.composite
def start_value(draw, type_name: str) -> str:
    """A start value of `type_name`, as the XML writes it."""
    if type_name in FLOATS:
        return repr(draw(st.floats(-1e6, 1e6, allow_nan=False, width=32 if type_name == "Float32" else 64)))
    if type_name in INTEGERS:
        low, high = INTEGERS[type_name]
        return str(draw(st.integers(low, high)))
    if type_name == "Enumeration":
        return str(draw(st.integers(1, ITEMS)))
    if type_name == "Boolean":
        return draw(st.sampled_from(["true", "false"]))
    if type_name == "Binary":
        return draw(st.binary(max_size=4)).hex()
    return draw(st.text(alphabet="abc xyz", max_size=6))


def bad_start(type_name: str) -> str:
    """A start value `type_name` cannot hold."""
    if type_name in INTEGERS:
        return str(INTEGERS[type_name][1] + 1)
    if type_name == "Enumeration":
        return "1.5"
    return {"Boolean": "maybe", "Binary": "xyz", "String": None}.get(type_name, "one")


@st.composite
def variable(draw, name: str, reference: int) -> dict:
    """One variable: its element's tag and attributes (causality and variability as allowed)."""
    type_name = draw(st.sampled_from(TYPES))
    causality = draw(st.sampled_from(["input", "output", "parameter", "local"]))
    if causality == "parameter":
        variability = draw(st.sampled_from(["fixed", "tunable"]))
    else:
        variability = "continuous" if type_name in FLOATS else "discrete"
    attributes = {"name": name, "valueReference": str(reference), "causality": causality,
                  "variability": variability}  # fmt: skip
    if type_name == "Enumeration":
        attributes["declaredType"] = "Mode"
    if type_name in FLOATS and draw(st.booleans()):
        attributes["unit"] = draw(st.sampled_from(UNITS))
    if causality in ("input", "parameter") or (causality == "local" and draw(st.booleans())):
        attributes["start"] = draw(start_value(type_name))
        if causality == "local":
            attributes["initial"] = "exact"  # a local's default is calculated, which takes no start
    elif causality == "output":
        attributes["initial"] = "calculated"
    return {"tag": type_name, "attributes": attributes}


def description(variables: list[dict], dependencies: dict[str, list[str]], version: str) -> ET.Element:
    """The document of the variables (after `time`), with outputs depending on the inputs named."""
    root = ET.Element("fmiModelDescription", fmiVersion=version, modelName=IDENTIFIER,
                      instantiationToken="{00000000-0000-0000-0000-000000000003}")  # fmt: skip
    ET.SubElement(root, "CoSimulation", modelIdentifier=IDENTIFIER,
                  canHandleVariableCommunicationStepSize="true")  # fmt: skip
    units = ET.SubElement(root, "UnitDefinitions")
    for name, base in (("m", {"m": "1"}), ("s", {"s": "1"}), ("m/s", {"m": "1", "s": "-1"})):
        ET.SubElement(ET.SubElement(units, "Unit", name=name), "BaseUnit", base)
    mode = ET.SubElement(ET.SubElement(root, "TypeDefinitions"), "EnumerationType", name="Mode")
    for k in range(1, ITEMS + 1):
        ET.SubElement(mode, "Item", name=f"m{k}", value=str(k))
    listed = ET.SubElement(root, "ModelVariables")
    ET.SubElement(listed, "Float64", name="time", valueReference="0", causality="independent",
                  variability="continuous")  # fmt: skip
    for v in variables:
        attributes = dict(v["attributes"])
        start = attributes.pop("start", None) if v["tag"] in ("String", "Binary") else None
        element = ET.SubElement(listed, v["tag"], attributes)
        if start is not None:  # FMI 3.0 writes these starts as elements
            ET.SubElement(element, "Start", value=start)
    structure = ET.SubElement(root, "ModelStructure")
    references = {v["attributes"]["name"]: v["attributes"].get("valueReference") for v in variables}
    for name, on in dependencies.items():
        ET.SubElement(structure, "Output", valueReference=references[name],
                      dependencies=" ".join(references[d] for d in on))  # fmt: skip
    for name in dependencies:
        ET.SubElement(structure, "InitialUnknown", valueReference=references[name])
    return root


@st.composite
def fmi3_documents(draw) -> tuple[str, bytes]:
    """(the planned fault or "none", the modelDescription.xml)."""
    count = draw(st.integers(1, 5))
    variables = [draw(variable(f"v{k}", k + 1)) for k in range(count)]
    inputs = [v["attributes"]["name"] for v in variables if v["attributes"]["causality"] == "input"]
    outputs = [v["attributes"]["name"] for v in variables if v["attributes"]["causality"] == "output"]
    dependencies = {name: draw(st.lists(st.sampled_from(inputs), unique=True)) if inputs else []
                    for name in outputs}  # fmt: skip
    fault = draw(st.sampled_from(("none",) * 5 + FAULTS))
    first = variables[0]["attributes"]
    version = "3.0"
    if fault == "value reference twice":
        variables.append(draw(variable("extra", 1)))
        if variables[-1]["attributes"]["causality"] == "output":
            variables[-1]["attributes"].update(causality="local")
            variables[-1]["attributes"].pop("initial")
    elif fault == "name twice":
        variables.append(draw(variable(first["name"], count + 1)))
    elif fault == "causality":
        first["causality"] = draw(st.sampled_from(["bogus", "Input", ""]))
    elif fault == "start outside its type":
        if "start" not in first:
            first.update(causality="parameter", variability="fixed")
            first.pop("initial", None)
            dependencies.pop(first["name"], None)
        if variables[0]["tag"] == "String":  # any text is a String
            variables[0]["tag"] = "Float64"
            first.pop("declaredType", None)
        first["start"] = bad_start(variables[0]["tag"])
    elif fault == "undefined unit":
        variables[0] = {"tag": "Float64", "attributes": {**first, "unit": "furlong"}}
        variables[0]["attributes"].pop("declaredType", None)
        if "start" in first:
            variables[0]["attributes"]["start"] = "1.0"
    elif fault == "undefined type":
        variables[0] = {"tag": "Enumeration", "attributes": {**first, "declaredType": "Nope"}}
    elif fault == "no value reference":
        del first["valueReference"]
        for name in list(dependencies):  # the structure cannot name it
            dependencies[name] = [d for d in dependencies[name] if d != first["name"]]
        dependencies.pop(first["name"], None)
    elif fault == "input without start":
        kind = "continuous" if variables[0]["tag"] in FLOATS else "discrete"
        first.update(causality="input", variability=kind)
        first.pop("start", None)
        first.pop("initial", None)
        dependencies.pop(first["name"], None)
    elif fault == "clock":
        variables.append({"tag": "Clock", "attributes": {"name": "tick", "valueReference": str(count + 1),
                                                         "causality": "input", "variability": "discrete"}})
    elif fault == "version":
        version = draw(st.sampled_from(["3.1", "4.0", "2.5"]))
    elif fault == "unknown element":
        variables.append({"tag": draw(st.sampled_from(["Float128", "Real", "Integer"])),
                          "attributes": {"name": "odd", "valueReference": str(count + 1),
                                         "causality": "local", "variability": "continuous"}})  # fmt: skip
    root = description(variables, dependencies, version)
    if fault == "unknown structure reference":
        ET.SubElement(root.find("ModelStructure"), "Output", valueReference="999")
    elif fault == "no instantiation token":
        del root.attrib["instantiationToken"]
    elif fault == "no model identifier":
        del root.find("CoSimulation").attrib["modelIdentifier"]
    return fault, ET.tostring(root, encoding="utf-8", xml_declaration=True)


@pytest.fixture(scope="module")
def hollow3(tmp_path_factory) -> Path:
    """A hollow FMI 3.0 FMU of model identifier IDENTIFIER (its binary empty), to take each document."""
    folder = tmp_path_factory.mktemp("fmi3")
    source = faults.hollow(c_fmus3.build_terminator3(), folder / "source.fmu")
    path = folder / f"{IDENTIFIER}.fmu"
    with zipfile.ZipFile(source) as zf, zipfile.ZipFile(path, "w") as out:
        for info in zf.infolist():
            name = info.filename.replace("Terminator3", IDENTIFIER)
            out.writestr(name, zf.read(info))
    return path


@contextmanager
def with_description(fmu: Path, xml: bytes):
    """A copy of `fmu` holding `xml` as its modelDescription.xml, in a folder of its own."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / fmu.name
        shutil.copyfile(fmu, path)
        with zipfile.ZipFile(fmu) as zf, zipfile.ZipFile(path, "w") as out:
            for info in zf.infolist():
                out.writestr(info.filename, xml if info.filename == "modelDescription.xml" else zf.read(info))
        yield path


def read_and_check(fmu: Path, xml: bytes) -> None:
    with with_description(fmu, xml) as path:
        read_fmu(path)
        check_system(System("fuzzed", {"f": path}, []))


@FUZZ
@given(document=fmi3_documents())
def test_fmi3_descriptions_from_the_grammar_pass_or_are_refused_in_one_line(hollow3, document):
    fault, xml = document
    outcome(lambda: read_and_check(hollow3, xml), fault)


@FUZZ
@given(content=st.one_of(st.text(), st.binary()))
@example(content='<?xml version="1.0"?><fmiModelDescription fmiVersion="3.0"/>')
def test_arbitrary_fmi3_descriptions_raise_only_user_errors(hollow3, content):
    outcome(lambda: read_and_check(hollow3, as_bytes(content)), "garbage")

