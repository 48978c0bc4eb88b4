"""Branches of cycles on their switching sequence, and the grazing curves where they end
(``hybrid.py``'s multi-segment problem traced by the core).

A branch of cycles starts from a periodic orbit that the compiled kernel found (its crossings
of x_open cut it into segments) and is traced in one parameter. Tests along it: ``LPC`` (the
parameter's component of the tangent), ``PD`` and ``NS`` from the multipliers (monodromy with
the saltation matrices of the crossings), ``GR`` where a segment's crossing turns tangent (its
arrival speed changes sign: located exactly) or a turning point inside a segment reaches x_open
(from the dense output: to its sampling), ``CC`` where a segment between two valves' crossings
shrinks to 0 s (a corner collision: located exactly). At a GR the switching sequence changes and
the branch ends there; a fold of the sequence's cycles met after a GR would be outside the
physical system (its segments would cross x_open), so it is never reported. At a CC the two
crossings swap their order and the branch goes on on that sequence (``hybrid.swapped_at_corner``).

From a GR point, with a second parameter, the grazing curve is the same problem with the
tangency as one more equation, traced in both parameters: the curve on which the cycles of the
first parameter end (in the modified model, the fold of cycles of the paper's Fig. 14).
Units: states kPa and mm, periods s, parameters their fields' units.
"""

from __future__ import annotations

import math
from functools import partial
from collections.abc import Sequence
from typing import Any

import numpy as np

from analog.analysis.continuation import core
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.floquet import is_torus
from analog.analysis.continuation.hybrid import HybridCycle, segments_of, swapped_at_corner
from analog.analysis.continuation.problems import Axis
from analog.analysis.continuation.record import Branch


#: A branch of cycles (or a grazing curve) ends on a homoclinic orbit when, over STALL_POINTS
#: points, its parameters move by less than STALL_PARAM of their ranges while the period grows
#: by more than STALL_PERIOD (the period diverges logarithmically there, so the curve only
#: crawls on), or when the period passes MAX_PERIOD_GROWTH times its first value.
STALL_POINTS = 20
STALL_PARAM = 2e-3
STALL_PERIOD = 0.02
MAX_PERIOD_GROWTH = 50.0


def _homoclinic(problem: HybridCycle, history: list, period0: float) -> str | None:
    """Why the curve ends on a homoclinic orbit, or None (see STALL_POINTS)."""
    u = history[-1].u
    period = problem.period(u)
    if period > MAX_PERIOD_GROWTH * period0:
        return f"the period grew past {MAX_PERIOD_GROWTH:g} times its first value: a homoclinic orbit"
    if len(history) <= STALL_POINTS:
        return None
    old = history[-1 - STALL_POINTS].u
    moved = max(
        abs(ax.value(float(a)) - ax.value(float(b))) / (ax.hi - ax.lo)
        for ax, a, b in zip(problem.axes, u[-problem.p :], old[-problem.p :])
    )
    grew = period / problem.period(old) - 1
    if moved < STALL_PARAM and grew > STALL_PERIOD:
        where = ", ".join(f"{ax.label} = {ax.value(float(m)):.6g}" for ax, m in zip(problem.axes, u[-problem.p :]))
        return (
            f"the period grows without bound ({problem.period(old):.4g} to {period:.4g} s over the last "
            f"{STALL_POINTS} points) while the parameters stall at {where}: the cycle approaches a homoclinic "
            "orbit (a saddle's loop), where it ends"
        )
    return None


def _ends_at_grazing(message: str):
    """The ``located`` rule of a curve of cycles: it ends at its range's end and at a GR."""

    def ends(loc: core.Located) -> str | None:
        if loc.test.startswith("end:"):
            return "reached the end of the range"
        return message if loc.test.startswith("GR") else None

    return ends


