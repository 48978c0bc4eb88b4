"""The symbols a circuit's laws are written on, handed out in a fixed order.

``CircuitSymbols`` implements ``elements.base.LawSymbols`` for one circuit. Node pressures and
element states get named symbols (``p__chamber``, ``s__valve__0``); every constant and every
input over time gets a positional symbol (``k_0, k_1, ...``, ``u_0, ...``) whose value or
profile is recorded in call order. So two circuits of the same structure with other numbers
give the same expressions, and whatever compiles them (the ODE assembler) can cache the
compiled code by structure and pass the numbers as arguments.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache

import sympy as sp

from analog.circuit.profiles import Profile
from analog.model.checks import ATMOSPHERE


@cache
def _symbol(name: str) -> sp.Symbol:
    """A real symbol by name, made once (making a sympy symbol is most of a small circuit's
    set-up when every circuit of a sweep makes its own)."""
    return sp.Symbol(name, real=True)


class CircuitSymbols:
    """Symbols of one circuit: named pressures and states, positional constants and inputs.

    ``driven``: node -> pressure profile of the pressure-driven nodes (their pressure is an
    input, or a constant when the profile is constant).
    """

    def __init__(self, driven: Mapping[str, Profile] | None = None) -> None:
        self._driven = dict(driven or {})
        self._pressures: dict[str, sp.Expr] = {}
        self.states: dict[tuple[str, int], sp.Symbol] = {}
        self.constant_symbols: list[sp.Symbol] = []
        self.constants: list[float] = []
        self.constant_labels: list[str] = []
        self.input_symbols: list[sp.Symbol] = []
        self.inputs: list[Profile] = []

    def pressure(self, node: str) -> sp.Expr:
        """Gauge pressure of ``node``, kPa: 0 for the atmosphere, the profile's symbol for a
        driven node, else the node's own symbol ``p__<node>``."""
        if node == ATMOSPHERE:
            return sp.Integer(0)
        if node not in self._pressures:
            self._pressures[node] = (
                self.profile(self._driven[node], f"{node}.p_kpa") if node in self._driven else _symbol(f"p__{node}")
            )
        return self._pressures[node]

    def state(self, element: str, k: int = 0) -> sp.Symbol:
        """The k-th own state of ``element`` (``s__<element>__<k>``)."""
        key = (element, k)
        if key not in self.states:
            self.states[key] = _symbol(f"s__{element}__{k}")
        return self.states[key]

    def constant(self, value: float, label: str = "") -> sp.Symbol:
        """A new positional parameter symbol ``k_i`` standing for ``value``; ``label``
        (``element.field``) says where it came from, so a sweep can replace it by name."""
        sym = _symbol(f"k_{len(self.constants)}")
        self.constant_symbols.append(sym)
        self.constants.append(float(value))
        self.constant_labels.append(label)
        return sym

    def profile(self, profile: Profile, label: str = "") -> sp.Symbol:
        """A constant profile is a constant; any other one a new input symbol ``u_i``."""
        if profile.is_constant:
            return self.constant(profile(0.0), label)
        sym = _symbol(f"u_{len(self.inputs)}")
        self.input_symbols.append(sym)
        self.inputs.append(profile)
        return sym
