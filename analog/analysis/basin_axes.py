"""The axes of a basin map: ``VAR=LO:HI:N`` read (the grid grammar of ``grid_spec``, shared with
``analog sweep --grid``) and validated (light: the command line builds its help from here
without loading the integrators)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from analog.analysis.grid_spec import GridSpecError, parse_grid_spec
from analog.model.params import ParameterError

if TYPE_CHECKING:
    import numpy as np

#: cells per axis at most: 1000 x 1000 is a million compiled runs (about 10 min on 2 cores)
MAX_CELLS_PER_AXIS = 1000


@dataclass(frozen=True)
class Axis:
    """One grid axis: a state (or start variable) ``name``, from ``lo`` to ``hi`` (kPa for
    pressures, mm for positions) in ``n`` evenly spaced values; validated on construction."""

    name: str
    lo: float
    hi: float
    n: int
    flag: str = "x"

    def __post_init__(self) -> None:
        f = f"--{self.flag}"
        for label, v in (("LO", self.lo), ("HI", self.hi)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"{f}: {label} must be a finite number, got {v!r}")
        if not self.hi > self.lo:
            raise ParameterError(f"{f}: LO must be below HI, got {self.lo:g}:{self.hi:g}")
        if isinstance(self.n, bool) or not isinstance(self.n, int) or not 2 <= self.n <= MAX_CELLS_PER_AXIS:
            raise ParameterError(f"{f}: N must be a whole number in 2..{MAX_CELLS_PER_AXIS}, got {self.n!r}")

    @property
    def values(self) -> np.ndarray:
        """The n values, lo to hi."""
        import numpy as np  # here, not at the top: the parser reads MAX_CELLS_PER_AXIS without numpy

        return np.linspace(self.lo, self.hi, self.n)

    def as_dict(self) -> dict:
        """JSON-safe: name, lo, hi, n and the values."""
        return {"name": self.name, "lo": self.lo, "hi": self.hi, "n": self.n, "values": self.values.tolist()}


def parse_axis(text: str, flag: str) -> Axis:
    """``VAR=LO:HI:N`` (or ``VAR=LO:HI:N:lin``, the grid grammar of ``grid_spec``) of ``--flag``
    as an Axis; ParameterError naming the flag otherwise (a list of values or a ``log`` range is
    no basin axis: its cells are evenly spaced)."""
    form = ParameterError(f"--{flag}: expected VAR=LO:HI:N (e.g. dp0=0:90:200), got {text!r}")
    try:
        spec = parse_grid_spec(text)
    except GridSpecError as exc:
        parts = exc.spec.split(":")
        if exc.kind in ("form", "range") or any(not p.strip() for p in parts):
            raise form from None
        if exc.kind == "number":
            raise ParameterError(
                f"--{flag}: LO and HI must be numbers, got {parts[0].lstrip()!r} and {parts[1]!r}"
            ) from None
        raise ParameterError(f"--{flag}: N must be a whole number, got {exc.text!r}") from None
    if not spec.name or not spec.is_range or spec.spacing != "lin":
        raise form
    return Axis(spec.name, spec.start, spec.stop, spec.n, flag)
