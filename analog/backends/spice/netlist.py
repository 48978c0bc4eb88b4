"""The one netlist writer: any circuit as an ngspice netlist that ngspice runs as it is.

It reads the elements (their kinds, fields and laws), never text the elements carry. The
built-in kinds are written in the forms a SPICE user reads most easily: sources as ``I``/``V``
lines, chambers and tube volumes as ``C``, tubes as ``R``, an actuator with a measured curve as
ngspice's behavioural capacitor (``_actuator``), the orifice (also a round orifice, with the r of
its geometry), pinch, bellows and valve as instances of the library's subcircuits
(``library.py``; ``netlists/valve.lib`` and ``netlists/elements.lib``). A kind the writer has
no form for is written from its laws (``generic_lines``): each flow a behavioural current, each
own state a 1 F capacitor charged by its rate, each input over time a PWL voltage source, each
constant a number. So a new element kind needs no code here. Such an element (and one whose
form reads back as another element: a round orifice, a tube with a volume, a linear bellows, a
chamber given by its volume) is preceded by its ``* analog element`` line (``annotation``): its
kind and fields, so that the netlist reader builds it again and checks the lines below against it.

Every value written is a number formatted by ``render.fmt``, a checked name or a law rendered
from sympy by ``render.render``: no user text reaches a netlist's devices (a custom element's
law text is parsed by ``model/law_text`` and rendered like any other law; the text itself, which
that parser accepted, appears only in quotes on its comment line).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import sympy as sp

from analog.backends.settings import SpiceSettings
from analog.backends.spice import library as lib
from analog.backends.spice.annotation import annotation_line
from analog.backends.spice.render import UnsupportedExpression, fmt, render, render_operand
from analog.circuit.circuit import Circuit
from analog.circuit.elements import Bellows, Chamber, FlowSource, Orifice, Pinch, PressureSource, Tube, Valve
from analog.circuit.elements.actuator import Actuator
from analog.circuit.elements.base import Branched
from analog.circuit.elements.geometric import RoundOrifice
from analog.circuit.profiles import Profile
from analog.model.checks import ATMOSPHERE, check_number
from analog.circuit.single_valve import single_valve_circuit
from analog.model.params import InitialState, ParameterError, ValveSystem


def spice_node(node: str) -> str:
    """The node as ngspice text: the atmosphere is ground ``0``."""
    return "0" if node == ATMOSPHERE else node


def source_value(profile: Profile, lean: bool = True) -> str:
    """Source value text: ``DC v`` for a constant (when ``lean``), else ``PWL(...)``."""
    if profile.is_constant and lean:
        return f"DC {fmt(profile(0.0))}"
    pts = profile.points if len(profile.points) > 1 else ((0.0, profile.points[0][1]),)
    return "PWL(" + " ".join(f"{fmt(t)} {fmt(v)}" for t, v in pts) + ")"


@dataclass(frozen=True)
class Context:
    """What a netlist is written for.

    ``lean`` (default): only what the scene calls for. ``lean=False`` is "everything on": every
    source a PWL, every valve with damping and push ports and an explicit vented outlet node,
    used to measure what leanness saves. ``folded``: nodes whose linear capacitance is folded
    into a pressure-dependent bellows there (node -> (bellows name, extra c)): ngspice cannot
    hold a capacitor in parallel with the bellows' pressure source.
    """

    circuit: Circuit
    lean: bool = True
    folded: Mapping[str, tuple[str, float]] = field(default_factory=dict)

    def p0(self, node: str) -> float:
        """Initial pressure of a node, kPa."""
        return self.circuit.p0(node)


@dataclass
class Written:
    """The netlist pieces of one element: lines, subcircuits (name -> text), probes (trace ->
    SPICE vector) and control nodes' values at t = 0 (for ``.ic``: with ``uic`` ngspice starts
    every node at 0 V, and a damping or a restriction of 0 divides by zero at the first step)."""

    lines: list[str] = field(default_factory=list)
    subcircuits: dict[str, str] = field(default_factory=dict)
    probes: dict[str, str] = field(default_factory=dict)
    ics: dict[str, float] = field(default_factory=dict)


def _capacitor(name: str, node: str, c: float, ctx: Context) -> str:
    if node in ctx.folded:
        return f"* C{name}: {fmt(c)} folded into bellows {ctx.folded[node][0]}"
    return f"C{name} {node} 0 {fmt(c)} ic={fmt(ctx.p0(node))}"


def _flow_source(e: FlowSource, ctx):
    return Written([f"I{e.name} 0 {spice_node(e.node)} {source_value(e.q_slpm, ctx.lean)}"])


def _pressure_source(e: PressureSource, ctx):
    return Written([f"V{e.name} {spice_node(e.node)} 0 {source_value(e.p_kpa, ctx.lean)}"])


def _chamber(e: Chamber, ctx):
    assert e.c is not None  # a chamber's __post_init__ sets c (from volume_ml when given)
    out = Written([_capacitor(e.name, e.node, e.c, ctx)])
    if e.volume_ml is not None:  # a C line alone reads back as a chamber given by its c
        _annotate(e, out)
    return out


def _bellows(e: Bellows, ctx):
    if e.c1 == 0.0 and (ctx.lean or e.node in ctx.folded):
        out = Written([_capacitor(e.name, e.node, e.c0, ctx)])
        _annotate(e, out)  # a C line alone reads back as a chamber
        return out
    c0 = e.c0
    if e.node in ctx.folded and ctx.folded[e.node][0] == e.name:
        c0 += ctx.folded[e.node][1]
    return Written(
        [f"X{e.name} {e.node} bellows c0={fmt(c0)} c1={fmt(e.c1)} p0={fmt(ctx.p0(e.node))}"],
        {"bellows": lib.bellows_subcircuit()},
    )


def _actuator(e: Actuator, ctx):
    """The actuator as ngspice's own behavioural capacitor is built (``C n 0 C={expr}`` expands
    to these three lines), with the start: ``E`` copies the node's pressure onto a 1 F
    capacitor ``C`` (which starts at p0: ngspice's expansion starts it at 0 whatever the
    ``.ic``), whose current i(E) = -dp/dt, and ``B`` draws C(p) dp/dt from the node: the ODE
    back ends' C(p) dp/dt = Q, C(p) the same Piecewise (a ternary chain). ``B..__v`` gives the
    volume trace, mL. E comes first, so that the netlist reader refuses it on that line."""
    s, all_laws = ctx.circuit.symbols_and_laws
    laws = all_laws[e.name]
    names = {sym: fmt(v) for sym, v in zip(s.constant_symbols, s.constants)}
    names[s.pressure(e.node)] = f"V({e.node})"
    ((_, cap),) = laws.capacitances
    assert not isinstance(e.curve, (str, Path))  # kept as the checked points since __post_init__
    copy, volume = f"{e.name}__p", f"{e.name}__v"
    return Written(
        [
            f"* {e.name}: actuator with a measured p-V curve ({len(e.curve)} points), C(p) = dn/dp of the "
            f"stored standard volume n [SLPM s]; {copy} = copy of the pressure on 1 F",
            f"E{e.name} {copy} 0 {e.node} 0 1",
            f"C{e.name} {copy} 0 1 ic={fmt(ctx.p0(e.node))}",
            f"B{e.name} 0 {e.node} I = i(E{e.name}) * {render_operand(cap, names)}",
            f"B{volume} {volume} 0 V = {render(laws.traces[f'v({e.name})'], names)}",
        ],
        probes={f"v({e.name})": f"v({volume})"},
    )


def _orifice(e: Orifice | RoundOrifice, ctx):
    # its gas law picks the subcircuit (library.gas_orifice_name); only the choked one has bcrit
    sub = lib.gas_orifice_name(e.gas)
    bcrit = f" bcrit={fmt(e.critical_ratio)}" if e.gas == "choked" else ""
    return Written(
        [f"X{e.name} {spice_node(e.a)} {spice_node(e.b)} {sub} r={fmt(e.r)} sqeps={fmt(e.sqrt_eps_kpa)}{bcrit}"],
        {sub: lib.gas_orifice_subcircuit(e.gas)},
        {f"q({e.name})": f"@b.x{e.name}.bq[i]"},
    )


def _round_orifice(e: RoundOrifice, ctx):
    # the library's orifice with the r of its geometry, so the netlist reads back as an orifice
    out = _orifice(e, ctx)
    out.lines.insert(
        0, f"* {e.name}: round orifice d={fmt(e.d_mm)} mm Cd={fmt(e.discharge_coefficient)} at {fmt(e.temperature_c)} C"
    )
    _annotate(e, out)
    return out


def _annotate(element, out: Written) -> None:
    """Put the element's ``* analog element`` line first, when its fields can be written on one."""
    line = annotation_line(element)
    if line is not None:
        out.lines.insert(0, line)


