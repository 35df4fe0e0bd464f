"""Sweep parameters: what `--param` says, and the list of runs it makes.

    --param controller.Kp1=0.2:0.6:9       a grid: 9 evenly spaced values from 0.2 to 0.6
    --param body.phi0=0,0.1,0.2            a list (any value the variable takes; one value is fine)
    --param body.phi0=uniform:-0.2:0.2     random, uniform on [-0.2, 0.2)
    --param body.m=normal:0.5:0.01         random, normal with mean 0.5 and standard deviation 0.01

Grids and lists make a full factorial design: every combination, the first parameter varying
slowest. Random parameters take `samples` draws from numpy's default generator seeded by `seed`,
each parameter in the order given; with grids too, every grid point runs with the same draws
(common random numbers), the draws varying fastest. Values are in SI units, like `--set`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from quadcosim.orchestrator.errors import UserError, finite_number, named

RANDOM = ("uniform", "normal")


@dataclass(frozen=True)
class Parameter:
    """One swept variable `instance.variable`: its values (grid, list) or its distribution."""

    name: str
    kind: str  # "grid", "list", "uniform" or "normal"
    values: tuple = ()  # grid and list
    a: float = 0.0  # uniform: low; normal: mean
    b: float = 0.0  # uniform: high; normal: standard deviation

    @property
    def random(self) -> bool:
        return self.kind in RANDOM

    def draw(self, rng: np.random.Generator, n: int) -> list[float]:
        """n random values.

        Parameters:
            rng: the random generator.
            n: how many.

        Returns:
            The values.
        """
        draws = rng.uniform(self.a, self.b, n) if self.kind == "uniform" else rng.normal(self.a, self.b, n)
        return [float(x) for x in draws]


def parse_param(text: str) -> Parameter:
    """A Parameter from `INSTANCE.VAR=SPEC`.

    Parameters:
        text: `INSTANCE.VAR=SPEC`.

    Returns:
        The Parameter.

    Raises:
        UserError: naming the option and what is wrong.
    """
    name, eq, spec = text.partition("=")
    name, spec = name.strip(), spec.strip()
    where = named("param", text)
    if not eq or not name or not spec:
        raise UserError(f"{where}: expected INSTANCE.VAR=SPEC (e.g. controller.Kp1=0.2:0.6:9)", "param", text)
    parts = [p.strip() for p in spec.split(":")]
    if parts[0] in RANDOM:
        if len(parts) != 3:
            form = "LOW:HIGH" if parts[0] == "uniform" else "MEAN:STD"
            raise UserError(f"{where}: expected {parts[0]}:{form}", "param", text)
        a, b = (finite_number(p, f"{where}: {w}") for p, w in zip(parts[1:], ("first value", "second value")))
        if parts[0] == "uniform" and not a < b:
            raise UserError(f"{where}: uniform needs LOW < HIGH", "param", text)
        if parts[0] == "normal" and not b > 0:
            raise UserError(f"{where}: normal needs a standard deviation > 0", "param", text)
        return Parameter(name, parts[0], a=a, b=b)
    if len(parts) == 3:
        start, stop = finite_number(parts[0], f"{where}: START"), finite_number(parts[1], f"{where}: STOP")
        if not parts[2].isdigit() or int(parts[2]) < 1:
            raise UserError(f"{where}: COUNT {parts[2]!r} must be a whole number >= 1", "param", text)
        # 12 digits: 0.45, not linspace's 0.44999999999999996
        grid = [float(f"{x:.12g}") for x in np.linspace(start, stop, int(parts[2]))]
        if all(x.is_integer() for x in grid):  # whole numbers also suit Integer variables
            grid = [int(x) for x in grid]
        return Parameter(name, "grid", tuple(grid))
    if len(parts) != 1:
        raise UserError(
            f"{where}: expected START:STOP:COUNT, a list A,B,C, uniform:LOW:HIGH or normal:MEAN:STD"
        )
    values = tuple(v.strip() for v in spec.split(","))
    if not all(values):
        raise UserError(f"{where}: empty value in the list", "param", text)
    return Parameter(name, "list", values)


def plan(parameters: list[Parameter], samples: int | None = None, seed: int = 0) -> list[dict[str, object]]:
    """The runs, in order.

    Parameters:
        parameters: the swept parameters.
        samples: the number of draws of the random parameters (None: there are none).
        seed: the seed of numpy's default generator.

    Returns:
        The runs, each a dict `instance.variable -> value` (lists still as text).
    """
    names = [p.name for p in parameters]
    for name in names:
        if names.count(name) > 1:
            raise UserError(f"{named('param', name)}: given twice", "param", name)
    fixed = [p for p in parameters if not p.random]
    random = [p for p in parameters if p.random]
    if random and samples is None:
        given = f"{random[0].name}={random[0].kind}:..."
        raise UserError(f"{named('param', given)}: random parameters need samples=N", "samples")
    if samples is not None and not random:
        raise UserError(
            f"{named('samples', samples)} needs a random parameter (uniform:LOW:HIGH or normal:MEAN:STD)",
            "samples",
            samples,
        )
    if samples is not None and samples < 1:
        raise UserError(f"{named('samples', samples)}: must be >= 1", "samples", samples)
    rng = np.random.default_rng(seed)
    draws = {p.name: p.draw(rng, samples) for p in random}
    combos = itertools.product(*(p.values for p in fixed))
    points = [dict(zip((p.name for p in fixed), combo)) for combo in combos]
    n = samples if random else 1
    return [{**point, **{name: draws[name][j] for name in draws}} for point in points for j in range(n)]
