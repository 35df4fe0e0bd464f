"""documentation/index.html of an FMU, written from its own modelDescription.xml."""

from __future__ import annotations

from html import escape

from fmpy.model_description import ModelDescription

CAPABILITIES = (
    "canHandleVariableCommunicationStepSize",
    "canGetAndSetFMUstate",
    "canSerializeFMUstate",
    "canInterpolateInputs",
    "maxOutputDerivativeOrder",
)

ERRORS = (
    "A bad value (a non-finite Real, an Integer or String out of its range) is refused without an "
    "error status: the previous value is kept, an error naming the variable and the value is logged, "
    "and every doStep returns fmi2Discard until the variable gets a good value. So does a step size "
    "&lt;= 0 or a communication point that does not match the FMU's time. Any other failure inside "
    "a step is logged and returns fmi2Discard. Messages reach the host only when it instantiates "
    "the FMU with loggingOn. An unknown value reference is fatal (pythonfmu frees the instance)."
)


def _cell(value) -> str:
    return f"<td>{escape('' if value is None else str(value))}</td>"


def index_html(md: ModelDescription) -> str:
    """The page: what the model is, its capabilities, and every variable with its unit."""
    cs = md.coSimulation
    capabilities = "".join(f"<li>{name}: {str(getattr(cs, name)).lower()}</li>" for name in CAPABILITIES)
    rows = "".join(
        "<tr>"
        + "".join(
            _cell(value)
            for value in (
                v.name,
                v.causality,
                v.variability,
                v.type,
                v.start,
                v.unit or "-",
                v.description,
            )
        )
        + "</tr>"
        for v in md.modelVariables
    )
    header = "".join(
        f"<th>{h}</th>" for h in ("name", "causality", "variability", "type", "start", "unit", "description")
    )
    return f"""<!DOCTYPE html>
<html lang="en">
<head><meta charset="utf-8"><title>{escape(md.modelName)}</title></head>
<body>
<h1>{escape(md.modelName)} (FMI {md.fmiVersion} co-simulation)</h1>
<p>{escape(md.description or "")}</p>
<p>Version {escape(md.version or "")}, {escape(md.generationTool or "")}, GUID {escape(md.guid)},
license {escape(md.license or "")}. Needs a Python 3 interpreter with pythonfmu's runtime
(the FMU carries its own Python sources).</p>
<h2>Capabilities</h2>
<ul>{capabilities}</ul>
<h2>Errors</h2>
<p>{ERRORS.replace("fmi2", f"fmi{md.fmiVersion[0]}")}</p>
<h2>Variables</h2>
<table border="1">
<tr>{header}</tr>
{rows}
</table>
</body>
</html>
"""
