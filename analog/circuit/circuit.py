"""A circuit: one list of elements, assembled into a netlist and into an ODE.

The netlist uses the subcircuit library (inline, or ``.include`` of ``netlists/valve.lib`` and
``netlists/elements.lib``); the ODE's states are the pressures of the nodes that carry
capacitance plus one dome position per valve, and the scipy back end (``ode.py``) gets one
x_open event per valve.

The node of Eq. 5 behind a valve (p1 not constant) is simply the valve's outlet node when it is
not ``atm``: whatever lies behind it (a tube, a chamber, an actuator) sets its pressure.
Every node other than ``atm`` and the pressure-driven ones needs capacitance: the ODE has no
algebraic nodes, so both back ends solve the same equations (give a tube a volume ``c`` or put a
chamber there).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Mapping, Sequence

from ..netlist import fmt, options_lines
from ..params import ParameterError
from ..settings import SpiceSettings
from .elements import Bellows, Element, EmitContext, Layout, Valve
from .names import ATMOSPHERE, check_node, check_number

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
            initial[node] = check_number(f"initial pressure of {node}", value)
        object.__setattr__(self, "initial_kpa", initial)
        driven: dict[str, str] = {}
        for e in self.elements:
            for node in e.driven_nodes():
                if node in driven:
                    raise ParameterError(f"node {node}: driven by both {driven[node]} and {e.name}")
                driven[node] = e.name
        caps = {n for e in self.elements for n, _, _ in e.capacitances()}
        for node in sorted(nodes - {ATMOSPHERE} - set(driven)):
            if node not in caps:
                users = ", ".join(e.name for e in self.elements if node in e.nodes())
                raise ParameterError(
                    f"node {node} (used by {users}) has no capacitance: add a chamber there or give "
                    "a tube on it a volume c; the ODE has no algebraic nodes")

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
        """The element of that name (ParameterError if none)."""
        for e in self.elements:
            if e.name == name:
                return e
        raise ParameterError(f"circuit: no element {name!r}")

    def driven(self) -> dict:
        """Pressure-driven node -> profile."""
        out = {}
        for e in self.elements:
            out.update(e.driven_nodes())
        return out

    def state_nodes(self) -> list[str]:
        """Nodes whose pressure is an ODE state, sorted."""
        return sorted(self.nodes - {ATMOSPHERE} - set(self.driven()))

    def layout(self) -> Layout:
        """Indices of nodes and states in the ODE vectors."""
        states = self.state_nodes()
        node_index = {ATMOSPHERE: 0}
        node_index.update({n: i + 1 for i, n in enumerate(states)})
        for j, n in enumerate(sorted(self.driven())):
            node_index[n] = len(states) + 1 + j
        state_index, valve_index = {}, {}
        k = len(states)
        for e in self.elements:
            if e.n_states:
                state_index[e.name] = k
                k += e.n_states
        for v, e in enumerate(self.valves):
            valve_index[e.name] = v
        return Layout(node_index, state_index, valve_index)

    def breakpoints(self, duration_s: float) -> list[float]:
        """Sorted corner times of all inputs inside (0, duration_s)."""
        ts = {t for e in self.elements for t in e.breakpoints() if 0 < t < duration_s}
        return sorted(ts)

    def has_capacitance(self, node: str) -> bool:
        """True when some element gives ``node`` capacitance."""
        return any(n == node for e in self.elements for n, _, _ in e.capacitances())

    # ------------------------------------------------------------------ traces
    def probes(self) -> dict[str, str]:
        """Every trace this circuit can report: name -> SPICE vector."""
        out = {f"p({n})": f"v({n})" for n in sorted(self.nodes - {ATMOSPHERE})}
        for e in self.elements:
            out.update(e.probes())
        return out

    def default_saves(self) -> list[str]:
        """Traces saved when a scene asks for none: node pressures, dome positions, valve flows."""
        out = [f"p({n})" for n in sorted(self.nodes - {ATMOSPHERE})]
        for v in self.valves:
            out += [f"x({v.name})", f"q({v.name})"]
        return out

    def check_saves(self, saves: Sequence[str]) -> list[str]:
        """The requested traces, validated against ``probes()`` (ParameterError otherwise)."""
        known = self.probes()
        bad = [s for s in saves if s not in known]
        if bad:
            raise ParameterError(f"outputs: unknown trace(s) {bad}; this circuit has {sorted(known)}")
        return list(dict.fromkeys(saves))

    # ------------------------------------------------------------------ netlist
    def context(self, lean: bool = True) -> EmitContext:
        """The emit context of this circuit: its initial pressures, and the linear capacitances
        that share a node with a pressure-dependent bellows, folded into that bellows."""
        folded = {}
        for e in self.elements:
            if isinstance(e, Bellows) and (e.c1 > 0 or not lean):
                others = [(o, c0, c1) for o in self.elements if o is not e
                          for n, c0, c1 in o.capacitances() if n == e.node]
                if not others:
                    continue
                if any(c1 != 0 or (isinstance(o, Bellows) and not lean) for o, _, c1 in others):
                    raise ParameterError(f"node {e.node}: at most one bellows per node when it is pressure-dependent")
                folded[e.node] = (e.name, sum(c0 for _, c0, _ in others))
        return EmitContext(lean=lean, initial_kpa=self.initial_kpa, folded=folded)

    def subcircuits(self, lean: bool = True) -> dict[str, str]:
        """Name -> text of the subcircuits the elements' lines use (each once)."""
        ctx = self.context(lean)
        out: dict[str, str] = {}
        for e in self.elements:
            out.update(e.subcircuits(ctx))
        return out

    def netlist(self, duration_s: float, settings: SpiceSettings = SpiceSettings(),
                saves: Sequence[str] | None = None, *, lean: bool = True,
                include: Sequence[str] | None = None) -> str:
        """A netlist that ngspice runs as it is.

        ``saves``: traces to ``.save`` (default ``default_saves()``); ``lean=False`` switches
        everything on and saves all vectors. ``include``: write ``.include`` lines for these
        library files instead of inlining the subcircuits.
        """
        duration_s = check_number("duration_s", duration_s, positive=True)
        ctx = self.context(lean)
        saves = self.check_saves(self.default_saves() if saves is None else saves)
        lines = [f"* {self.title}"]
        if include:
            lines += [f".include {path}" for path in include]
        else:
            lines += list(self.subcircuits(lean).values())
        ics = {}
        for e in self.elements:
            lines += e.netlist_lines(ctx)
            ics.update(e.control_ics(ctx))
        if ics:
            lines.append(".ic " + " ".join(f"v({node})={fmt(v)}" for node, v in ics.items()))
        lines += options_lines(settings, duration_s)
        probes = self.probes()
        if lean:
            lines.append(".save " + " ".join(probes[s] for s in saves))
        else:
            lines.append(".save all " + " ".join(v for k, v in probes.items() if v.startswith("@")))
        lines.append(".end")
        return "\n".join(lines) + "\n"
