"""A circuit: one list of elements, validated, with its nodes, states and traces.

Back-end neutral: the ODE assembler (``backends/ode/assemble``) and the netlist writer
(``backends/spice/netlist``) both read the elements' laws. The ODE's states are the pressures
of the nodes that carry capacitance plus the elements' own states (one dome position per
valve); the scipy back end gets one x_open event per valve.

The node of Eq. 5 behind a valve (p1 not constant) is simply the valve's outlet node when it is
not ``atm``: whatever lies behind it (a tube, a chamber, an actuator) sets its pressure.
Every node other than ``atm`` and the pressure-driven ones needs capacitance: the ODE has no
algebraic nodes, so both back ends solve the same equations (give a tube a volume ``c`` or put a
chamber there).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

from analog.circuit.elements import Element, Valve
from analog.circuit.elements.base import Laws
from analog.model.checks import ATMOSPHERE, check_node
from analog.model.params import ParameterError, check_gauge_kpa

if TYPE_CHECKING:  # sympy: imported where the laws are built
    from analog.circuit.symbols import CircuitSymbols

#: The title goes into the netlist's first (comment) line: one line of plain characters only.
SAFE_TITLE = re.compile(r"^[A-Za-z0-9 ,.:=()_+\-/]{0,120}$")


@dataclass(frozen=True)
class Circuit:
    """Elements and initial node pressures (kPa); validated where it is made."""

    elements: tuple[Element, ...]
    initial_kpa: Mapping[str, float] = field(default_factory=dict)
    title: str = "fluidic circuit"

    def __post_init__(self) -> None:
        object.__setattr__(self, "elements", tuple(self.elements))
        if not isinstance(self.title, str) or not SAFE_TITLE.fullmatch(self.title):
            raise ParameterError(f"circuit title: {self.title!r} may only hold letters, digits, spaces and ,.:=()_+-/")
        if not self.elements:
            raise ParameterError("circuit: no elements")
        seen: set[str] = set()
        for e in self.elements:
            if not isinstance(e, Element):
                raise ParameterError(f"circuit: {e!r} is not an element")
            if e.name in seen:
                raise ParameterError(f"circuit: two elements are called {e.name!r}")
            seen.add(e.name)
        nodes = self.nodes
        initial = {}
        for node, value in dict(self.initial_kpa).items():
            node = check_node("initial pressure node", node)
            if node not in nodes:
                raise ParameterError(f"initial pressure: no node {node!r} in the circuit (nodes: {sorted(nodes)})")
            initial[node] = check_gauge_kpa(f"initial pressure of {node}", value)
        object.__setattr__(self, "initial_kpa", initial)
        driven: dict[str, str] = {}
        for e in self.elements:
            for node in e.driven_nodes():
                if node in driven:
                    raise ParameterError(f"node {node}: driven by both {driven[node]} and {e.name}")
                driven[node] = e.name
        for node in sorted(nodes - {ATMOSPHERE}):
            users = [e.name for e in self.elements if node in e.nodes()]
            if len(users) == 1:  # a node only one element touches: almost always a misspelt name
                import difflib

                near = difflib.get_close_matches(node, sorted(nodes - {node, ATMOSPHERE}), n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise ParameterError(
                    f"node {node}: only {users[0]} connects to it{hint} (every node needs two "
                    "connections; a node of its own is usually a misspelt name)"
                )
        caps = {n for e in self.elements for n in e.capacitance_nodes()}  # without the laws (sympy)
        for node in sorted(nodes - {ATMOSPHERE} - set(driven)):
            if node not in caps:
                using = ", ".join(e.name for e in self.elements if node in e.nodes())
                raise ParameterError(
                    f"node {node} (used by {using}) has no capacitance: add a chamber there or give "
                    "a tube on it a volume c; the ODE has no algebraic nodes"
                )

    # ------------------------------------------------------------------ structure
    @property
    def nodes(self) -> set[str]:
        """All nodes, ``atm`` included when used."""
        return {n for e in self.elements for n in e.nodes()}

    @property
    def valves(self) -> tuple[Valve, ...]:
        """The valves, in element order."""
        return tuple(e for e in self.elements if isinstance(e, Valve))

    def element(self, name: str) -> Element:
        """The element of that name (ParameterError naming the ones there are, if none)."""
        for e in self.elements:
            if e.name == name:
                return e
        raise ParameterError(f"circuit: no element {name!r} (elements: {', '.join(e.name for e in self.elements)})")

    def driven(self) -> dict:
        """Pressure-driven node -> profile."""
        out = {}
        for e in self.elements:
            out.update(e.driven_nodes())
        return out

    def state_nodes(self) -> list[str]:
        """Nodes whose pressure is an ODE state, sorted."""
        return sorted(self.nodes - {ATMOSPHERE} - set(self.driven()))

    @cached_property
    def symbols_and_laws(self) -> tuple[CircuitSymbols, dict[str, Laws]]:
        """The circuit's symbols and each element's laws on them (built once per circuit; sympy is
        loaded here, not where a circuit is listed or made)."""
        from analog.circuit.symbols import CircuitSymbols

        s = CircuitSymbols(self.driven())
        laws = {e.name: e.laws(s) for e in self.elements}
        return s, laws

    @property
    def element_laws(self) -> dict[str, Laws]:
        """Element name -> its laws."""
        return self.symbols_and_laws[1]

    def breakpoints(self, duration_s: float) -> list[float]:
        """Sorted corner times of all inputs inside (0, duration_s)."""
        ts = {t for e in self.elements for t in e.breakpoints() if 0 < t < duration_s}
        return sorted(ts)

    def p0(self, node: str) -> float:
        """Initial pressure of a node, kPa (atmosphere: 0; unset: 0)."""
        return 0.0 if node == ATMOSPHERE else float(self.initial_kpa.get(node, 0.0))

    # ------------------------------------------------------------------ traces
    def trace_names(self) -> list[str]:
        """Every trace this circuit can report: ``p(node)`` for each node but atm, then each
        element's own traces (``x(valve)``, ``q(element)``, ``r(pinch)``)."""
        out = [f"p({n})" for n in sorted(self.nodes - {ATMOSPHERE})]
        for e in self.elements:
            out += list(e.trace_names())
        return out

    def trace_unit(self, name: str) -> str:
        """The unit of a trace: kPa for ``p(node)``, mm for ``x(valve)``, SLPM for ``q(element)``,
        mL for ``v(actuator)``, the restriction's unit for ``r(pinch)`` (kPa/SLPM linear,
        kPa/SLPM^2 orifice law)."""
        kind, _, rest = name.partition("(")
        if kind == "r":
            pinch: Any = self.element(rest[:-1])  # only a pinch has an r() trace, and a law
            return "kPa/SLPM^2" if pinch.law == "orifice" else "kPa/SLPM"
        return {"p": "kPa", "x": "mm", "q": "SLPM", "v": "mL"}[kind]

    def default_saves(self) -> list[str]:
        """Traces saved when a scene asks for none: node pressures, dome positions, valve flows."""
        out = [f"p({n})" for n in sorted(self.nodes - {ATMOSPHERE})]
        for v in self.valves:
            out += [f"x({v.name})", f"q({v.name})"]
        return out

    def check_saves(self, saves: Sequence[str] | None) -> list[str]:
        """The requested traces (None: ``default_saves()``), validated (ParameterError otherwise)."""
        if saves is None:
            return self.default_saves()
        known = self.trace_names()
        bad = [s for s in saves if s not in known]
        if bad:
            raise ParameterError(f"outputs: unknown trace(s) {bad}; this circuit has {sorted(known)}")
        return list(dict.fromkeys(saves))