def _stop_homoclinic(problem: HybridCycle, history: list, u0: np.ndarray, p: core.Point) -> str | None:
    """The ``stop`` rule of a curve of cycles traced from u0: a homoclinic orbit ends it."""
    history.append(p)
    return _homoclinic(problem, history, problem.period(u0))


def _admissible(problem: HybridCycle, u: np.ndarray) -> bool:
    """Every crossing in its direction and every segment on its side: a cycle of the circuit."""
    return all(v >= 0 for v in problem.arrival_speeds(u)) and not problem.sides_kept(u) < 0


def _stable(mu: np.ndarray) -> bool:
    return bool(len(mu) == 0 or (np.all(np.isfinite(mu)) and np.all(np.abs(mu) < 1)))


def _point(problem: HybridCycle, u: np.ndarray, labels: Sequence[str]) -> dict:
    params = problem.params(u)
    rec: dict[str, Any] = {label: float(v) for label, v in zip(labels, params)}
    rec["period_s"] = problem.period(u)
    rec["state"] = dict(zip(problem.family.state_names, (float(v) for v in problem.states(u)[0])))
    mu = problem.multipliers(u)
    rec["multipliers"] = [[float(z.real), float(z.imag)] for z in sorted(mu, key=lambda z: -abs(z))]
    rec["stable"] = _stable(mu)
    rec["range"] = problem.ranges(u)
    rec["openings"] = {
        v: sum(1 for s in problem.segments if s.ends_on == j and s.branches[j] == "closed")
        for j, v in enumerate(problem.family.valve_names)
    }
    speeds = problem.arrival_speeds(u)
    rec["approach_speed_mm_s"] = {
        v: min((abs(sp) for s, sp in zip(problem.segments, speeds) if s.ends_on == j), default=None)
        for j, v in enumerate(problem.family.valve_names)
    }
    return rec


def _gr_record(problem: HybridCycle, loc_u: np.ndarray, test: str, labels: Sequence[str]) -> dict:
    rec = _point(problem, loc_u, labels)
    rec.update(multipliers=None, stable=None)  # unbounded saltation at a tangent crossing
    if test == "GR:inside":
        rec.update(
            type="GR", located="a turning point inside a segment reaches x_open (to the dense output's sampling)"
        )
        rec["valve"] = None
    else:
        i = int(test.split(":")[2])
        seg = problem.segments[i]
        rec.update(
            type="GR",
            valve=problem.family.valve_names[seg.ends_on],
            segment=i,
            located="the crossing turns tangent to x_open (exact: its arrival speed is 0)",
        )
    return rec


def orbit_segments(family: Family, shooting, orbit, params: Sequence[float]):
    """(segments, starts, durations) of one period of a kernel orbit (``periodic_orbit``)."""
    y0 = np.array([orbit.state[n] for n in family.state_names], float)
    t, y = shooting.run(y0, orbit.period_s)
    return segments_of(family, t, y, params)


#: At most this many corner collisions are passed on one branch (each one a new switching
#: sequence): a guard against a branch that swaps back and forth at one point.
MAX_CORNERS = 20


