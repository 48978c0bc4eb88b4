"""One continuation run of a circuit (or of the single valve) in one or two parameters: the
entry point of ``analog analyze continuation``.

Names: a circuit's parameters are ``<element>__<field>`` (``circuit.parameters``); the single
valve's are the CLI's (``q_in_slpm``, ``damping``, ``c0`` or any valve field, with the
aliases of ``model.vocabulary``), mapped here onto its circuit (flow source ``in``, chamber
``chamber``, valve ``valve``). Results carry the names as the user gave them, canonicalised.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from analog.analysis.continuation import core
from analog.analysis.continuation.equilibria import curves, join_halves, segment_record, trace_equilibria
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.problems import Axis
from analog.analysis.continuation.record import Branch, Continuation
from analog.circuit.circuit import Circuit
from analog.circuit.parameters import value_of
from analog.model.params import InitialState, ParameterError, ValveSystem, check_number
from analog.model.vocabulary import canonical

#: The single valve's circuit names of its system quantities (``circuit.single_valve``).
_SINGLE_VALVE_NAMES = {"q_in_slpm": "in__q_slpm", "c0": "chamber__c"}


def single_valve_parameter(name: str, flag: str = "param") -> tuple[str, str]:
    """(circuit name, canonical label) of a single-valve parameter name."""
    key = canonical(name, flag)
    return _SINGLE_VALVE_NAMES.get(key, f"valve__{key}"), key


def single_valve_family_circuit(system: ValveSystem) -> Circuit:
    """The single valve as a circuit (its start does not matter to continuation)."""
    from analog.circuit.single_valve import single_valve_circuit

    return single_valve_circuit(system, InitialState(0.0, -system.valve.h0_mm))


def _range(flag: str, lo: float, hi: float) -> tuple[float, float]:
    lo, hi = check_number(f"{flag} from", lo), check_number(f"{flag} to", hi)
    if not lo < hi:
        raise ParameterError(f"{flag}: the range needs from < to, got {lo:g} .. {hi:g}")
    return lo, hi


def continue_circuit(
    circuit: Circuit,
    name: str,
    lo: float,
    hi: float,
    *,
    label: str | None = None,
    name2: str | None = None,
    lo2: float | None = None,
    hi2: float | None = None,
    label2: str | None = None,
    t_s: float = 0.0,
    title: str = "circuit",
    settings: core.Settings = core.Settings(),
    cycles: bool = False,
    transient_s: float = 30.0,
) -> Continuation:
    """Equilibria of ``circuit`` in parameter ``name`` over [lo, hi] (field units), and with
    ``name2`` over [lo2, hi2] the Hopf and fold curves from their special points (the
    equilibria traced at name2's value in the circuit). Inputs frozen at ``t_s`` (s). With
    ``cycles``, also the branches of stable cycles found by transients (``transient_s`` s) at
    both ends of the range, continued on their switching sequence or by shooting, and the
    branches of cycles, stable or unstable, born at every Hopf point of the equilibria
    (``hopf_cycles.py``).

    Bad names or ranges raise ParameterError before any work; a run interrupted by Ctrl-C
    returns what it traced so far with status ``interrupted``."""
    label = label or name
    lo, hi = _range("param", lo, hi)
    names = [name] + ([name2] if name2 else [])
    range2: tuple[float, float] | None = None  # [lo2, hi2], set with name2
    if name2:
        if lo2 is None or hi2 is None:
            raise ParameterError("param2: needs --from2 and --to2")
        range2 = _range("param2", lo2, hi2)
    own = value_of(circuit, name, t_s)
    start = [lo] + ([value_of(circuit, name2, t_s)] if name2 else [])
    family = Family(circuit, names, t_s, start)
    if name2 and range2 is not None and not range2[0] <= start[1] <= range2[1]:
        raise ParameterError(
            f"param2: the circuit's {label2 or name2} = {start[1]:g} is outside --from2/--to2 "
            f"({range2[0]:g} .. {range2[1]:g}); the curves start from the equilibria at that value"
        )
    labels = [label] + ([label2 or name2] if name2 else [])
    run = Continuation(title, labels[0], (lo, hi), labels[1] if name2 else None, range2)
    t0 = time.perf_counter()
    axis = Axis.of(name, labels[0], lo, hi)
    try:
        segments = trace_equilibria(family, axis, settings, fixed=start[1:])
        run.branches += [segment_record(s, labels) for s in segments]
        if any(s.trace.status == "interrupted" for s in segments):
            raise KeyboardInterrupt
        if name2 and range2 is not None:
            axis2 = Axis.of(name2, labels[1], *range2)
            pieces = join_halves(curves(family, [axis, axis2], segments, settings))
            run.branches += [segment_record(s, labels, kind) for kind, s in pieces]
            if any(s.trace.status == "interrupted" for _, s in pieces):
                raise KeyboardInterrupt
        if cycles:
            found, grazings = cycle_branches(family, axis, start[1:], settings, transient_s, own, labels)
            for br in found:
                run.branches.append(br)
                if br.status == "interrupted":
                    raise KeyboardInterrupt
            from analog.analysis.continuation.hopf_cycles import hopf_cycle_branches, note_meetings

            born = hopf_cycle_branches(segments, settings, labels) if family.n <= HOPF_MAX_STATES else []
            note_meetings(born, found, labels[0])
            for br in born:
                run.branches.append(br)
                if br.status == "interrupted":
                    raise KeyboardInterrupt
            if name2:
                from analog.analysis.continuation.segment_cycles import trace_grazing_curve

                for problem, test, u in grazings:
                    for br in trace_grazing_curve(problem, test, u, axis2, start[1], settings, labels):
                        run.branches.append(br)
                        if br.status == "interrupted":
                            raise KeyboardInterrupt
    except KeyboardInterrupt:
        run.status, run.message = "interrupted", "interrupted: the branches traced so far are kept"
    run.wall_s = time.perf_counter() - t0
    if run.status == "done" and any(b.status == "stopped" for b in run.branches):
        run.status, run.message = "partial", "a branch stopped before its range's end (see its message)"
    return run


#: Up to this many states a cycle is continued on its switching sequence (``segment_cycles``:
#: exact Jacobian, exact grazing and corner-collision points, grazing curves); beyond it by the
#: compiled kernel's shooting (``cycles``: finite-difference monodromy). 5 takes in the sequencer
#: (two valves), measured against shooting and transients there (tests/test_sequencer_segments.py):
#: its branches in qin over 2..20 SLPM pass three corner collisions (two valves' crossings
#: changing order) up to the homoclinic end at 18.38 SLPM and locate the period doubling at
#: 2.4513, where shooting took 35 min and stalled at 2.61; not measured on larger circuits.
SEGMENT_MAX_STATES = 5

#: Up to this many states the cycles born at Hopf points are traced with ``--cycles``
#: (``hopf_cycles``): the single valve, where they are measured. The module takes any circuit,
#: but on the sequencer (5 states, six Hopf points within 18.39..18.44 SLPM) the seed cycle did
#: not converge at four of them and the run of the others had not ended after 15 min: until that
#: is understood, larger circuits keep their --cycles cost.
HOPF_MAX_STATES = 2


def cycle_branches(
    family: Family,
    axis: Axis,
    fixed,
    settings: core.Settings,
    transient_s: float,
    own: float | None = None,
    labels: Sequence[str] | None = None,
) -> tuple[list, list]:
    """Branches of the stable cycles that transients find at the circuit's own value of the
    parameter (``own``, traced both ways, when inside the range) and at both ends of the range
    (traced inwards): on their switching sequence (``segment_cycles``) up to
    ``SEGMENT_MAX_STATES`` states, by shooting (``cycles``) beyond; a start that lies on a
    branch already traced (the same period at that value) is skipped. Returns the branches
    and their grazing points (for the grazing curves; segments only)."""
    from analog.analysis.continuation.cycles import trace_cycle
    from analog.analysis.continuation.segment_cycles import orbit_segments, trace_segment_cycle
    from analog.analysis.periodic_orbit import PeriodicOrbit, periodic_orbit
    from analog.analysis.shooting import ShootingProblem
    from analog.circuit.parameters import with_value

    labels = list(labels or [axis.label])
    starts = [(own, 1.0), (own, -1.0)] if own is not None and axis.lo < own < axis.hi else []
    starts += [(axis.lo, 1.0), (axis.hi, -1.0)]
    out: list[Branch] = []
    grazings: list = []  # (problem, test, u) of each branch's LPC and GR points
    orbits: dict[float, tuple[PeriodicOrbit, Circuit]] = {}
    for value, direction in starts:
        if value not in orbits:
            circuit = with_value(family.circuit, family.names[0], value)
            orbit = periodic_orbit(circuit, transient_s=transient_s, t_inputs_s=family.t_s)
            orbits[value] = (orbit, circuit)
        orbit, circuit = orbits[value]
        if orbit.status != "ok":
            continue
        if value != own and any(
            abs(p[axis.label] - value) <= 1e-6 * max(1.0, abs(value))
            and abs(p["period_s"] - orbit.period_s) <= 1e-6 * orbit.period_s
            for b in out
            for p in b.points
        ):
            continue
        fam = Family(family.circuit, family.names, family.t_s, [value, *fixed])
        found: list  # the branch's grazing points
        if fam.n > SEGMENT_MAX_STATES:
            br, found = trace_cycle(fam, axis, orbit, settings, fixed, direction), []
        else:
            segments, states, durations = orbit_segments(
                fam, ShootingProblem(circuit, t_inputs_s=family.t_s), orbit, [value, *fixed]
            )
            br, found = trace_segment_cycle(
                fam, axis, segments, states, durations, orbit.period_s, settings, fixed, direction, labels
            )
        out.append(br)
        grazings += found
        if br.status == "interrupted":
            break
    return out, grazings


def continue_single_valve(
    system: ValveSystem,
    param: str,
    lo: float,
    hi: float,
    *,
    param2: str | None = None,
    lo2: float | None = None,
    hi2: float | None = None,
    settings: core.Settings = core.Settings(),
    cycles: bool = False,
) -> Continuation:
    """``continue_circuit`` on the paper's single valve with the CLI's parameter names."""
    name, label = single_valve_parameter(param)
    name2 = label2 = None
    if param2 is not None:
        name2, label2 = single_valve_parameter(param2, "param2")
    circuit = single_valve_family_circuit(system)
    title = f"single valve ({'modified' if system.valve.piecewise else 'initial'} model)"
    return continue_circuit(
        circuit,
        name,
        lo,
        hi,
        label=label,
        name2=name2,
        lo2=lo2,
        hi2=hi2,
        label2=label2,
        title=title,
        settings=settings,
        cycles=cycles,
    )


def hopf_points(run: Continuation) -> list[dict]:
    """The Hopf points of the equilibrium branches."""
    return [s for b in run.branches if b.kind == "equilibrium" for s in b.special if s["type"] == "H"]


def labels_of(run: Continuation) -> Sequence[str]:
    """The run's parameter labels."""
    return [run.param] + ([run.param2] if run.param2 else [])
