"""The FMI 3.0 modelDescription of a block, from the complete FMI 2.0 one of its slave.

The FMI 2.0 description (quadcosim/fmus/runtime/description.py) already holds everything: units, starts,
min and max, dependencies, capabilities, the GUID. FMI 3.0 says the same with other names: a
variable is an element of its type (Real -> Float64, Integer -> Int32, Boolean, String with a
Start element) with the attributes on it; ModelStructure names value references instead of
indices (Output, InitialUnknown); the capabilities are spelt canGetAndSetFMUState and
canSerializeFMUState; the GUID is the instantiationToken. FMI 3.0 also wants exactly one
independent variable: `time`, after the slave's variables.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

#: FMI 2.0's type elements and the FMI 3.0 type each of ours is.
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
#: The CoSimulation attributes of FMI 3.0, from FMI 2.0's of the same meaning (None: written as is).
CAPABILITIES = {
    "modelIdentifier": "modelIdentifier",
    "needsExecutionTool": "needsExecutionTool",
    "canBeInstantiatedOnlyOncePerProcess": "canBeInstantiatedOnlyOncePerProcess",
    "canGetAndSetFMUState": "canGetAndSetFMUstate",
    "canSerializeFMUState": "canSerializeFMUstate",
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
}
#: What the FMI 3.0 blocks do not do. Neither do they declare output derivatives (maxOutputDerivativeOrder
#: stays 0): pythonfmu3 0.3.4's fmi3GetOutputDerivatives is a stub that answers fmi3Error.
NOT_PROVIDED = ("providesIntermediateUpdate", "hasEventMode", "canReturnEarlyAfterIntermediateUpdate")
#: Root attributes that mean the same in both versions.
ROOT = ("modelName", "description", "author", "version", "copyright", "license", "generationDateAndTime",
        "variableNamingConvention")  # fmt: skip


def fmi3_description(fmi2: Element, time_reference: int, generation_tool: str) -> Element:
    """The FMI 3.0 fmiModelDescription of `fmi2`'s FMU, its independent variable `time` with value
    reference `time_reference` (one no variable of the slave has)."""
    root = Element("fmiModelDescription", {"fmiVersion": "3.0"})
    for name in ROOT:
        if fmi2.get(name) is not None:
            root.set(name, fmi2.get(name))
    root.set("instantiationToken", fmi2.get("guid"))
    root.set("generationTool", generation_tool)
    cosimulation = fmi2.find("CoSimulation")
    SubElement(
        root,
        "CoSimulation",
        {
            **{new: cosimulation.get(old) for new, old in CAPABILITIES.items() if cosimulation.get(old)},
            **dict.fromkeys(NOT_PROVIDED, "false"),
        },
    )
    for part in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        if fmi2.find(part) is not None:
            root.append(fmi2.find(part))
    for category in root.iterfind("LogCategories/Category"):  # pythonfmu's: "... with fmi2Error status."
        category.set("description", category.get("description", "").replace("fmi2", "fmi3"))
    variables = SubElement(root, "ModelVariables")
    references = []  # value reference of each FMI 2.0 variable, by its index - 1
    for scalar in fmi2.find("ModelVariables"):
        typed = scalar[0]
        element = SubElement(variables, TYPES[typed.tag], dict(scalar.attrib))
        start = typed.attrib.pop("start", None)
        element.attrib.update(typed.attrib)
        if start is not None and typed.tag == "String":
            SubElement(element, "Start", value=start)
        elif start is not None:
            element.set("start", start)
        references.append(element.get("valueReference"))
    time = {"name": "time", "valueReference": str(time_reference), "causality": "independent",
            "variability": "continuous", "description": "simulation time"}  # fmt: skip
    if fmi2.find("UnitDefinitions/Unit[@name='s']") is not None:
        time["unit"] = "s"
    SubElement(variables, "Float64", time)
    structure = SubElement(root, "ModelStructure")
    for part, unknown in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        for listed in fmi2.findall(f"ModelStructure/{part}/Unknown"):
            attributes = {"valueReference": references[int(listed.get("index")) - 1]}
            if listed.get("dependencies") is not None:
                indices = listed.get("dependencies").split()
                attributes["dependencies"] = " ".join(references[int(k) - 1] for k in indices)
            SubElement(structure, unknown, attributes)
    return root