def trace_segment_cycle(
    family: Family,
    axis: Axis,
    segments,
    starts,
    durations,
    period_s: float,
    settings: core.Settings,
    fixed: Sequence[float] = (),
    direction: float = 1.0,
    labels: Sequence[str] | None = None,
) -> tuple[Branch, list]:
    """The branch of cycles through the given segments (at the family's start value of
    ``axis``), as a Branch (kind ``cycle``), and its located LPC and GR points as (problem,
    test, u), the starts of the curves in two parameters. At a corner collision (a CC point:
    two valves' crossings coincide) the branch goes on on the sequence with those crossings
    swapped, from the same point; it ends at a GR, a homoclinic orbit or its range's end."""
    labels = list(labels or [axis.label])
    problem = HybridCycle(family, segments, [axis], fixed, None, period_s)
    u0 = core.newton(problem, np.concatenate([*starts, durations, [axis.mu(family.start[0])]]))
    if u0 is None:
        return Branch(
            "cycle", axis.label, status="stopped", message="the cycle's segments did not converge under the corrector"
        ), []
    dvec = np.zeros(len(u0))
    dvec[-1] = direction
    period0 = problem.period(u0)
    history: list[core.Point] = []
    br = Branch("cycle", axis.label)
    grazings: list = []
    for _ in range(MAX_CORNERS + 1):
        records: dict[int, dict] = {}
        tr = _trace_sequence(problem, u0, dvec, settings, history, period0, records, labels)
        points = [records.get(id(p)) or _point(problem, p.u, labels) for p in tr.points]
        if tr.special and tr.special[-1].test.startswith("GR") and len(points) > 1:
            # at a tangent crossing the saltation is unbounded: the multipliers are not defined there
            points[-1].update(multipliers=None, stable=points[-2]["stable"])
        br.points += (
            points[1:] if br.points else points
        )  # a corner is the last point of one sequence and the first of the next
        br.status, br.message = tr.status, tr.message
        grazings += _special_points(problem, tr, br, labels)
        corner = tr.special[-1] if tr.status == "ended" and tr.special[-1].test.startswith("CC:") else None
        if corner is None:
            break
        nxt = _past_corner(problem, corner.point.u, int(corner.test.split(":")[1]), labels, br)
        if nxt is None:
            break
        problem, u0, dvec = nxt
    else:
        br.status, br.message = "stopped", f"passed the most corner collisions of a branch ({MAX_CORNERS})"
    return br, grazings


def _trace_sequence(
    problem: HybridCycle,
    u0: np.ndarray,
    dvec: np.ndarray,
    settings: core.Settings,
    history: list,
    period0: float,
    records: dict[int, dict],
    labels: Sequence[str],
) -> core.Trace:
    """One switching sequence's stretch of a branch of cycles: it ends at a GR, a CC, a
    homoclinic orbit or the range's end. Each accepted point's record (``_point``) goes into
    ``records`` by the point's id as it is accepted, while the problem still holds its segments'
    integration (recomputing them afterwards cost a sixth of a branch)."""

    def on_point(p: core.Point) -> None:
        records[id(p)] = _point(problem, p.u, labels)

    grazing = "grazing: the cycle touches x_open and its sequence of switchings changes here; the branch ends"

    def ends(loc: core.Located) -> str | None:
        if loc.test.startswith("CC:"):
            return "corner collision: two valves' crossings coincide; the branch goes on with them swapped"
        return _ends_at_grazing(grazing)(loc)

    def stop(p: core.Point) -> str | None:
        if not math.isfinite(p.tests.get("GR:inside", math.nan)):
            return "a segment's integration failed"
        history.append(p)
        return _homoclinic(problem, history, period0)

    return core.trace(problem, u0, dvec, settings, stop=stop, on_point=on_point, located=ends)


def _special_points(problem: HybridCycle, tr: core.Trace, br: Branch, labels: Sequence[str]) -> list:
    """Record the trace's special points on ``br``; returns its (problem, test, u) of the LPC
    and GR points (the starts of curves in two parameters)."""
    grazings = []
    for loc in tr.special:
        if loc.test.startswith("end:") or loc.test.startswith("CC:"):
            continue  # a corner collision is recorded by ``_past_corner``
        if not loc.test.startswith("GR") and not _admissible(problem, loc.point.u):
            continue  # located in the same step past a grazing: not a cycle of the circuit
        if loc.test.startswith("GR"):
            br.special.append(_gr_record(problem, loc.point.u, loc.test, labels))
            grazings.append((problem, loc.test, loc.point.u))
            continue
        rec = _point(problem, loc.point.u, labels)
        if loc.test == "LPC":
            grazings.append((problem, loc.test, loc.point.u))  # starts the fold curve with a second parameter
        if loc.test == "NS":
            mu = problem.multipliers(loc.point.u)
            if not is_torus(mu):
                continue  # a real pair of product 1: a neutral saddle cycle, no bifurcation
        rec["type"] = loc.test
        br.special.append(rec)
    return grazings


