"""One vocabulary of parameter names for the single valve: sweeps, analysis, sensitivity and
continuation all resolve a user's name here, and copy a system with values replaced here.

A name is a ``ValveParams`` field (``damping``, ``psi_per_mm``, ``k_s``, ...), one of the
system's own quantities (``q_in_slpm``: the inflow, SLPM; ``c0``: the chamber's capacitance,
SLPM s/kPa), or a short alias of one of them (``qin``, ``b``, ``psi``, ...). The canonical name
is the field's: it is what JSON, CSV headers and messages print.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields

from analog.model.params import ParameterError, ValveParams, ValveSystem

#: The system's own quantities besides the valve's fields: Q_in (SLPM) and C0 (SLPM s/kPa).
SYSTEM_FIELDS = ("q_in_slpm", "c0")
#: Short names -> canonical name (one alias list for every command).
ALIASES = {
    "qin": "q_in_slpm",
    "q_in": "q_in_slpm",
    "b": "damping",
    "psi": "psi_per_mm",
    "C0": "c0",
    "k_R": "k_r",
    "k_S": "k_s",
    "b0": "b0_mm",
    "h0": "h0_mm",
    "x_open": "x_open_mm",
    "x_shift": "x_shift_mm",
}
#: The valve fields, in declaration order.
VALVE_FIELDS = tuple(f.name for f in fields(ValveParams))


def canonical(name: str, flag: str = "param") -> str:
    """The canonical parameter name of ``name`` (an alias or a name); ``flag`` names the
    option or key in the message when it is unknown."""
    key = ALIASES.get(name, name)
    if key not in SYSTEM_FIELDS and key not in VALVE_FIELDS:
        raise ParameterError(
            f"{flag}: unknown parameter {name!r}; use a valve field, q_in_slpm, c0 or one of {sorted(ALIASES)}"
        )
    return key


def names() -> tuple[str, ...]:
    """Every canonical name: the system's quantities, then the valve's fields."""
    return SYSTEM_FIELDS + VALVE_FIELDS


def value_of(system: ValveSystem, name: str) -> float | None:
    """The value of parameter ``name`` in ``system`` (units of its field; None for an unset
    optional field such as ``k_s_soft`` of the initial model)."""
    key = canonical(name)
    value = getattr(system, key) if key in SYSTEM_FIELDS else getattr(system.valve, key)
    return None if value is None else float(value)


def with_values(system: ValveSystem, values: Mapping[str, float]) -> ValveSystem:
    """A copy of ``system`` with the named parameters replaced (any alias), validated again."""
    resolved: dict[str, float] = {}
    for name, value in values.items():
        key = canonical(name)
        if key in resolved:
            raise ParameterError(f"param: {key!r} given twice")
        resolved[key] = value
    valve = {k: v for k, v in resolved.items() if k not in SYSTEM_FIELDS}
    return ValveSystem(
        system.valve.with_overrides(**valve) if valve else system.valve,
        resolved.get("q_in_slpm", system.q_in_slpm),
        resolved.get("c0", system.c0),
    )
