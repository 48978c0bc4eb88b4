"""SPICE numbers as the netlist reader takes them (``number``), and its error
(``NetlistError``): one rule for every line of a hand-written netlist, element values and
``.meas`` levels alike."""

from __future__ import annotations

import re

from analog.model.params import ParameterError


class NetlistError(ParameterError):
    """A line of a netlist lies outside the subset the reader understands."""


_NUMBER = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)(meg|[fpnumkgt])?[a-z]*$", re.I)
_SCALE = {"f": 1e-15, "p": 1e-12, "n": 1e-9, "u": 1e-6, "m": 1e-3, "k": 1e3, "meg": 1e6, "g": 1e9, "t": 1e12}


def number(text: str, where: str) -> float:
    """A SPICE number (``1.5``, ``2e-3``, ``10m``, ``1meg``) as a float."""
    m = _NUMBER.match(text.strip())
    if not m:
        raise NetlistError(f"{where}: {text!r} is not a number")
    suffix = (m.group(2) or "").lower()
    rest = text.strip()[len(m.group(1)) :].lower()
    if rest.startswith(("a", "mil")) and not rest.startswith("meg"):  # atto, mils: ngspice reads them, this does not
        raise NetlistError(
            f"{where}: {text!r}: the suffix {rest!r} (atto or mil in ngspice) is not read here; "
            "write the number in plain form"
        )
    if m.group(2) == "M":  # SPICE's milli whatever its case: "1M" for a megohm is the classic slip
        raise NetlistError(
            f"{where}: {text!r} is {float(m.group(1)):g}e-3 in SPICE (M means milli, whatever its case; "
            f"mega is MEG): write {m.group(1)}m for milli or {m.group(1)}meg for mega"
        )
    if suffix == "f":  # SPICE's femto: "0.1F" is 1e-16, never a capacitance of this model
        raise NetlistError(
            f"{where}: {text!r} is {float(m.group(1)):g}e-15 in SPICE (F means femto, not farad); "
            f"write {m.group(1)} for {m.group(1)} SLPM s/kPa"
        )
    return float(m.group(1)) * _SCALE.get(suffix, 1.0)
