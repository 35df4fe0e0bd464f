"""Variables declared from an interface table, and the complete modelDescription of a slave.

pythonfmu 0.7.0 writes neither units, nor min/max, nor dependencies: `Declarations.to_xml` adds the
UnitDefinitions, each variable's unit, min and max, the exact Real start values, the ModelStructure
(Outputs with their direct dependencies, InitialUnknowns with theirs and every parameter), the
capabilities and a GUID that is a hash of the FMU's sources. It lists the table's variables only,
not the partners of derivatives.py; it declares input interpolation and output derivatives from
the table's derivative orders when the FMU's library implements them (DERIVATIVES, written by
quadcosim/fmus/build.py into the package the FMU carries).
"""

from __future__ import annotations

import uuid
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Integer, Real, String
from pythonfmu import __version__ as PYTHONFMU_VERSION
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Variability

from ..interface.table import Table, Variable
from ..interface.units import UNITS

try:  # written by quadcosim/fmus/build.py into the package an FMU carries (it stands in for quadcosim)
    from ... import DERIVATIVES, SOURCE_HASH, VERSION
except ImportError:  # imported from the source tree, not from a built FMU
    SOURCE_HASH, VERSION, DERIVATIVES = "unbuilt", "0+unbuilt", False

#: Capabilities every quadcosim slave implements (see the tests in tests/fmus/test_state.py).
CAPABILITIES = {
    "canHandleVariableCommunicationStepSize": True,
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
}

GUID_NAMESPACE = uuid.UUID("5b0f3c1e-8a52-4f0e-9a57-6b1c2d7e9f10")

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String}


def fmu_guid(model_name: str, source_hash: str) -> str:
    """GUID of one FMU version: a hash of its model name and of its sources' hash."""
    return f"{{{uuid.uuid5(GUID_NAMESPACE, f'{model_name}/{source_hash}')}}}"


class Declarations:
    """Declares a slave's variables and writes its modelDescription.

    `specs` maps each variable's name to its row of the interface table (causality, check, ...).
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.specs: dict[str, Variable] = {}

    def declare(self, table: Table) -> None:
        """Declare every variable of `table` in its order, each with its start value (outputs: a
        placeholder until evaluated)."""
        for variable in table.variables:
            self._declare(variable)

    def _declare(self, spec: Variable) -> None:
        name = spec.name
        initial = Fmi2Initial.exact if spec.causality == "parameter" else None
        if spec.causality == "output":
            getter, setter = (lambda: self._output(name)), (lambda value: self._refuse_output(name))
        else:
            getter, setter = (lambda: getattr(self, name)), (lambda value: self._set(name, value))
        self.specs[name] = spec
        setattr(self, name, spec.start)
        variable = _TYPES[spec.type](
            name,
            causality=Fmi2Causality[spec.causality],
            description=spec.description,
            variability=Fmi2Variability[spec.variability],
            initial=initial,
            getter=getter,
            setter=setter,
        )
        self.register_variable(variable, nested=False)

    def to_xml(self, model_options: dict | None = None) -> Element:
        self.guid = fmu_guid(self.modelName, SOURCE_HASH)
        inputs, outputs = (self._derivative_order(c) if DERIVATIVES else 0 for c in ("input", "output"))
        root = super().to_xml({**CAPABILITIES, "canInterpolateInputs": inputs > 0, **(model_options or {})})
        root.set("generationTool", f"quadcosim {VERSION} (PythonFMU {PYTHONFMU_VERSION})")
        if outputs:
            root.find("CoSimulation").set("maxOutputDerivativeOrder", str(outputs))
        self._complete_variables(root)
        children = list(root)
        position = children.index(root.find("CoSimulation")) + 1
        root.insert(position, self._unit_definitions())
        root.remove(root.find("ModelStructure"))
        root.append(self._model_structure())
        return root

    def _derivative_order(self, causality: str) -> int:
        """The highest derivative order of the table's variables of `causality`."""
        return max((s.derivative_order for s in self.specs.values() if s.causality == causality), default=0)

    def _complete_variables(self, root: Element) -> None:
        variables = root.find("ModelVariables")
        for element in list(variables):
            spec = self.specs.get(element.get("name"))
            if spec is None:  # a partner (derivatives.py), after the table's variables
                variables.remove(element)
                continue
            typed = element[0]
            if typed.tag == "Real" and "start" in typed.attrib:
                typed.set("start", repr(float(getattr(self, element.get("name")))))  # exact
            for key, value in (("unit", spec.unit), ("min", spec.minimum), ("max", spec.maximum)):
                if value is not None:
                    typed.set(key, str(value))

    def _unit_definitions(self) -> Element:
        definitions = Element("UnitDefinitions")
        used = sorted({spec.unit for spec in self.specs.values() if spec.unit is not None})
        for name in used:
            unit = SubElement(definitions, "Unit", name=name)
            SubElement(unit, "BaseUnit", {key: repr(value) for key, value in UNITS[name].items()})
        return definitions

    def _model_structure(self) -> Element:
        """Outputs with their direct dependencies; InitialUnknowns with theirs and, conservatively,
        every parameter."""
        index = {name: position + 1 for position, name in enumerate(self.specs)}
        outputs = [name for name, spec in self.specs.items() if spec.causality == "output"]
        parameters = [name for name, spec in self.specs.items() if spec.causality == "parameter"]

        def dependencies(names) -> str:
            return " ".join(str(i) for i in sorted({index[name] for name in names}))

        structure = Element("ModelStructure")
        listed = SubElement(structure, "Outputs")
        for name in outputs:
            SubElement(
                listed, "Unknown", index=str(index[name]), dependencies=dependencies(self.specs[name].depends)
            )
        initial = SubElement(structure, "InitialUnknowns")
        for name in outputs:
            known = (*self.specs[name].init_depends, *parameters)
            SubElement(initial, "Unknown", index=str(index[name]), dependencies=dependencies(known))
        return structure
