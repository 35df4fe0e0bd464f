"""What a block that replaces one of ours must have to run each built-in scenario: its contract.

A replacement FMU (`--replace INSTANCE=FILE.fmu`) must declare every variable the run touches
strictly: the ports of the default system's connections, the start values of the system file,
the variables the scenario's [parameters], [[events]] and checks name. The values a preset
computes (the trim's rotor speeds, motor models and feed-forward) are optional: an instance that
does not declare them runs without them, and the run says which it skipped.

`python -m quadcosim.quadrotor.contract` rewrites the contract's table in docs/fmu-variables.md
(between its markers); tests/quadrotor/test_contract.py fails while the page differs.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

from ..orchestrator.runs.scenario import Scenario, load_scenario
from ..orchestrator.systems.system import Endpoint, System
from . import QUADROTOR
from .system import SYSTEM_FILE

PAGE = Path(__file__).resolve().parents[2] / "docs" / "fmu-variables.md"
START = "<!-- contract: table written by `python -m quadcosim.quadrotor.contract`; do not edit -->"
END = "<!-- end of the contract table -->"
INSTANCES = ("controller", "propulsion", "body")


def wiring(system: System) -> dict[str, set[str]]:
    """Instance -> the variables of its connections and of the system file's start values."""
    needs: dict[str, set[str]] = {name: set() for name in system.instances}
    for c in system.connections:
        needs[c.source.instance].add(c.source.variable)
        needs[c.target.instance].add(c.target.variable)
    for instance, values in system.parameters.items():
        needs[instance] |= set(values)
    return needs


def contract(scenario: Scenario) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(instance -> variables the scenario itself names, instance -> those its presets set)."""
    named: dict[str, set[str]] = {name: set() for name in INSTANCES}
    for name in [*scenario.parameters, *(n for _, sets in scenario.events for n in sets)]:
        end = Endpoint.parse(name)
        named[end.instance].add(end.variable)
    for check in scenario.checks:
        end = Endpoint.parse(check.variable)
        named[end.instance].add(end.variable)
    optional: dict[str, set[str]] = {name: set() for name in INSTANCES}
    for preset, choice in scenario.presets:
        for name in preset.expand(choice, {}, str(scenario.path)):
            end = Endpoint.parse(name)
            optional[end.instance].add(end.variable)
    return named, optional


def compact(names: set[str]) -> str:
    """Names, numbered runs shortened: V1, V2, V3, V4 -> `V1`..`V4`; sorted; "-" when none."""
    groups: dict[str, list[int]] = {}
    plain = []
    for name in names:
        match = re.fullmatch(r"(.*?)(\d+)", name)
        if match:
            groups.setdefault(match.group(1), []).append(int(match.group(2)))
        else:
            plain.append(name)
    parts = [f"`{name}`" for name in plain]
    for prefix, numbers in groups.items():
        numbers.sort()
        run = [numbers[0]]
        for n in [*numbers[1:], None]:
            if n is not None and n == run[-1] + 1:
                run.append(n)
                continue
            if len(run) > 2:
                parts.append(f"`{prefix}{run[0]}`..`{prefix}{run[-1]}`")
            else:
                parts += [f"`{prefix}{k}`" for k in run]
            if n is not None:
                run = [n]
    return ", ".join(sorted(parts, key=lambda part: part.strip("`").lower())) or "-"


def table() -> str:
    """The contract as markdown: the wiring every scenario needs, then what each one adds."""
    system = QUADROTOR.default_system()
    ports = wiring(system)
    lines = [
        "Every scenario needs the ports of the default system (`quadcosim/quadrotor/system.toml`), strictly:",
        "",
        *(f"- `{name}`: {compact(ports[name])}" for name in INSTANCES),
        "",
        "| scenario | " + " | ".join(f"`{n}` must also have" for n in INSTANCES) + " | optional (trim) |",
        "|---|" + "---|" * (len(INSTANCES) + 1),
    ]
    for name in QUADROTOR.scenarios():
        named, optional = contract(load_scenario(name, QUADROTOR))
        extra = [compact(named[i] - ports[i]) for i in INSTANCES]
        trimmed = "; ".join(f"{i}: {compact(optional[i])}" for i in INSTANCES if optional[i]) or "-"
        lines.append(f"| `{name}` | " + " | ".join(extra) + f" | {trimmed} |")
    return "\n".join(lines)


def page(text: str) -> str:
    """The page with the contract table between its markers rewritten."""
    head, rest = text.split(START, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{START}\n{table()}\n{END}{tail}"


def main() -> int:
    """Rewrite the table in docs/fmu-variables.md."""
    PAGE.write_text(page(PAGE.read_text()))
    print(f"wrote the contract of {len(QUADROTOR.scenarios())} scenarios ({SYSTEM_FILE.name}) into {PAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
