"""The tokens of a hand-written netlist line (``reader``): node and element names, a source's
value, a subcircuit's parameters, and the capacitances a deck puts on its nodes."""

from __future__ import annotations

import re
from dataclasses import dataclass

from analog.model import physics as ph
from analog.model.checks import NAME_PATTERN
from analog.circuit.profiles import Profile
from analog.scenes.spice_numbers import NetlistError, number

#: the analog field of each subcircuit parameter, by its SPICE name
FIELD_OF = {spice: field for field, spice in ph.SPICE_NAMES.items()}


def node_name(text: str, where: str) -> str:
    """The element-side name of a netlist node (``0``/``gnd``: the atmosphere, digits: ``n<digits>``);
    NetlistError for a name the circuit cannot take."""
    t = text.lower()
    if t == "0" or t == "gnd":
        return "atm"
    if t.isdigit():
        t = f"n{t}"
    plain = t.split("__", 1)
    if not all(NAME_PATTERN.fullmatch(part) for part in plain) or len(t) > 40:
        raise NetlistError(f"{where}: node {text!r} is not a valid node name")
    return t  # a reserved name (with "__") must turn out to be a control node, checked below


def element_name(token: str, used: set[str], where: str) -> str:
    """The element name of a device token (its SPICE letter dropped where that is free), added to
    ``used``; NetlistError when neither form is usable."""
    bare, full = token[1:].lower(), token.lower()
    for cand in (bare, full):
        if cand and NAME_PATTERN.fullmatch(cand) and cand not in used and len(cand) <= 24:
            used.add(cand)
            return cand
    raise NetlistError(f"{where}: element name {token!r} is not usable (letters, digits, single underscores)")


def source_value(tokens: list[str], where: str) -> Profile:
    """A source's value: ``[DC] <value>`` or ``PWL(t1 v1 ...)`` as a Profile (s, and the source's unit)."""
    text = " ".join(tokens).strip()
    m = re.fullmatch(r"(?i)pwl\s*\(([^()]*)\)", text)
    if m:
        vals = [number(v, where) for v in m.group(1).replace(",", " ").split()]
        if len(vals) < 2 or len(vals) % 2:
            raise NetlistError(f"{where}: PWL needs pairs of time and value")
        return Profile(tuple(zip(vals[0::2], vals[1::2])))
    parts = text.split()
    if parts and parts[0].lower() == "dc":
        parts = parts[1:]
    if len(parts) != 1:
        raise NetlistError(f"{where}: expected [DC] <value> or PWL(...), got {text!r}")
    return Profile.constant(number(parts[0], where))


def subckt_params(tokens: list[str], where: str) -> dict[str, float]:
    """A subcircuit's ``name=value`` parameters by their lower-case SPICE names; a field's analog
    name where the SPICE one is meant is refused naming the right one."""
    out = {}
    for tok in tokens:
        key, sep, value = tok.partition("=")
        # a field name, not the SPICE one
        if sep and key.lower() in FIELD_OF.values() and key.lower() not in FIELD_OF:
            spice = next(k for k, f in FIELD_OF.items() if f == key.lower())
            raise NetlistError(
                f"{where}: {key} is the field's name in analog; the subcircuit parameter is {spice} "
                f"(write {spice}={value})"
            )
        if not sep or not re.fullmatch(r"[a-z][a-z0-9]*", key.lower()):
            raise NetlistError(f"{where}: expected name=value, got {tok!r}")
        out[key.lower()] = number(value, where)
    return out


@dataclass
class Capacitor:
    """A capacitance the deck puts on a node: its line, C (SLPM s/kPa) and its start (kPa; None:
    not given on its line); ``c1`` > 0 for a pressure-dependent bellows."""

    token: str
    n: int
    c: float
    start: float | None
    bellows: bool = False
    c1: float = 0.0
