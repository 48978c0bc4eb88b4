"""Sweeps and continuation in one parameter (damping b, Q_in, psi, rho or any valve field):
the equilibrium's eigenvalues along the sweep, Hopf points (Fig. 9) classified by the first
Lyapunov coefficient, the principal limit cycles, and folds of limit cycles (Fig. 14).

A fold of limit cycles (LPC) is where the stable cycle ceases to exist without a Hopf point:
it is located by bisection on "the forward orbit from the top of the section settles on a
cycle", and confirmed by the unstable cycle found next to the stable one just before it. In
the modified model the unstable cycle contains a segment along x_open (``cycles``), so this
fold is non-smooth: the stable cycle meets the unstable one with a finite multiplier.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from analog.model.params import ValveSystem
from analog.model.vocabulary import canonical, with_values
from analog.results.files import json_safe
from analog.analysis.cycles import LimitCycle, Section, principal_cycles
from analog.analysis.equilibria import Equilibrium, equilibria
from analog.analysis.hopf import HopfPoint, hopf_of
from analog.analysis.trajectory import FlowSettings


def parameter_name(name: str, flag: str = "param") -> str:
    """The canonical name of a sweep parameter (``model.vocabulary``, the one resolver)."""
    return canonical(name, flag)


def with_parameter(system: ValveSystem, name: str, value: float) -> ValveSystem:
    """A copy of ``system`` with one parameter replaced (validated again)."""
    return with_values(system, {name: value})


def tracked_equilibrium(system: ValveSystem, near_x_mm: float | None = None) -> Equilibrium | None:
    """The regulation candidate (lowest-x open equilibrium), or the one nearest near_x_mm."""
    eqs = [e for e in equilibria(system) if e.branch != "closed"]
    if not eqs:
        return None
    if near_x_mm is None:
        return eqs[0]
    return min(eqs, key=lambda e: abs(e.x_mm - near_x_mm))


@dataclass(frozen=True)
class SweepRow:
    """One parameter value of a sweep: the tracked equilibrium and the principal cycles."""

    value: float
    equilibrium: Equilibrium | None
    cycles: tuple[LimitCycle, ...] = ()

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        e = self.equilibrium
        eq = (
            None
            if e is None
            else {
                "x_mm": e.x_mm,
                "dp_kpa": e.dp_kpa,
                "q_slpm": e.q_out_slpm,
                "kind": e.kind,
                "stable": e.stable,
                "det": e.det,
                "trace": e.trace,
                "eigenvalues": [[ev.real, ev.imag] for ev in e.eigenvalues],
            }
        )
        return {"value": self.value, "equilibrium": eq, "cycles": [json_safe(c.as_dict()) for c in self.cycles]}


def _hopf_on_curve(system: ValveSystem, values) -> list[HopfPoint]:
    """Hopf points in Q_in: the Jacobian at an open equilibrium depends on its position only
    (Eq. 19 gives Q_in), so tr J = 0 is solved along the equilibrium curve in x and mapped to
    Q_in; kept when det J > 0 and Q_in lies inside the swept range."""
    from analog.analysis.equilibria import spring_extrema
    from analog.analysis.nullclines import equilibrium_flow
    from analog.analysis.stability import jacobian_at
    from analog.model import physics as ph

    v = system.valve
    lo = v.x_open_mm + 1e-9 * max(1.0, abs(v.x_open_mm))
    hi = spring_extrema(v, ph.OPEN).x_min_mm + v.h0_mm
    xs = np.linspace(lo, hi, 3000)
    tr = np.array([np.trace(jacobian_at(system, xi)) for xi in xs])
    q_lo, q_hi = min(values), max(values)
    found = []
    for i in np.flatnonzero(tr[:-1] * tr[1:] < 0):
        xh = brentq(lambda xi: np.trace(jacobian_at(system, xi)), xs[i], xs[i + 1], xtol=1e-13)
        if np.linalg.det(jacobian_at(system, xh)) <= 0:
            continue
        qh = float(equilibrium_flow(v, xh))
        if not q_lo <= qh <= q_hi:
            continue
        sys_h = ValveSystem(v, qh, system.c0)
        eq = tracked_equilibrium(sys_h, xh)
        assert eq is not None  # Q_in = Q_eq(xh): the open equilibrium at xh is there
        found.append(hopf_of(sys_h, eq, "q_in_slpm", qh))
    return found


def hopf_points(system: ValveSystem, param: str, values) -> list[HopfPoint]:
    """Hopf points of the tracked equilibrium between the sweep values: tr J changes sign
    while det J > 0; each is refined by root finding on tr J and classified by l1. Values
    between which the number of equilibria changes are not compared (a fold lies between)."""
    values = [float(v) for v in values]
    if parameter_name(param) == "q_in_slpm":
        return _hopf_on_curve(system, values)
    rows = []
    for v in values:
        s = with_parameter(system, param, v)
        rows.append((v, tracked_equilibrium(s), len(equilibria(s))))
    found = []
    for (v0, e0, n0), (v1, e1, n1) in zip(rows, rows[1:]):
        if e0 is None or e1 is None or n0 != n1 or e0.det <= 0 or e1.det <= 0 or e0.trace * e1.trace >= 0:
            continue

        def trace_at(v, x_ref=e0.x_mm):
            e = tracked_equilibrium(with_parameter(system, param, v), x_ref)
            return e.trace if e is not None else math.nan

        vh = brentq(trace_at, v0, v1, xtol=1e-10 * max(1.0, abs(v0)), rtol=1e-12)
        sys_h = with_parameter(system, param, vh)
        eh = tracked_equilibrium(sys_h, e0.x_mm)
        if eh is None or eh.det <= 0:
            continue
        found.append(hopf_of(sys_h, eh, parameter_name(param), vh))
    return found


def stable_cycle_exists(system: ValveSystem, settings: FlowSettings = FlowSettings()) -> bool:
    """True when the forward orbit from the top of the section settles on a limit cycle."""
    section = Section(system, None, settings)
    return section.attractor_from(section.default_top_kpa())[0] == "cycle"


def cycle_fold(
    system: ValveSystem,
    param: str,
    lo: float,
    hi: float,
    settings: FlowSettings = FlowSettings(),
    rel_tol: float = 1e-4,
) -> float:
    """Bisection for the parameter value between lo and hi where the stable cycle vanishes
    (exists at one end, not at the other), to a relative width rel_tol."""
    exists_lo = stable_cycle_exists(with_parameter(system, param, lo), settings)
    exists_hi = stable_cycle_exists(with_parameter(system, param, hi), settings)
    if exists_lo == exists_hi:
        raise ValueError(f"cycle_fold: the stable cycle {'exists' if exists_lo else 'is absent'} at both ends")
    while abs(hi - lo) > rel_tol * max(abs(lo), abs(hi)):
        mid = 0.5 * (lo + hi) if lo * hi <= 0 or hi / lo < 4 else math.sqrt(lo * hi)
        if stable_cycle_exists(with_parameter(system, param, mid), settings) == exists_lo:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class Bifurcations:
    """A one-parameter study: the sweep rows, the Hopf points and the folds of limit cycles
    (parameter values) found between them."""

    param: str
    rows: tuple[SweepRow, ...]
    hopf: tuple[HopfPoint, ...]
    lpc: tuple[float, ...]
    notes: tuple[str, ...] = field(default=())

    def as_dict(self) -> dict:
        """Plain dict for JSON: ``hopf`` and ``lpc`` as lists of parameter values, details apart."""
        return {
            "param": self.param,
            "hopf": [h.value for h in self.hopf],
            "hopf_details": [h.as_dict() for h in self.hopf],
            "lpc": list(self.lpc),
            "rows": [r.as_dict() for r in self.rows],
            "notes": list(self.notes),
        }


def bifurcations(
    system: ValveSystem, param: str, values, settings: FlowSettings = FlowSettings(), with_cycles: bool = True
) -> Bifurcations:
    """Sweep ``param`` over ``values`` (ascending): equilibrium, principal cycles, Hopf points,
    and the folds of limit cycles where the stable cycle appears or vanishes away from a Hopf
    point (a vanishing at a Hopf point is the Hopf point's own cycle shrinking to zero)."""
    values = sorted(float(v) for v in values)
    key = parameter_name(param)
    hopf = hopf_points(system, param, values)
    rows, lpc, notes = [], [], []
    for v in values:
        s = with_parameter(system, param, v)
        eq = tracked_equilibrium(s)
        # with no equilibrium (rho > 0, Q_in < Q-_reg) the cycles circle the grazing point
        cycles = tuple(principal_cycles(s, settings)) if with_cycles else ()
        rows.append(SweepRow(v, eq, cycles))
    if with_cycles:
        for r0, r1 in zip(rows, rows[1:]):
            has0 = any(c.stable for c in r0.cycles)
            has1 = any(c.stable for c in r1.cycles)
            if has0 == has1:
                continue
            if any(min(r0.value, r1.value) <= h.value <= max(r0.value, r1.value) for h in hopf):
                notes.append(f"the stable cycle vanishes at the Hopf point between {r0.value:g} and {r1.value:g}")
                continue
            try:
                b_fold = cycle_fold(system, param, r0.value, r1.value, settings)
            except ValueError as exc:
                notes.append(f"between {r0.value:g} and {r1.value:g}: {exc}")
                continue
            side = r0 if has0 else r1
            if any(not c.stable for c in side.cycles):
                notes.append(f"fold of limit cycles at {key} = {b_fold:.6g}: the stable and unstable cycles meet")
            else:
                notes.append(
                    f"the stable cycle vanishes at {key} = {b_fold:.6g} with no unstable cycle found beside it"
                )
            lpc.append(b_fold)
    return Bifurcations(key, tuple(rows), tuple(hopf), tuple(lpc), tuple(notes))


def default_values(param: str, system: ValveSystem, n: int = 12) -> np.ndarray:
    """A default sweep grid for a parameter (log-spaced for damping, linear otherwise)."""
    key = parameter_name(param)
    if key == "damping":
        return np.geomspace(10.0, 1e4, n)
    if key == "q_in_slpm":
        return np.linspace(1.0, 40.0, n)
    if key == "psi_per_mm":
        return np.geomspace(0.1, 100.0, n)
    if key == "rho":
        return np.linspace(0.0, 1.0, n)
    base = getattr(system.valve, key)
    return np.linspace(0.5 * base, 1.5 * base, n)
