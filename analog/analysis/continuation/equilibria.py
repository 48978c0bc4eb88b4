"""Branches of equilibria of any circuit in one parameter, and the Hopf and fold curves that
start from their special points in a second parameter.

Seeds are the steady states at both ends of the range, on every valve branch combination
(``analysis.circuit_equilibria``: a root search from many starting points). Each seed is traced
by pseudo-arclength (``core.trace``) on its combination until the parameter leaves the range,
through folds (the branch turns back) and Hopf points; a seed already on a traced branch is
skipped. Where an equilibrium reaches a valve's x_open (a boundary equilibrium, BEB), the
laws switch: the equilibrium of the other side's field is sought at the same point. If it is
there (the field is continuous across x_open, as the initial model's at ρ = 0), the branch
continues on the other combination; if not (the field jumps: the modified model's spring,
the ρ-conductance), the branch ends at the boundary, and the record says so.

From every Hopf point and fold, ``curves`` traces the Hopf curve (F = 0, bialternate product
= 0) or the fold curve (F = 0, det F_y = 0) in two parameters, with the codimension-two points
on them (BT, GH, CP) and their own boundary points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, cast
from collections.abc import Callable, Sequence

import numpy as np

from analog.analysis.circuit_equilibria import steady_states
from analog.analysis.continuation import core
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.lyapunov import first_lyapunov
from analog.analysis.continuation.problems import Axis, EquilibriumProblem, FoldProblem, HopfProblem, critical_pair
from analog.analysis.continuation.record import Branch
from analog.backends.ode.assemble import assemble
from analog.circuit.elements.valve import Valve
from analog.circuit.parameters import with_value
from analog.model import physics as ph
from analog.model.modes import state_mode

#: Two equilibria are one when every state agrees to this, relative to 1 + |y| (and the parameter).
SAME_POINT_REL = 1e-6
#: A seed closer than this (scaled units) to a traced curve lies on it.
ON_CURVE = 2e-2
#: The most boundary crossings one branch may chain through (each a new combination).
MAX_SEGMENTS = 16


@dataclass
class Segment:
    """One traced piece on one combination, with its problem (to restart curves from it)."""

    problem: EquilibriumProblem | HopfProblem | FoldProblem
    trace: core.Trace


def _flip(branches: Sequence[str], j: int) -> tuple[str, ...]:
    out = list(branches)
    out[j] = ph.CLOSED if out[j] == ph.OPEN else ph.OPEN
    return tuple(out)


def _distance_to(points: Sequence[core.Point], u: np.ndarray, scale: np.ndarray) -> float:
    """Scaled distance from u to a traced polyline."""
    best = math.inf
    arr = [p.u / scale for p in points]
    w = u / scale
    for a, b in zip(arr, arr[1:] or arr):
        d = b - a
        s = 0.0 if not np.any(d) else float(np.clip(np.dot(w - a, d) / np.dot(d, d), 0.0, 1.0))
        best = min(best, float(np.linalg.norm(w - (a + s * d))))
    return best


def _outside(point: core.Point) -> str | None:
    """A curve that starts exactly on an end of its range (a second parameter's own value at
    the end of --from2/--to2) and leaves outwards has no sign change to locate: it ends at its
    first point outside."""
    if any(v < 0 for k, v in point.tests.items() if k.startswith("end:")):
        return "reached the end of the range"
    return None


def _ends(loc: core.Located) -> str | None:
    if loc.test.startswith("end:"):
        return "reached the end of the range"
    if loc.test.startswith("BEB:"):
        return f"boundary: {loc.test[4:]} reaches x_open"
    return None


def _seeds(
    family: Family, axis: Axis, index: int, fixed: Sequence[float]
) -> list[tuple[tuple, np.ndarray, float, float]]:
    """(combination, state, parameter value, direction) of every steady state at both ends."""
    out = []
    for value, direction in ((axis.lo, 1.0), (axis.hi, -1.0)):
        circuit = with_value(family.circuit, family.names[index], value)
        for name, v in zip([n for i, n in enumerate(family.names) if i != index], fixed):
            circuit = with_value(circuit, name, v)
        found, _ = steady_states(assemble(circuit), family.t_s)
        for st in found:
            if st.isolated:
                out.append((st.branches, np.array(st.y, float), value, direction))
    return out


def trace_equilibria(
    family: Family,
    axis: Axis,
    settings: core.Settings = core.Settings(),
    fixed: Sequence[float] = (),
    seeds: Sequence | None = None,
    interrupted: Callable[[], bool] | None = None,
) -> list[Segment]:
    """Every branch of equilibria over ``axis`` (the family's first parameter; ``fixed``: the
    others' values), as segments per combination (see the module docstring)."""
    segments: list[Segment] = []
    for branches, y, value, direction in _seeds(family, axis, 0, fixed) if seeds is None else seeds:
        problem = EquilibriumProblem(family, branches, axis, fixed)
        u0 = core.newton(problem, np.append(y, axis.mu(value)))
        if u0 is None:
            continue
        if any(
            s.problem.branches == problem.branches and _distance_to(s.trace.points, u0, problem.scale) < ON_CURVE
            for s in segments
        ):
            continue
        dvec = np.zeros(len(u0))
        dvec[-1] = direction
        for _ in range(MAX_SEGMENTS):
            tr = core.trace(problem, u0, dvec, settings, stop=_outside, located=_ends)
            segments.append(Segment(problem, tr))
            if tr.status == "interrupted":
                return segments  # Ctrl-C: no further seeds, the caller keeps what was traced
            if not tr.message.startswith("boundary"):
                break
            last = tr.special[-1]
            j = family.valve_names.index(last.test[4:])
            other = EquilibriumProblem(family, _flip(problem.branches, j), axis, fixed)
            # the other side's equilibrium at the same parameter, if there is one at this point
            v = core.newton(other, last.point.u)
            if v is None or np.any(np.abs(v - last.point.u) > SAME_POINT_REL * (1 + np.abs(last.point.u))):
                tr.message = f"{tr.message}; no equilibrium on the other side: the branch ends"
                break
            tr.message = f"{tr.message}; the branch continues on the other side"
            problem, u0, dvec = other, v, last.point.tangent
    return segments


def _point_record(problem, u: np.ndarray, labels: Sequence[str]) -> dict:
    fam = problem.family
    params = problem.params(u)
    ev = problem.eigenvalues(u)
    rec: dict[str, Any] = {label: float(v) for label, v in zip(labels, params)}
    rec["state"] = dict(zip(fam.state_names, (float(v) for v in u[: fam.n])))
    rec["stable"] = bool(np.all(np.isfinite(ev)) and np.all(ev.real < 0))
    rec["max_real_eigenvalue"] = float(np.max(ev.real)) if np.all(np.isfinite(ev)) else None
    if np.all(np.isfinite(ev)):
        rec["modes"] = {
            v: state_mode(valve, float(u[k]), ev)
            for v, k, valve in zip(fam.valve_names, fam.switch_index, _valves_at(fam, params))
        }
    return rec


def _valves_at(fam: Family, params: Sequence[float]) -> list:
    """Each valve's parameters with the traced values in place (a valve field may be traced)."""
    circuit = fam.circuit
    for name, v in zip(fam.names, params):
        circuit = with_value(circuit, name, v)
    return [cast(Valve, circuit.element(v)).valve for v in fam.valve_names]  # each names a valve


def hopf_kind(problem, u: np.ndarray) -> dict | None:
    """l1 and ω at a located H when its pair is complex (a Hopf point), None for a neutral saddle."""
    a, b = critical_pair(problem.eigenvalues(u))
    if not (a * b).real > 0:
        return None
    fam = problem.family
    p = problem.params(u)
    second, third = fam.derivative_tensors(problem.branches, u[: fam.n], p)
    l1, omega = first_lyapunov(fam.jacobian(problem.branches, u[: fam.n], p), second, third)
    return {
        "l1": l1,
        "omega_rad_s": omega,
        "period_s": 2 * math.pi / omega,
        "kind": "supercritical" if l1 < 0 else "subcritical",
    }


def segment_record(seg: Segment, labels: Sequence[str], kind: str = "equilibrium") -> Branch:
    """A traced segment as a Branch record: its points and special points."""
    prob = seg.problem
    fam = prob.family
    br = Branch(
        kind,
        labels[0],
        labels[1] if len(labels) > 1 and kind != "equilibrium" else None,
        dict(zip(fam.valve_names, prob.branches)),
        status=seg.trace.status,
        message=seg.trace.message,
    )
    br.points = [_point_record(prob, p.u, labels) for p in seg.trace.points]
    if kind == "hopf":
        # past a Bogdanov-Takens point the curve of a zero eigenvalue sum goes on with a real
        # pair (a neutral saddle, no bifurcation): said per point so a plot can tell them apart
        # and l1 per point (the GH test; NaN on neutral saddles), so a plot can draw where the
        # curve is sub- or supercritical
        for rec, p in zip(br.points, seg.trace.points):
            rec["neutral_saddle"] = bool(p.tests.get("BT", 1.0) < 0)
            rec["l1"] = float(p.tests.get("GH", math.nan))
    for loc in seg.trace.special:
        name = loc.test
        rec = _point_record(prob, loc.point.u, labels)
        if name.startswith("end:"):
            continue
        if name.startswith("BEB:"):
            rec.update(type="BEB", valve=name[4:], continues="continues" in seg.trace.message)
        elif name == "H":
            kind_h = hopf_kind(prob, loc.point.u)
            if kind_h is None:
                continue  # a neutral saddle: the pair is real, no bifurcation
            rec.update(type="H", **kind_h)
        elif name == "LP":
            rec.update(type="LP")
        elif name == "GH":
            rec.update(type="GH")
        elif name == "BT":
            rec.update(type="BT")
        elif name == "CP":
            rec.update(type="CP")
        else:
            continue
        br.special.append(rec)
    return br


def curves(
    family: Family,
    axes: Sequence[Axis],
    segments: Sequence[Segment],
    settings: core.Settings,
    types: Sequence[str] = ("H", "LP"),
) -> list[tuple[str, Segment]]:
    """The Hopf ("hopf") and fold ("fold") curves in the two parameters of ``axes`` from the H
    and LP points of ``segments`` (equilibria in ``axes[0]`` at ``axes[1]``'s fixed value),
    each traced both ways to the ends of the box or a boundary."""
    out: list[tuple[str, Segment]] = []
    for seg in segments:
        for loc in seg.trace.special:
            if loc.test not in types:
                continue
            if loc.test == "H" and hopf_kind(seg.problem, loc.point.u) is None:
                continue
            cls, kind = (HopfProblem, "hopf") if loc.test == "H" else (FoldProblem, "fold")
            problem = cls(family, seg.problem.branches, axes)
            mu2 = axes[1].mu(seg.problem.fixed[0])
            u0 = core.newton(problem, np.append(loc.point.u, mu2))
            if u0 is None:
                continue
            if any(
                k == kind
                and s.problem.branches == problem.branches
                and _distance_to(s.trace.points, u0, problem.scale) < ON_CURVE
                for k, s in out
            ):
                continue
            t0 = core.tangent(problem, u0)
            for sign in (1.0, -1.0):
                tr = core.trace(problem, u0, sign * t0, settings, stop=_outside, located=_ends)
                out.append((kind, Segment(problem, tr)))
                if tr.status == "interrupted":
                    return out
    return out


def join_halves(pieces: Sequence[tuple[str, Segment]]) -> list[tuple[str, Segment]]:
    """Each curve traced both ways from its seed as one segment (the backward half reversed,
    then the forward half)."""
    out = []
    for i in range(0, len(pieces), 2):
        kind, fwd = pieces[i]
        if i + 1 < len(pieces) and pieces[i + 1][1].problem is fwd.problem:
            bwd = pieces[i + 1][1]
            tr = core.Trace(
                points=bwd.trace.points[::-1] + fwd.trace.points[1:],
                special=bwd.trace.special + fwd.trace.special,
                status=fwd.trace.status if fwd.trace.status != "done" else bwd.trace.status,
                message=f"one way: {bwd.trace.message}; the other: {fwd.trace.message}",
                newton_iterations=fwd.trace.newton_iterations + bwd.trace.newton_iterations,
            )
            out.append((kind, Segment(fwd.problem, tr)))
        else:
            out.append((kind, fwd))
    return out