def _tube(e: Tube, ctx):
    lines = [f"R{e.name} {spice_node(e.a)} {spice_node(e.b)} {fmt(e.r)}"]
    for end, node in (("a", e.a), ("b", e.b)):
        if e.c > 0 and node != ATMOSPHERE:
            lines.append(_capacitor(f"{e.name}_{end}", node, e.c / 2, ctx))
    out = Written(lines, probes={f"q({e.name})": f"@r{e.name}[i]"})
    if e.c > 0:  # an R and C lines alone read back as a tube and chambers
        _annotate(e, out)
    return out


def _pinch(e: Pinch, ctx):
    control = f"{e.name}__r"
    eps = f" sqeps={fmt(e.sqrt_eps_kpa)}" if e.law == "orifice" else ""
    return Written(
        [
            f"V{e.name}__r {control} 0 {source_value(e.r_schedule, lean=False)}",
            f"X{e.name} {spice_node(e.a)} {spice_node(e.b)} {control} pinch_{e.law}{eps}",
        ],
        {f"pinch_{e.law}": lib.pinch_subcircuit(e.law)},
        {f"q({e.name})": f"@b.x{e.name}.bq[i]", f"r({e.name})": f"v({control})"},
        {control: e.r_schedule(0.0)},
    )


def _valve(e: Valve, ctx):
    bport = (not ctx.lean) or e.damping is not None
    pport = (not ctx.lean) or e.pushed
    out = Written(probes={f"x({e.name})": f"v(x{e.name}.dome)", f"q({e.name})": f"@b.x{e.name}.bflow[i]"})
    ports = []
    if bport:
        damping = e.damping if e.damping is not None else Profile.constant(e.valve.damping)
        out.lines.append(f"V{e.name}__b {e.name}__b 0 {source_value(damping, lean=False)}")
        out.ics[f"{e.name}__b"] = damping(0.0)
        ports.append(f"{e.name}__b")
    if pport:
        assert e.x0_mm is not None  # a valve's __post_init__ sets x0 (-h0 when not given)
        # pushed: both profiles given (a valve refuses one without the other)
        gain = e.push_gain if e.push_gain is not None else Profile.constant(0.0)
        target = e.push_target if e.push_target is not None else Profile.constant(e.x0_mm)
        out.lines.append(f"V{e.name}__pg {e.name}__pg 0 {source_value(gain, lean=False)}")
        out.lines.append(f"V{e.name}__pt {e.name}__pt 0 {source_value(target, lean=False)}")
        out.ics[f"{e.name}__pg"], out.ics[f"{e.name}__pt"] = gain(0.0), target(0.0)
        ports += [f"{e.name}__pg", f"{e.name}__pt"]
    # venting to the atmosphere: the _vent form, whose laws read V(inlet) and not V(inlet, 0)
    vented = ctx.lean and e.outlet == ATMOSPHERE
    outlet = "" if vented else f" {spice_node(e.outlet)}"
    if not ctx.lean and e.outlet == ATMOSPHERE:  # everything on: a vented outlet node with a 0 V ammeter
        outlet = f" {e.name}__out"
        out.lines.append(f"V{e.name}__out {e.name}__out 0 DC 0")
    subckt = lib.variant_name(e.valve, bport, pport, vented)
    params = " ".join(f"{k}={fmt(v)}" for k, v in lib.spice_params(e.valve).items())
    port_text = "".join(f" {p}" for p in ports)
    assert e.x0_mm is not None  # a valve's __post_init__ sets x0 (-h0 when not given)
    out.lines.append(f"x{e.name} {spice_node(e.inlet)}{outlet}{port_text} {subckt} {params} x0={fmt(e.x0_mm)}")
    out.subcircuits[subckt] = lib.controlled_valve_subcircuit(e.valve, bport, pport, vented)
    return out


