"""The interface tables of the FMUs, one module each, and the table machinery (table.py, checks.py).

A table gives each variable's name, type, causality, variability, unit, description, start value,
checks, dependencies and what it is in quadcosim/components/; the FMUs declare their variables from it, their
native twins are generated from it, docs/fmu-variables.md is written from it, and each module's
`configure` turns values by variable name into the quadcosim/components/ objects. Shipped inside the FMUs
(quadcosim/fmus/build.py), so its imports are relative.
"""
