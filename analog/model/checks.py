"""Names and numbers that may reach a netlist: checked against a strict pattern where they enter.

Scene files and hand-written netlists come from users; ngspice netlists can run shell commands
(``.control``/``shell``), so nothing from a user's file reaches a netlist except names that
match ``NAME_PATTERN`` and numbers formatted by ``number_text``.
"""

from __future__ import annotations

import re

# check_number is re-exported: the number rule beside the name and node rules
from analog.model.params import ParameterError, check_number as check_number

#: Lower-case letter first, then letters/digits, single underscores between groups, at most 24
#: characters. Double underscores are reserved for the nodes the circuit adds itself
#: (``<element>__ctl``), so a user name can never collide with them.
NAME_PATTERN = re.compile(r"^[a-z][a-z0-9]*(_[a-z0-9]+)*$")
MAX_NAME = 24

#: The atmosphere: SPICE ground. Both spellings mean the same node.
ATMOSPHERE = "atm"
GROUND_NAMES = ("atm", "0")


def check_name(what: str, value) -> str:
    """Return ``value`` if it is a safe element/node name, else raise ParameterError."""
    if not isinstance(value, str) or len(value) > MAX_NAME or not NAME_PATTERN.fullmatch(value):
        raise ParameterError(
            f"{what}: {value!r} is not a valid name (lower-case letters, digits and single "
            f"underscores, starting with a letter, at most {MAX_NAME} characters)"
        )
    return value


def check_node(what: str, value) -> str:
    """A node name: ``atm``/``0`` (the atmosphere, returned as ``atm``) or a valid name."""
    if value in GROUND_NAMES or value == 0:
        return ATMOSPHERE
    return check_name(what, value)


def number_text(value: float) -> str:
    """A number as text: an integer without a point, else the shortest round-trip float (the
    form netlists and titles use)."""
    v = float(value)
    return repr(v) if v != int(v) or abs(v) >= 1e15 else str(int(v))
