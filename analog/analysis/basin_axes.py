"""The axes of a basin map: ``VAR=LO:HI:N`` read and validated (light: the command line
builds its help from here without loading the integrators)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from analog.model.params import ParameterError

#: cells per axis at most: 1000 x 1000 is a million compiled runs (about 10 min on 2 cores)
MAX_CELLS_PER_AXIS = 1000
_AXIS = re.compile(r"^\s*(?P<name>[^=]+?)\s*=\s*(?P<lo>[^:]+):(?P<hi>[^:]+):(?P<n>[^:]+)\s*$")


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
        return np.linspace(self.lo, self.hi, self.n)

    def as_dict(self) -> dict:
        """JSON-safe: name, lo, hi, n and the values."""
        return {"name": self.name, "lo": self.lo, "hi": self.hi, "n": self.n, "values": self.values.tolist()}


def parse_axis(text: str, flag: str) -> Axis:
    """``VAR=LO:HI:N`` of ``--flag`` as an Axis; ParameterError naming the flag otherwise."""
    m = _AXIS.match(text)
    if not m:
        raise ParameterError(f"--{flag}: expected VAR=LO:HI:N (e.g. dp0=0:90:200), got {text!r}")
    try:
        lo, hi = float(m["lo"]), float(m["hi"])
    except ValueError:
        raise ParameterError(f"--{flag}: LO and HI must be numbers, got {m['lo']!r} and {m['hi']!r}") from None
    try:
        n = float(m["n"])
    except ValueError:
        raise ParameterError(f"--{flag}: N must be a whole number, got {m['n']!r}") from None
    if not math.isfinite(n) or n != int(n):
        raise ParameterError(f"--{flag}: N must be a whole number, got {m['n']!r}")
    return Axis(m["name"], lo, hi, int(n), flag)