#: The forms of the built-in kinds; any other kind is written by ``generic_lines``.
FORMS: dict[type, Callable[[Any, Context], Written]] = {
    FlowSource: _flow_source,
    PressureSource: _pressure_source,
    Chamber: _chamber,
    Bellows: _bellows,
    Actuator: _actuator,
    Orifice: _orifice,
    RoundOrifice: _round_orifice,
    Tube: _tube,
    Pinch: _pinch,
    Valve: _valve,
}


def generic_lines(element, ctx: Context) -> Written:
    """An element of a kind without a form of its own, written from its laws.

    Flows become ``B`` currents from node a to b, constant capacitances ``C`` lines, each own
    state a node ``<name>__s<k>`` on a 1 F capacitor charged by its rate (a branched law as a
    ternary on the valve's x_open), each input over time a node ``<name>__u<k>`` driven by a PWL
    source; constants are written as numbers. A law the printer cannot render is refused with
    the element's name.
    """
    s, all_laws = ctx.circuit.symbols_and_laws
    laws = all_laws[element.name]
    out = Written()
    names: dict[sp.Symbol, str] = {}
    for sym, value in zip(s.constant_symbols, s.constants):
        names[sym] = fmt(value)
    for i, (sym, _prof) in enumerate(zip(s.input_symbols, s.inputs)):
        names[sym] = f"V({element.name}__u{i})"
    for node in ctx.circuit.state_nodes():
        names[s.pressure(node)] = f"V({node})"
    states = {st.symbol: f"{element.name}__s{k}" for k, st in enumerate(laws.states)}
    for (owner, k), sym in s.states.items():
        names[sym] = f"V({owner}__s{k})" if owner == element.name else f"V(x{owner}.dome)"

    def text(law, where):
        try:
            if isinstance(law, Branched):
                v = cast(Valve, ctx.circuit.element(law.switch))  # a switch is a valve's
                cond = f"{names[s.state(law.switch)]} <= {fmt(v.valve.x_open_mm)}"
                return f"(({cond}) ? {render(law.closed, names)} : {render(law.opened, names)})"
            return render(law, names)
        except UnsupportedExpression as exc:
            raise ParameterError(
                f"{element.name} ({element.KIND}): its {where} cannot be written for ngspice: {exc}"
            ) from None

    used = {
        sym
        for law in [f.rate for f in laws.flows] + [st.rate for st in laws.states]
        for part in ((law.closed, law.opened) if isinstance(law, Branched) else (law,))
        for sym in part.free_symbols
    }
    for i, (sym, prof) in enumerate(zip(s.input_symbols, s.inputs)):
        if sym in used:
            out.lines.append(f"V{element.name}__u{i} {element.name}__u{i} 0 {source_value(prof, lean=False)}")
            out.ics[f"{element.name}__u{i}"] = prof(0.0)
    for k, fl in enumerate(laws.flows):
        out.lines.append(f"B{element.name}_{k} {spice_node(fl.a)} {spice_node(fl.b)} I = {text(fl.rate, 'flow')}")
    for k, (node, cap) in enumerate(laws.capacitances):
        if cap.free_symbols - set(s.constant_symbols):
            raise ParameterError(
                f"{element.name} ({element.KIND}): a pressure-dependent capacitance needs a netlist form of its own"
            )
        # one C line per node, each with a name of its own (a tube's volume sits at both ends)
        cname = element.name if len(laws.capacitances) == 1 else f"{element.name}_{k}"
        out.lines.append(_capacitor(cname, node, float(cap.xreplace(dict(zip(s.constant_symbols, s.constants)))), ctx))
    for st in laws.states:
        node = states[st.symbol]
        out.lines += [f"C{node} {node} 0 1 ic={fmt(st.initial)}", f"B{node} 0 {node} I = {text(st.rate, 'state rate')}"]
        out.probes[st.trace] = f"v({node})"
    for name, law in laws.traces.items():
        flow = next((k for k, fl in enumerate(laws.flows) if fl.rate == law), None)
        if flow is not None:
            out.probes[name] = f"@b{element.name}_{flow}[i]"
    _annotate(element, out)
    return out