def _past_corner(problem: HybridCycle, u: np.ndarray, corner: int, labels: Sequence[str], br: Branch):
    """At a corner collision (segment ``corner``'s duration 0 in u): record the CC point on
    ``br`` and return (problem, u, direction) of the swapped sequence (``swapped_at_corner``),
    traced so that its new segment grows; None (the branch ended, ``br`` says why) when the
    swapped crossings do not go their ways there."""
    segments, v = swapped_at_corner(problem.segments, u, problem.n, corner)
    after = HybridCycle(problem.family, segments, problem.axes, problem.fixed, None, problem.period(u))
    valves = problem.family.valve_names
    a, b = problem.segments[corner - 1].ends_on, problem.segments[corner].ends_on
    rec = _point(problem, u, labels)
    rec.update(
        type="CC",
        valves=[valves[a], valves[b]],
        located=f"{valves[a]}'s and {valves[b]}'s crossings coincide (exact: the segment between them lasts 0 s); "
        f"past it {valves[b]} crosses first",
        multipliers_after=[[float(z.real), float(z.imag)] for z in sorted(after.multipliers(v), key=lambda z: -abs(z))],
    )
    br.special.append(rec)
    if not all(sp_ > 0 for sp_ in after.arrival_speeds(v)):
        br.status, br.message = (
            "ended",
            ("corner collision: with the two valves' crossings swapped a crossing goes the wrong way; the branch ends"),
        )
        return None
    dvec = np.zeros(len(v))
    dvec[problem.n * problem.N + corner] = 1.0  # the new segment grows from 0
    return after, v, dvec


def trace_grazing_curve(
    problem: HybridCycle,
    test: str,
    u: np.ndarray,
    axis2: Axis,
    value2: float,
    settings: core.Settings,
    labels: Sequence[str],
) -> list[Branch]:
    """The curve through a special point of a branch of cycles, in the branch's parameter and
    ``axis2`` (from ``value2``), traced both ways: from a GR at a segment's end (``test``
    ``GR:end:i``) the grazing curve (Branch records of kind ``grazing``), from an LPC the fold
    of cycles (kind ``lpc``, ``hybrid.FoldOfCycles``). A GR inside a segment (a turning point
    touching x_open) is not followed."""
    from analog.analysis.continuation.hybrid import FoldOfCycles

    axes = [problem.axes[0], axis2]
    u2 = np.append(u, axis2.mu(value2))
    if test == "LPC":
        kind = "lpc"
        grazing: HybridCycle = FoldOfCycles(
            problem.family, problem.segments, axes, problem.fixed[1:], problem.period(u), u2
        )
    elif test.startswith("GR:end:"):
        kind = "grazing"
        grazing = HybridCycle(
            problem.family, problem.segments, axes, problem.fixed[1:], int(test.split(":")[2]), problem.period(u)
        )
    else:
        return []
    ends = _ends_at_grazing(
        "a crossing of the curve's cycle turns tangent or a turning point reaches x_open: "
        "its switching sequence changes, the curve ends"
    )
    out = []
    for direction in (1.0, -1.0):
        dvec = np.zeros(len(u2))
        dvec[-1] = direction
        history: list[core.Point] = []
        tr = core.trace(grazing, u2, dvec, settings, stop=partial(_stop_homoclinic, grazing, history, u2), located=ends)
        br = Branch(kind, labels[0], labels[1], status=tr.status, message=tr.message)
        br.points = [dict(_point(grazing, p.u, labels), multipliers=None, stable=None) for p in tr.points]
        for loc in tr.special:
            if loc.test.startswith("GR"):
                rec = _gr_record(grazing, loc.point.u, loc.test, labels)
                br.special.append(rec)
        out.append(br)
        if tr.status == "interrupted":
            break
    return out
