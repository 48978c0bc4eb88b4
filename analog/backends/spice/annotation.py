"""The comment line that names an element in a written netlist, so that the netlist reads back.

An element whose SPICE form does not read back to itself (a kind written from its laws as
behavioural currents, ``netlist.generic_lines``; a round orifice, written as the library's
orifice with the r of its geometry; a tube with a volume, an R and two C lines; a linear bellows,
a plain C; a chamber given by its volume) is written after a line

    * analog element <kind> <name> <field>=<value> ...

with every field of the kind's ``FIELDS`` that is set, each written and read by its role (the
one declaration of the field, ``elements.base.param``): a node as its SPICE name, a number as
``render.fmt`` writes it (the shortest text that reads back to the same float), a flag as
true/false, a choice as it is, a profile as ``pwl(t,v,...)``, a table as ``<field>.<key>=<number>``
per entry and a law as text in double quotes. To ngspice the line is a comment; the reader
builds the element from it and then requires the lines that follow to be exactly what that
element writes, so that ngspice runs what analog reads.
"""

from __future__ import annotations

import re

from analog.circuit.elements import KINDS
from analog.circuit.profiles import Profile
from analog.model.checks import ATMOSPHERE, number_text
from analog.model.params import ParameterError

MARK = "* analog element"
#: the roles whose values the line carries (``elements.base.ROLES``); a kind with a field of
#: another role (a valve's ValveParams, an actuator's curve) is not written with this line
WRITTEN_ROLES = ("node", "number", "profile", "flag", "choice", "text", "table")
_TOKEN = re.compile(r'([a-z_][a-z0-9_]*(?:\.[a-z_][a-z0-9_]*)?)=("[^"]*"|\S+)', re.I)


def _value_text(role: str, value: object) -> str | None:
    """The text of one field value, None when the line cannot carry it."""
    if role == "node" and isinstance(value, str):
        return "0" if value == ATMOSPHERE else value
    if role == "flag" and isinstance(value, bool):
        return "true" if value else "false"
    if role == "number" and isinstance(value, (int, float)) and not isinstance(value, bool):
        return number_text(value)
    if role == "profile" and isinstance(value, Profile):
        return "pwl(" + ",".join(f"{number_text(t)},{number_text(v)}" for t, v in value.points) + ")"
    if role == "choice" and isinstance(value, str) and re.fullmatch(r"[a-z_][a-z0-9_]*", value):
        return value
    if role == "text" and isinstance(value, str) and '"' not in value:
        return '"' + " ".join(value.split()) + '"'
    return None


def annotation_line(element) -> str | None:
    """The ``* analog element`` line of ``element``, or None when one of its fields cannot be
    written on it (then the netlist runs but does not read back)."""
    parts = [MARK, element.KIND, element.name]
    for f in element.FIELDS:
        value = getattr(element, f.name)
        if value is None:
            continue  # the default, which the reader leaves to the kind
        if f.role == "table" and isinstance(value, tuple):
            entries = [(k, _value_text("number", v)) for k, v in value]
            if any(t is None or not re.fullmatch(r"[a-z_][a-z0-9_]*", k, re.I) for k, t in entries):
                return None
            parts += [f"{f.name}.{k}={t}" for k, t in entries]
            continue
        text = _value_text(f.role, value) if f.role in WRITTEN_ROLES else None
        if text is None:
            return None
        parts.append(f"{f.name}={text}")
    return " ".join(parts)


def is_annotation(line: str) -> bool:
    """True for a ``* analog element`` line."""
    return line.lstrip().lower().startswith(MARK)


def _value(role: str, text: str, where: str) -> object:
    if role == "node":
        t = text.lower()
        return ATMOSPHERE if t in ("0", "gnd") else t
    if role == "flag":
        if text.lower() not in ("true", "false"):
            raise ParameterError(f"{where}: expected true or false, got {text!r}")
        return text.lower() == "true"
    if role == "number":
        return _float(text, where)
    if role == "profile":
        m = re.fullmatch(r"(?i)pwl\(([^()]*)\)", text)
        vals = [_float(v, where) for v in m.group(1).split(",")] if m else []
        if not vals or len(vals) % 2:
            raise ParameterError(f"{where}: expected pwl(t,v,...) with pairs of time and value, got {text!r}")
        return Profile(tuple(zip(vals[0::2], vals[1::2])))
    if role == "text":
        if not (len(text) >= 2 and text[0] == text[-1] == '"'):
            raise ParameterError(f"{where}: expected text in double quotes, got {text}")
        return text[1:-1]
    return text  # a choice: the kind checks it


def _float(text: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ParameterError(f"{where}: {text!r} is not a number (the line carries plain numbers)") from None


def read_annotation(line: str, where: str) -> tuple[str, str, dict]:
    """(kind, element name, field values) of a ``* analog element`` line, each value read by its
    field's role; ParameterError naming ``where`` for an unknown kind, field or a bad value. The
    kind validates the values when the element is made."""
    words = line.strip()[len(MARK) :].split(None, 2)
    if len(words) < 2 or words[0] not in KINDS:
        raise ParameterError(
            f"{where}: expected '{MARK} <kind> <name> field=value ...' with a kind of "
            f"{', '.join(sorted(KINDS))}, got {' '.join(words)!r}"
        )
    kind, name, rest = words[0], words[1], words[2] if len(words) > 2 else ""
    specs = {f.name: f for f in KINDS[kind].FIELDS}
    values: dict = {}
    pos = 0
    for m in _TOKEN.finditer(rest):
        if rest[pos : m.start()].strip():
            raise ParameterError(f"{where}: expected field=value, got {rest[pos : m.start()].strip()!r}")
        pos = m.end()
        key, text = m.group(1), m.group(2)
        field_name, _, entry = key.partition(".")
        spec = specs.get(field_name)
        if spec is None or spec.role not in WRITTEN_ROLES or bool(entry) != (spec.role == "table"):
            raise ParameterError(f"{where}: {kind} has no field {key!r} this line can carry")
        if entry:
            values.setdefault(field_name, {})[entry] = _float(text, where)
        elif field_name in values:
            raise ParameterError(f"{where}: field {field_name} is given twice")
        else:
            values[field_name] = _value(spec.role, text, where)
    if rest[pos:].strip():
        raise ParameterError(f"{where}: expected field=value, got {rest[pos:].strip()!r}")
    return kind, name, values