def written(element, ctx: Context) -> Written:
    """The netlist pieces of one element."""
    form = FORMS.get(type(element))
    return form(element, ctx) if form is not None else generic_lines(element, ctx)


def context(circuit: Circuit, lean: bool = True) -> Context:
    """The writing context: the linear capacitances that share a node with a pressure-dependent
    bellows are folded into that bellows."""
    folded = {}
    for e in circuit.elements:
        if isinstance(e, Bellows) and (e.c1 > 0 or not lean):
            others = [
                (o, c) for o in circuit.elements if o is not e for n, c in _linear_caps(o, circuit) if n == e.node
            ]
            if not others:
                continue
            if any(c is None or (isinstance(o, Bellows) and not lean) for o, c in others):
                raise ParameterError(f"node {e.node}: at most one bellows per node when it is pressure-dependent")
            folded[e.node] = (e.name, sum(c for _, c in others if c is not None))  # none is None here
    return Context(circuit, lean, folded)


def _linear_caps(e, circuit: Circuit) -> list[tuple[str, float | None]]:
    """(node, c) of an element's capacitances; c None when it depends on pressure. A kind
    without a form of its own (a round tube's volume) is read from its laws."""
    if isinstance(e, Chamber):
        return [(e.node, e.c)]
    if isinstance(e, Bellows):
        return [(e.node, e.c0 if e.c1 == 0 else None)]
    if isinstance(e, Tube):
        return [(n, e.c / 2) for n in (e.a, e.b) if e.c > 0 and n != ATMOSPHERE]
    if type(e) in FORMS:
        return []
    s, all_laws = circuit.symbols_and_laws
    values = dict(zip(s.constant_symbols, s.constants))
    return [
        (n, float(cap.xreplace(values)) if cap.free_symbols <= set(values) else None)
        for n, cap in all_laws[e.name].capacitances
    ]


