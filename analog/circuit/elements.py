"""The element library: each element emits its netlist lines and stamps its flows into the ODE.

Units (the analogue of MODEL-NOTES): node pressure kPa (V), flow SLPM (A), capacitance
SLPM s/kPa (F), dome position mm (V on the valve's internal 1 F capacitor). The atmosphere is
the node ``atm`` (SPICE ground).

Every element has

- ``netlist_lines(ctx)``: its SPICE lines (only what this element needs in this run);
- ``subcircuits(ctx)``: the ``.subckt`` texts its lines use (from ``library``/``netlist``);
- ``capacitances()``: (node, c0, c1) contributions to node capacitance C(p) = c0 + c1 p;
- ``compile(layout, ctx)``: a ``stamp(t, p, y, net, dy, branches)`` closure that adds its flows
  into ``net`` (SLPM into each node, indexed by ``layout.node_index``) and writes the
  derivatives of its own states into ``dy`` — the ODE side of the same element;
- ``probes()``: trace name -> SPICE vector name, for the quantities it can report.

Flows and dome laws come from ``laws`` and ``numeric``; no law is written here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from .. import physics as ph
from ..netlist import fmt, subcircuit_name, valve_instance_line
from ..numeric import ValveFunctions
from ..params import ParameterError, ValveParams
from . import laws
from .library import (DEFAULT_SQEPS, bellows_subcircuit, controlled_valve_subcircuit, orifice_subcircuit,
                      pinch_subcircuit, variant_name)
from .names import ATMOSPHERE, check_name, check_node, check_number, spice_node
from .profiles import Profile

Stamp = Callable[..., None]


@dataclass(frozen=True)
class EmitContext:
    """What a netlist or ODE is built for.

    ``lean`` (default): only what the scene calls for. ``lean=False`` is "everything on" — every
    source a PWL, every valve with damping and push ports and an explicit vented outlet node —
    used to measure what leanness saves. ``initial_kpa``: node -> initial pressure.
    """

    lean: bool = True
    initial_kpa: Mapping[str, float] = field(default_factory=dict)
    #: nodes whose linear capacitance is folded into a pressure-dependent bellows there
    #: (node -> (bellows name, extra c)): ngspice cannot hold a capacitor in parallel with the
    #: bellows' pressure source, so the bellows takes the others' capacitance over.
    folded: Mapping[str, tuple[str, float]] = field(default_factory=dict)

    def p0(self, node: str) -> float:
        """Initial pressure of a node, kPa (atmosphere: 0)."""
        return 0.0 if node == ATMOSPHERE else float(self.initial_kpa.get(node, 0.0))


@dataclass(frozen=True)
class Layout:
    """Where each node pressure and each state sits in the ODE vectors.

    ``node_index``: node -> index in the pressure vector p (atm is 0; state nodes 1..n;
    pressure-driven nodes after). ``state_index``: element name -> first index in y of its
    own states (after the n node pressures).
    """

    node_index: Mapping[str, int]
    state_index: Mapping[str, int]
    valve_index: Mapping[str, int]   # valve name -> index into the branches list


class Element:
    """Base of the elements; subclasses are frozen dataclasses with a ``name``."""

    name: str
    #: number of ODE states of its own (a valve's dome position)
    n_states = 0

    def nodes(self) -> tuple[str, ...]:
        """The nodes it connects (``atm`` for the atmosphere)."""
        raise NotImplementedError

    def netlist_lines(self, ctx: EmitContext) -> list[str]:
        """Its SPICE lines."""
        raise NotImplementedError

    def subcircuits(self, ctx: EmitContext) -> dict[str, str]:
        """Subcircuit name -> text, for the subcircuits its lines use."""
        return {}

    def capacitances(self) -> list[tuple[str, float, float]]:
        """(node, c0, c1): contributions C(p) = c0 + c1 p, SLPM s/kPa."""
        return []

    def driven_nodes(self) -> dict[str, Profile]:
        """Nodes whose pressure it imposes (node -> profile, kPa)."""
        return {}

    def breakpoints(self) -> tuple[float, ...]:
        """Times where its inputs have corners, s."""
        return ()

    def initial_states(self) -> list[float]:
        """Initial values of its own states."""
        return []

    def compile(self, layout: Layout, ctx: EmitContext) -> Stamp | None:
        """The ODE stamp (None: it only contributes capacitance or driven nodes)."""
        return None

    def probes(self) -> dict[str, str]:
        """Trace name -> SPICE vector."""
        return {}

    def control_ics(self, ctx: EmitContext) -> dict[str, float]:
        """Control node -> its value at t = 0, for a ``.ic`` line: with ``uic`` ngspice starts
        every node at 0 V, and a damping or a restriction of 0 divides by zero at the first
        step ("timestep too small" at t = 1e-14 s)."""
        return {}

    def trace_flows(self, t: np.ndarray, p_of: Callable[[str], np.ndarray],
                    states: np.ndarray | None) -> dict[str, np.ndarray]:
        """Flow traces (SLPM) recomputed from a solution, for the scipy result."""
        return {}


def _name(name) -> str:
    return check_name("element name", name)


def _one_node(element, refusal: str) -> None:
    """Validate a one-node element's ``name`` and ``node`` in place (dataclass post-init);
    the atmosphere is refused with ``refusal``, the reason this element cannot sit there."""
    object.__setattr__(element, "name", _name(element.name))
    object.__setattr__(element, "node", check_node(f"{element.name}.node", element.node))
    if element.node == ATMOSPHERE:
        raise ParameterError(f"{element.name}: {refusal}")


# --------------------------------------------------------------------------- sources
@dataclass(frozen=True)
class FlowSource(Element):
    """An imposed flow into ``node`` (SLPM): constant, ramp or PWL profile."""

    name: str
    node: str
    q_slpm: Profile

    def __post_init__(self) -> None:
        _one_node(self, "a flow source into the atmosphere does nothing")
        if not isinstance(self.q_slpm, Profile):
            raise ParameterError(f"{self.name}.q_slpm: expected a Profile")

    def nodes(self):
        return (self.node,)

    def netlist_lines(self, ctx):
        return [f"I{self.name} 0 {spice_node(self.node)} {self.q_slpm.spice(ctx.lean)}"]

    def breakpoints(self):
        return self.q_slpm.breakpoints()

    def compile(self, layout, ctx):
        i, q = layout.node_index[self.node], self.q_slpm
        if q.is_constant:
            value = q(0.0)

            def stamp(t, p, y, net, dy, branches):
                net[i] += value
        else:
            def stamp(t, p, y, net, dy, branches):
                net[i] += q(t)
        return stamp


@dataclass(frozen=True)
class PressureSource(Element):
    """An imposed gauge pressure at ``node`` (kPa): constant or PWL (a regulated supply)."""

    name: str
    node: str
    p_kpa: Profile

    def __post_init__(self) -> None:
        _one_node(self, "the atmosphere is already at 0 kPa")

    def nodes(self):
        return (self.node,)

    def netlist_lines(self, ctx):
        return [f"V{self.name} {spice_node(self.node)} 0 {self.p_kpa.spice(ctx.lean)}"]

    def driven_nodes(self):
        return {self.node: self.p_kpa}

    def breakpoints(self):
        return self.p_kpa.breakpoints()


# --------------------------------------------------------------------------- capacitances
@dataclass(frozen=True)
class Chamber(Element):
    """A rigid air chamber to the atmosphere, capacitance ``c`` (SLPM s/kPa; C0 = 0.06)."""

    name: str
    node: str
    c: float

    def __post_init__(self) -> None:
        _one_node(self, "a chamber must sit on a node other than atm")
        object.__setattr__(self, "c", check_number(f"{self.name}.c", self.c, positive=True))

    def nodes(self):
        return (self.node,)

    def netlist_lines(self, ctx):
        if self.node in ctx.folded:
            return [f"* C{self.name}: {fmt(self.c)} folded into bellows {ctx.folded[self.node][0]}"]
        return [f"C{self.name} {self.node} 0 {fmt(self.c)} ic={fmt(ctx.p0(self.node))}"]

    def capacitances(self):
        return [(self.node, self.c, 0.0)]


@dataclass(frozen=True)
class Bellows(Element):
    """A bellows actuator: capacitance C(p) = c0 + c1 p (SLPM s/kPa, c1 in SLPM s/kPa^2);
    c1 = 0 is a plain capacitor (no subcircuit in a lean netlist)."""

    name: str
    node: str
    c0: float
    c1: float = 0.0

    def __post_init__(self) -> None:
        _one_node(self, "a bellows must sit on a node other than atm")
        object.__setattr__(self, "c0", check_number(f"{self.name}.c0", self.c0, positive=True))
        object.__setattr__(self, "c1", check_number(f"{self.name}.c1", self.c1, nonneg=True))

    def nodes(self):
        return (self.node,)

    def _plain(self, ctx) -> bool:
        return self.c1 == 0.0 and (ctx.lean or self.node in ctx.folded)

    def netlist_lines(self, ctx):
        if self._plain(ctx):
            if self.node in ctx.folded:
                return [f"* C{self.name}: {fmt(self.c0)} folded into bellows {ctx.folded[self.node][0]}"]
            return [f"C{self.name} {self.node} 0 {fmt(self.c0)} ic={fmt(ctx.p0(self.node))}"]
        c0 = self.c0
        if self.node in ctx.folded and ctx.folded[self.node][0] == self.name:
            c0 += ctx.folded[self.node][1]
        return [f"X{self.name} {self.node} bellows c0={fmt(c0)} c1={fmt(self.c1)} p0={fmt(ctx.p0(self.node))}"]

    def subcircuits(self, ctx):
        return {} if self._plain(ctx) else {"bellows": bellows_subcircuit()}

    def capacitances(self):
        return [(self.node, self.c0, self.c1)]


# --------------------------------------------------------------------------- restrictions
def _two_nodes(self, what: str) -> None:
    object.__setattr__(self, "name", _name(self.name))
    object.__setattr__(self, "a", check_node(f"{self.name}.a", self.a))
    object.__setattr__(self, "b", check_node(f"{self.name}.b", self.b))
    if self.a == self.b:
        raise ParameterError(f"{self.name}: a {what} needs two different nodes, got {self.a} twice")


@dataclass(frozen=True)
class Orifice(Element):
    """A fixed orifice from ``a`` to ``b``: Delta p = r Q^2 (r in kPa/SLPM^2), signed and
    regularised by ``sqrt_eps_kpa`` like the valve."""

    name: str
    a: str
    b: str
    r: float
    sqrt_eps_kpa: float = DEFAULT_SQEPS

    def __post_init__(self) -> None:
        _two_nodes(self, "orifice")
        object.__setattr__(self, "r", check_number(f"{self.name}.r", self.r, positive=True))
        object.__setattr__(self, "sqrt_eps_kpa", check_number(f"{self.name}.sqrt_eps_kpa", self.sqrt_eps_kpa, positive=True))

    def nodes(self):
        return (self.a, self.b)

    def netlist_lines(self, ctx):
        return [f"X{self.name} {spice_node(self.a)} {spice_node(self.b)} orifice r={fmt(self.r)} "
                f"sqeps={fmt(self.sqrt_eps_kpa)}"]

    def subcircuits(self, ctx):
        return {"orifice": orifice_subcircuit()}

    def compile(self, layout, ctx):
        ia, ib = layout.node_index[self.a], layout.node_index[self.b]
        f, r, eps = laws.compiled("orifice"), self.r, self.sqrt_eps_kpa

        def stamp(t, p, y, net, dy, branches):
            q = f(p[ia] - p[ib], r, eps)
            net[ia] -= q
            net[ib] += q
        return stamp

    def probes(self):
        return {f"q({self.name})": f"@b.x{self.name}.bq[i]"}

    def trace_flows(self, t, p_of, states):
        f = laws.compiled("orifice", "numpy")
        return {f"q({self.name})": np.asarray(f(p_of(self.a) - p_of(self.b), self.r, self.sqrt_eps_kpa), float)}


@dataclass(frozen=True)
class Tube(Element):
    """A tube from ``a`` to ``b``: linear resistance ``r`` (kPa/SLPM), optionally with its own
    volume ``c`` (SLPM s/kPa), lumped half at each end."""

    name: str
    a: str
    b: str
    r: float
    c: float = 0.0

    def __post_init__(self) -> None:
        _two_nodes(self, "tube")
        object.__setattr__(self, "r", check_number(f"{self.name}.r", self.r, positive=True))
        object.__setattr__(self, "c", check_number(f"{self.name}.c", self.c, nonneg=True))

    def nodes(self):
        return (self.a, self.b)

    def netlist_lines(self, ctx):
        lines = [f"R{self.name} {spice_node(self.a)} {spice_node(self.b)} {fmt(self.r)}"]
        for end, node in (("a", self.a), ("b", self.b)):
            if self.c > 0 and node != ATMOSPHERE and node in ctx.folded:
                lines.append(f"* C{self.name}_{end}: {fmt(self.c / 2)} folded into bellows {ctx.folded[node][0]}")
            elif self.c > 0 and node != ATMOSPHERE:
                lines.append(f"C{self.name}_{end} {node} 0 {fmt(self.c / 2)} ic={fmt(ctx.p0(node))}")
        return lines

    def capacitances(self):
        return [(n, self.c / 2, 0.0) for n in (self.a, self.b) if self.c > 0 and n != ATMOSPHERE]

    def compile(self, layout, ctx):
        ia, ib = layout.node_index[self.a], layout.node_index[self.b]
        f, r = laws.compiled("linear"), self.r

        def stamp(t, p, y, net, dy, branches):
            q = f(p[ia] - p[ib], r)
            net[ia] -= q
            net[ib] += q
        return stamp

    def probes(self):
        return {f"q({self.name})": f"@r{self.name}[i]"}

    def trace_flows(self, t, p_of, states):
        f = laws.compiled("linear", "numpy")
        return {f"q({self.name})": np.asarray(f(p_of(self.a) - p_of(self.b), self.r), float)}


PINCH_LAWS = ("linear", "orifice")


@dataclass(frozen=True)
class Pinch(Element):
    """A time-varying restriction from ``a`` to ``b`` (a pinched tube): r(t) follows
    ``r_schedule`` — kPa/SLPM for the ``linear`` law, kPa/SLPM^2 for the ``orifice`` law."""

    name: str
    a: str
    b: str
    r_schedule: Profile
    law: str = "linear"
    sqrt_eps_kpa: float = DEFAULT_SQEPS

    def __post_init__(self) -> None:
        _two_nodes(self, "pinch")
        if self.law not in PINCH_LAWS:
            raise ParameterError(f"{self.name}.law: expected one of {PINCH_LAWS}, got {self.law!r}")
        if min(v for _, v in self.r_schedule.points) <= 0:
            raise ParameterError(f"{self.name}.r: the restriction must stay > 0 at every point")
        object.__setattr__(self, "sqrt_eps_kpa", check_number(f"{self.name}.sqrt_eps_kpa", self.sqrt_eps_kpa, positive=True))

    @property
    def control_node(self) -> str:
        """Node whose voltage is r(t) (reserved name: double underscore)."""
        return f"{self.name}__r"

    def nodes(self):
        return (self.a, self.b)

    def netlist_lines(self, ctx):
        eps = f" sqeps={fmt(self.sqrt_eps_kpa)}" if self.law == "orifice" else ""
        return [f"V{self.name}__r {self.control_node} 0 {self.r_schedule.spice(lean=False)}",
                f"X{self.name} {spice_node(self.a)} {spice_node(self.b)} {self.control_node} pinch_{self.law}{eps}"]

    def subcircuits(self, ctx):
        return {f"pinch_{self.law}": pinch_subcircuit(self.law)}

    def breakpoints(self):
        return self.r_schedule.breakpoints()

    def compile(self, layout, ctx):
        ia, ib = layout.node_index[self.a], layout.node_index[self.b]
        sched, eps = self.r_schedule, self.sqrt_eps_kpa
        f = laws.compiled(self.law)
        extra = (eps,) if self.law == "orifice" else ()

        def stamp(t, p, y, net, dy, branches):
            q = f(p[ia] - p[ib], sched(t), *extra)
            net[ia] -= q
            net[ib] += q
        return stamp

    def probes(self):
        return {f"q({self.name})": f"@b.x{self.name}.bq[i]", f"r({self.name})": f"v({self.control_node})"}

    def control_ics(self, ctx):
        return {self.control_node: self.r_schedule(0.0)}

    def trace_flows(self, t, p_of, states):
        f = laws.compiled(self.law, "numpy")
        r = np.interp(t, self.r_schedule._t, self.r_schedule._v)
        extra = (self.sqrt_eps_kpa,) if self.law == "orifice" else ()
        return {f"q({self.name})": np.asarray(f(p_of(self.a) - p_of(self.b), r, *extra), float),
                f"r({self.name})": r}


# --------------------------------------------------------------------------- the valve
@dataclass(frozen=True)
class Valve(Element):
    """A soft hysteretic valve from ``inlet`` to ``outlet`` (any ValveParams), dome starting at
    ``x0_mm`` (None: the rest position -h0). Optional schedules: ``damping`` b(t) in N s/mm
    (replaces the constant b) and a push: ``push_gain`` (1/s, 0 when not pushing) and
    ``push_target`` (mm), a finger holding the dome near the target (``laws.finger_velocity``)."""

    name: str
    inlet: str
    outlet: str
    valve: ValveParams
    x0_mm: float | None = None
    damping: Profile | None = None
    push_gain: Profile | None = None
    push_target: Profile | None = None
    n_states = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", _name(self.name))
        object.__setattr__(self, "inlet", check_node(f"{self.name}.inlet", self.inlet))
        object.__setattr__(self, "outlet", check_node(f"{self.name}.outlet", self.outlet))
        if self.inlet == self.outlet:
            raise ParameterError(f"{self.name}: inlet and outlet must differ")
        if self.inlet == ATMOSPHERE:
            raise ParameterError(f"{self.name}: the inlet must be a node other than atm")
        if not isinstance(self.valve, ValveParams):
            raise ParameterError(f"{self.name}.valve: expected ValveParams")
        x0 = -self.valve.h0_mm if self.x0_mm is None else check_number(f"{self.name}.x0_mm", self.x0_mm)
        object.__setattr__(self, "x0_mm", x0)
        if self.damping is not None and min(v for _, v in self.damping.points) <= 0:
            raise ParameterError(f"{self.name}.damping: b must stay > 0 at every point")
        if (self.push_gain is None) != (self.push_target is None):
            raise ParameterError(f"{self.name}: a push needs both push_gain and push_target")
        if self.push_gain is not None and min(v for _, v in self.push_gain.points) < 0:
            raise ParameterError(f"{self.name}.push_gain: must be >= 0 at every point")

    # which control ports this run needs
    def _ports(self, ctx) -> tuple[bool, bool]:
        if not ctx.lean:
            return True, True
        return self.damping is not None, self.push_gain is not None

    def _damping_profile(self) -> Profile:
        return self.damping if self.damping is not None else Profile.constant(self.valve.damping)

    def _push_profiles(self) -> tuple[Profile, Profile]:
        if self.push_gain is None:
            return Profile.constant(0.0), Profile.constant(self.x0_mm)
        return self.push_gain, self.push_target

    def _outlet_spice(self, ctx) -> str:
        if not ctx.lean and self.outlet == ATMOSPHERE:
            return f"{self.name}__out"   # everything on: a vented outlet node with a 0 V ammeter
        return spice_node(self.outlet)

    def nodes(self):
        return (self.inlet, self.outlet)

    def netlist_lines(self, ctx):
        bport, pport = self._ports(ctx)
        lines = []
        ports = []
        if bport:
            lines.append(f"V{self.name}__b {self.name}__b 0 {self._damping_profile().spice(lean=False)}")
            ports.append(f"{self.name}__b")
        if pport:
            gain, target = self._push_profiles()
            lines.append(f"V{self.name}__pg {self.name}__pg 0 {gain.spice(lean=False)}")
            lines.append(f"V{self.name}__pt {self.name}__pt 0 {target.spice(lean=False)}")
            ports += [f"{self.name}__pg", f"{self.name}__pt"]
        outlet = self._outlet_spice(ctx)
        if outlet != spice_node(self.outlet):
            lines.append(f"V{self.name}__out {outlet} 0 DC 0")
        line = valve_instance_line(self.valve, f"x{self.name}", spice_node(self.inlet), outlet, self.x0_mm)
        if ports:
            head, tail = line.split(f" {subcircuit_name(self.valve)} ", 1)
            line = f"{head} {' '.join(ports)} {variant_name(self.valve, bport, pport)} {tail}"
        lines.append(line)
        return lines

    def subcircuits(self, ctx):
        bport, pport = self._ports(ctx)
        return {variant_name(self.valve, bport, pport): controlled_valve_subcircuit(self.valve, bport, pport)}

    def breakpoints(self):
        out = ()
        for prof in (self.damping, self.push_gain, self.push_target):
            if prof is not None:
                out += prof.breakpoints()
        return out

    def initial_states(self):
        return [self.x0_mm]

    def compile(self, layout, ctx):
        ia, ib = layout.node_index[self.inlet], layout.node_index[self.outlet]
        k, v = layout.state_index[self.name], layout.valve_index[self.name]
        fns = ValveFunctions(self.valve)
        args = fns.args
        laws_by_branch = {b: (fns.scalar(b)["flow"], fns.scalar(b)["dome_velocity"]) for b in ph.BRANCHES}
        bport, pport = self._ports(ctx)
        if not (bport or pport):
            def stamp(t, p, y, net, dy, branches):
                flow, vel = laws_by_branch[branches[v]]
                d, x = p[ia] - p[ib], y[k]
                q = flow(d, x, *args)
                net[ia] -= q
                net[ib] += q
                dy[k] = vel(d, x, *args)
            return stamp
        i_damp = ph.parameter_symbols(self.valve.piecewise).index(ph.P["damping"])
        damping = self._damping_profile()
        gain, target = self._push_profiles()
        finger = laws.compiled("finger")
        cache = {}   # b -> argument tuple: b changes only on the schedule's edges

        def stamp(t, p, y, net, dy, branches):
            flow, vel = laws_by_branch[branches[v]]
            d, x = p[ia] - p[ib], y[k]
            q = flow(d, x, *args)
            net[ia] -= q
            net[ib] += q
            b = damping(t)
            a = cache.get(b)
            if a is None:
                a = list(args)
                a[i_damp] = b
                a = cache.setdefault(b, tuple(a)) if len(cache) < 64 else tuple(a)
            dy[k] = vel(d, x, *a) + finger(x, gain(t), target(t))
        return stamp

    def probes(self):
        return {f"x({self.name})": f"v(x{self.name}.dome)", f"q({self.name})": f"@b.x{self.name}.bflow[i]"}

    def control_ics(self, ctx):
        bport, pport = self._ports(ctx)
        out = {}
        if bport:
            out[f"{self.name}__b"] = self._damping_profile()(0.0)
        if pport:
            gain, target = self._push_profiles()
            out[f"{self.name}__pg"], out[f"{self.name}__pt"] = gain(0.0), target(0.0)
        return out

    def trace_flows(self, t, p_of, states):
        fns = ValveFunctions(self.valve)
        return {f"q({self.name})": fns.flow_slpm(p_of(self.inlet) - p_of(self.outlet), states[0])}


ELEMENT_KINDS: dict[str, type] = {
    "flow_source": FlowSource, "pressure_source": PressureSource, "chamber": Chamber,
    "bellows": Bellows, "orifice": Orifice, "tube": Tube, "pinch": Pinch, "valve": Valve,
}
