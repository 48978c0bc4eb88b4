"""The one grammar of a grid axis on the command line, read by ``analog sweep --grid`` and the
basin map's ``--x``/``--y`` (light: no numpy).

``NAME=v1,v2,...`` lists the values; ``NAME=START:STOP:N[:lin|log]`` spaces N values from START
to STOP, evenly or geometrically. N is a whole number, written as digits or as a number with no
fraction (``200``, ``2e2``, ``200.0``). The parser reads the text only; what a command accepts
of it (a basin axis is a linear range of at least two cells, a sweep's values are finite) its
caller checks, each with its own words. A refusal here is a ``GridSpecError`` that says which
part of the text is wrong (``kind``), so that each caller words it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from analog.model.params import ParameterError

SPACINGS = ("lin", "log")


class GridSpecError(ParameterError):
    """A grid spec that cannot be read: ``kind`` is ``form`` (not ``NAME=...``), ``range`` (not
    START:STOP:N[:lin|log]), ``number`` (``text`` is no number) or ``whole`` (N, ``text``, is no
    whole number); ``name`` and ``spec`` are the two sides of the ``=`` as far as they were read."""

    def __init__(self, kind: str, name: str, spec: str, text: str = ""):
        super().__init__(f"grid spec: {kind} ({name!r}={spec!r}, {text!r})")
        self.kind, self.name, self.spec, self.text = kind, name, spec, text


@dataclass(frozen=True)
class GridSpec:
    """One axis as written: ``name`` (stripped) and either the listed ``values`` or a range
    ``start``..``stop`` of ``n`` values, ``spacing`` ``lin`` or ``log`` (``n_text``: N as
    written, for a caller's refusal). The numbers are as parsed: finite or not, the caller says."""

    name: str
    values: tuple[float, ...] = ()
    start: float = math.nan
    stop: float = math.nan
    n: int = 0
    n_text: str = ""
    spacing: str = "lin"
    is_range: bool = False

    def points(self) -> tuple[float, ...]:
        """The axis's values: the list, or the range's n values (``log``: geometric, which needs
        START and STOP > 0, the caller's to check)."""
        if not self.is_range:
            return self.values
        lo, hi, n = self.start, self.stop, self.n
        if n == 1:
            return (lo,)
        if self.spacing == "log":
            return tuple(math.exp(math.log(lo) + i * (math.log(hi) - math.log(lo)) / (n - 1)) for i in range(n))
        return tuple(lo + i * (hi - lo) / (n - 1) for i in range(n))


def _number(text: str, name: str, spec: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise GridSpecError("number", name, spec, text) from None


def _whole(text: str, name: str, spec: str) -> int:
    """N as written: digits, or a number with no fraction (``2e2``)."""
    stripped = text.strip()
    if stripped.isdigit():
        return int(stripped)
    try:
        value = float(stripped)
    except ValueError:
        raise GridSpecError("whole", name, spec, text) from None
    if not math.isfinite(value) or value != int(value):
        raise GridSpecError("whole", name, spec, text)
    return int(value)


def parse_grid_spec(text: str) -> GridSpec:
    """``NAME=v1,v2,...`` or ``NAME=START:STOP:N[:lin|log]`` read into a GridSpec; GridSpecError
    (a ParameterError) saying which part is wrong otherwise."""
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not spec.strip():
        raise GridSpecError("form", name, spec)
    if ":" not in spec:
        return GridSpec(name, tuple(_number(p, name, spec) for p in spec.split(",")))
    parts = spec.split(":")
    if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3].strip() not in SPACINGS):
        raise GridSpecError("range", name, spec)
    lo, hi = (_number(p, name, spec) for p in parts[:2])
    n = _whole(parts[2], name, spec)
    spacing = parts[3].strip() if len(parts) == 4 else "lin"
    return GridSpec(name, start=lo, stop=hi, n=n, n_text=parts[2], spacing=spacing, is_range=True)