def probes(circuit: Circuit, lean: bool = True) -> dict[str, str]:
    """Every trace the circuit can report: name -> SPICE vector."""
    ctx = context(circuit, lean)
    out = {f"p({n})": f"v({n})" for n in sorted(circuit.nodes - {ATMOSPHERE})}
    for e in circuit.elements:
        out.update(written(e, ctx).probes)
    return out


def subcircuits(circuit: Circuit, lean: bool = True) -> dict[str, str]:
    """Name -> text of the subcircuits the elements' lines use (each once)."""
    ctx = context(circuit, lean)
    out: dict[str, str] = {}
    for e in circuit.elements:
        out.update(written(e, ctx).subcircuits)
    return out


def options_lines(settings: SpiceSettings, duration_s: float) -> list[str]:
    """``.options`` and ``.tran`` lines for these settings."""
    tmax = f" {fmt(settings.tmax_s)}" if settings.tmax_s is not None else ""
    return [
        f".options reltol={fmt(settings.reltol)} abstol={fmt(settings.abstol)} "
        f"vntol={fmt(settings.vntol)} chgtol={fmt(settings.chgtol)} "
        f"method={settings.method} maxord={settings.maxord}",
        f".tran {fmt(settings.tstep_s)} {fmt(duration_s)} 0{tmax} uic",
    ]


