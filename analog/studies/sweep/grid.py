"""The grid of a sweep: axis name -> values, checked against the case, its points in order, and
an axis read from the command line (``parse_axis``)."""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Iterable, Mapping, Sequence

from analog.analysis.grid_spec import GridSpecError, parse_grid_spec
from analog.model.params import ParameterError, check_number
from analog.model.vocabulary import ALIASES
from analog.studies.sweep.cases import SweepCase

#: Axis names: lower-case identifiers only (they become CSV headers and parameter names, and
#: must never carry text into a netlist).
AXIS_NAME = re.compile(r"^[a-z][a-z0-9_]{0,39}$")
#: Largest grid accepted (points); a typo such as 1e6 values per axis is refused, not started.
MAX_POINTS = 1_000_000


def check_grid(case: SweepCase, grid: Mapping[str, Sequence[float]]) -> dict[str, tuple[float, ...]]:
    """The grid with names resolved (aliases) and every value checked: names must match
    AXIS_NAME and be axes of the case, values finite numbers, at least one per axis, at most
    MAX_POINTS points in all. Raises ParameterError naming the axis and the value."""
    if not grid:
        raise ParameterError("grid: give at least one axis, e.g. damping=10,20,40")
    out: dict[str, tuple[float, ...]] = {}
    known = set(case.axes())
    for raw, values in grid.items():
        if not isinstance(raw, str) or not AXIS_NAME.match(raw):
            raise ParameterError(
                f"grid: axis name {raw!r} is not a lower-case identifier (pattern {AXIS_NAME.pattern})"
            )
        name = ALIASES.get(raw, raw)
        if name not in known:
            aliases = {a for a, target in ALIASES.items() if target in known}
            raise ParameterError(f"grid: unknown axis {raw!r}; known: {sorted(known | aliases)}")
        if name in out:
            raise ParameterError(f"grid: axis {name!r} given twice")
        if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
            raise ParameterError(f"grid: axis {name!r} needs a list of numbers, got {values!r}")
        checked = tuple(check_number(f"grid {name}", v) for v in values)
        if not checked:
            raise ParameterError(f"grid: axis {name!r} has no values")
        out[name] = checked
    n = math.prod(len(v) for v in out.values())
    if n > MAX_POINTS:
        raise ParameterError(
            f"grid: {n} points is more than the {MAX_POINTS} allowed; split it into "
            "sweeps of fewer points (one per value of an axis, each with its own --out)"
        )
    return out


def grid_points(grid: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """The grid's points in row-major order (the last axis varies fastest)."""
    names = list(grid)
    return [dict(zip(names, combo)) for combo in itertools.product(*(grid[n] for n in names))]


def parse_axis(text: str) -> tuple[str, tuple[float, ...]]:
    """``NAME=v1,v2,...`` or ``NAME=START:STOP:N`` (linear) or ``NAME=START:STOP:N:log`` (the grid
    grammar of ``analysis.grid_spec``, shared with the basin map's axes): the name and its finite
    values."""
    try:
        spec = parse_grid_spec(text)
    except GridSpecError as exc:
        if exc.kind == "form":
            raise ParameterError(f"grid: expected NAME=v1,v2,... or NAME=START:STOP:N[:log], got {text!r}") from None
        if exc.kind == "range":
            raise ParameterError(f"grid {exc.name}: expected START:STOP:N[:lin|log], got {exc.spec!r}") from None
        if exc.kind == "number":
            raise ParameterError(f"grid {exc.name}: expected a number, got {exc.text!r}") from None
        raise ParameterError(f"grid {exc.name}: N must be a whole number 1..{MAX_POINTS}, got {exc.text!r}") from None
    name = spec.name
    if not spec.is_range:
        return name, tuple(check_number(f"grid {name}", v) for v in spec.values)
    lo, hi = (check_number(f"grid {name}", v) for v in (spec.start, spec.stop))
    if not 1 <= spec.n <= MAX_POINTS:
        raise ParameterError(f"grid {name}: N must be a whole number 1..{MAX_POINTS}, got {spec.n_text!r}")
    if spec.spacing == "log" and not (lo > 0 and hi > 0):
        raise ParameterError(f"grid {name}: a log axis needs START and STOP > 0, got {lo}, {hi}")
    return name, spec.points()