def circuit_netlist(
    circuit: Circuit,
    duration_s: float,
    settings: SpiceSettings = SpiceSettings(),
    saves: Sequence[str] | None = None,
    *,
    lean: bool = True,
    include: Sequence[str] | None = None,
    measures: Sequence[str] = (),
) -> str:
    """A netlist that ngspice runs as it is: ``with_measures`` of ``netlist_body``."""
    return with_measures(netlist_body(circuit, duration_s, settings, saves, lean=lean, include=include), measures)


def netlist_body(
    circuit: Circuit,
    duration_s: float,
    settings: SpiceSettings = SpiceSettings(),
    saves: Sequence[str] | None = None,
    *,
    lean: bool = True,
    include: Sequence[str] | None = None,
) -> list[str]:
    """The lines of the circuit's netlist up to its ``.end``.

    ``saves``: traces to ``.save`` (default ``circuit.default_saves()``); ``lean=False``
    switches everything on and saves all vectors. ``include``: ``.include`` lines for these
    library files instead of the inlined subcircuits.
    """
    duration_s = check_number("duration_s", duration_s, positive=True)
    ctx = context(circuit, lean)
    saves = circuit.check_saves(saves)
    pieces = [written(e, ctx) for e in circuit.elements]
    lines = [f"* {circuit.title}"]
    if include:
        lines += [f".include {path}" for path in include]
    else:
        subs: dict[str, str] = {}
        for w in pieces:
            subs.update(w.subcircuits)
        lines += list(subs.values())
    ics: dict[str, float] = {}
    vectors = {f"p({n})": f"v({n})" for n in sorted(circuit.nodes - {ATMOSPHERE})}
    for w in pieces:
        lines += w.lines
        ics.update(w.ics)
        vectors.update(w.probes)
    if ics:
        lines.append(".ic " + " ".join(f"v({node})={fmt(v)}" for node, v in ics.items()))
    lines += options_lines(settings, duration_s)
    if lean:
        lines.append(".save " + " ".join(vectors[s] for s in saves))
    else:
        lines.append(".save all " + " ".join(v for v in vectors.values() if v.startswith("@")))
    return lines


def with_measures(body: Sequence[str], measures: Sequence[str] = ()) -> str:
    """The netlist text of ``body`` (its lines without ``.end``) with the ``measures`` (``.meas``,
    ``.print`` and comment lines) before ``.end``."""
    return "\n".join([*body, *measures, ".end"]) + "\n"


def valve_measures(circuit: Circuit, duration_s: float) -> list[str]:
    """``.meas`` lines for a plain ``ngspice -b``: Delta p max/min over the second half and the
    final dome position of the circuit's only valve (a valve venting to the atmosphere)."""
    (valve,) = circuit.valves
    if valve.outlet != ATMOSPHERE:
        raise ParameterError(f"{valve.name}: these measures are for a valve venting to atm")
    half, end = fmt(duration_s / 2), fmt(duration_s)
    return [
        f".meas tran dp_max_kpa MAX v({valve.inlet}) from={half} to={end}",
        f".meas tran dp_min_kpa MIN v({valve.inlet}) from={half} to={end}",
        f".meas tran x_final_mm FIND v(x{valve.name}.dome) AT={end}",
    ]


def system_netlist(
    system: ValveSystem,
    start: InitialState,
    duration_s: float,
    settings: SpiceSettings,
    *,
    include: str | None = None,
    measures: bool = False,
) -> str:
    """The paper's single valve (Eqs. 14-15) as a netlist: ``circuit_netlist`` of
    ``single_valve_circuit``. ``include``: a library file to ``.include`` instead of the inlined
    subcircuit; ``measures``: add ``valve_measures``."""
    circuit = single_valve_circuit(system, start)
    return circuit_netlist(
        circuit,
        duration_s,
        settings,
        include=[include] if include else None,
        measures=valve_measures(circuit, duration_s) if measures else (),
    )
