"""Stability of the open equilibria (Eqs. 22-35): determinant and trace along the equilibrium
curve, the minimum damping of Eq. 35, and the inflow range over which the regulation branch is
stable (Fig. 7).

The Jacobian at an equilibrium depends on its position x_eq only (Q_in follows from Eq. 19),
so stability is a property of each point of the nullcline dx/dt = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from analog.model import physics as ph
from analog.model.numeric import ValveFunctions
from analog.model.params import ValveSystem
from analog.model.modes import equilibrium_flow, mode_bounds
from analog.analysis.equilibria import Equilibrium, equilibria, jacobian


def jacobian_at(system: ValveSystem, x_mm: float) -> np.ndarray:
    """Jacobian (Eq. 22) at the open equilibrium located at x_mm (dp = p_S(x))."""
    fns = ValveFunctions(system.valve)
    p = fns.scalar(ph.OPEN)["spring_pressure"](0.0, x_mm, *fns.args)
    return jacobian(system, p, x_mm)


def min_damping_at(system: ValveSystem, x_mm: float) -> float:
    """Eq. 35: the damping (N s/mm) above which tr J < 0 at the open equilibrium at x_mm,
    b_min = -(2 A_v C0 / c_v) dp_S/dx sqrt(p_S); 0 where the spring slope is positive.

    Written with the exact Jacobian entries, tr J = J11 + (b_ref / b) J22(b_ref), so the
    root is b = -b_ref J22 / J11; this is Eq. 35 for the plain square root and stays exact
    for the regularised root used in the simulations.
    """
    jac = jacobian_at(system, x_mm)
    b_ref = system.valve.damping
    j11, j22 = jac[0, 0], jac[1, 1]
    if j22 <= 0:
        return 0.0
    if j11 >= 0:
        return math.inf
    return float(-b_ref * j22 / j11)


@dataclass(frozen=True)
class DampingReport:
    """The regulation candidate for Q_in: its equilibrium, the minimum damping of Eq. 35
    (N s/mm; 0 when any b works, inf when det J < 0 and no b stabilises it) and whether the
    system's own damping stabilises it."""

    equilibrium: Equilibrium
    b_min: float
    det_positive: bool
    stable_at_b: bool
    damping: float

    def as_dict(self) -> dict:
        """Plain dict for JSON (inf as None)."""
        e = self.equilibrium
        return {
            "b_min": None if math.isinf(self.b_min) else self.b_min,
            "x_eq_mm": e.x_mm,
            "dp_eq_kpa": e.dp_kpa,
            "q_eq_slpm": e.q_out_slpm,
            "kind": e.kind,
            "branch": e.branch,
            "det": e.det,
            "trace": e.trace,
            "eigenvalues": [[ev.real, ev.imag] for ev in e.eigenvalues],
            "det_positive": self.det_positive,
            "stable_at_b": self.stable_at_b,
            "damping": self.damping,
        }


def regulation_damping(system: ValveSystem) -> DampingReport:
    """Eq. 35 at the regulation equilibrium for the system's Q_in (the lowest-x open
    equilibrium, the paper's 'suspected regulation mode')."""
    eqs = [e for e in equilibria(system) if e.branch != "closed"]
    if not eqs:
        from analog.model.params import ParameterError

        raise ParameterError(f"qin: no open equilibrium at Q_in = {system.q_in_slpm} SLPM")
    e = eqs[0]
    det_pos = e.det > 0
    b_min = min_damping_at(system, e.x_mm) if det_pos else math.inf
    return DampingReport(e, b_min, det_pos, e.stable, system.valve.damping)


@dataclass(frozen=True)
class StableRange:
    """An inflow interval (SLPM) over which the regulation branch is stable, and the positions
    (mm) of its ends on the equilibrium curve."""

    q_lo_slpm: float
    q_hi_slpm: float
    x_lo_mm: float
    x_hi_mm: float


def stable_inflow_ranges(system: ValveSystem, n: int = 1500) -> list[StableRange]:
    """Inflow intervals of stable regulation equilibria (det J > 0 and tr J < 0) for the
    system's damping (Fig. 7: the lower end follows from Eq. 35, the upper from Eq. 30).

    The regulation branch runs from x_open to the Q+ fold of the equilibrium curve, or to the
    open curve's pressure minimum when there is no fold (psi below the cusp): ``model.modes``."""
    v = system.valve
    lo = v.x_open_mm + 1e-9 * max(1.0, abs(v.x_open_mm))
    hi = mode_bounds(v).regulation_end_mm
    xs = np.linspace(lo, hi, n)

    def det_of(xi):
        return float(np.linalg.det(jacobian_at(system, xi)))

    def tr_of(xi):
        return float(-np.trace(jacobian_at(system, xi)))

    ok = np.array([det_of(xi) > 0 and tr_of(xi) > 0 for xi in xs])
    ranges = []
    i = 0
    while i < n:
        if not ok[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and ok[j + 1]:
            j += 1
        ends = []
        for k_in, k_out in ((i, i - 1), (j, j + 1)):
            if 0 <= k_out < n:
                a, b = xs[k_out], xs[k_in]
                f = det_of if det_of(a) <= 0 else tr_of
                ends.append(brentq(f, min(a, b), max(a, b), xtol=1e-12))
            else:
                ends.append(xs[k_in])
        q_ends = [equilibrium_flow(v, xe) for xe in ends]
        ranges.append(StableRange(float(min(q_ends)), float(max(q_ends)), float(ends[0]), float(ends[1])))
        i = j + 1
    return ranges


@dataclass(frozen=True)
class RegulationBoundary:
    """The stable region of the regulation branch in the (b, Q_in) plane for one valve (Fig. 7),
    parametrised by the equilibrium position: at x (mm) the equilibrium carries the inflow
    q (SLPM, Eq. 19) and is stable exactly for b > b_min (N s/mm, Eq. 35) when det J > 0
    (Eq. 30; det J does not depend on b). ``b_min`` is 0 where the spring slope is positive
    (any b) and inf where det J <= 0 (no b). ``q_max_slpm`` is the upper end (det J = 0: the
    Q+ fold, or the end of the branch when there is none)."""

    system: ValveSystem
    x_mm: np.ndarray
    q_slpm: np.ndarray
    b_min: np.ndarray
    q_max_slpm: float

    @property
    def b_start(self) -> float:
        """The lowest damping (N s/mm) at which some regulation equilibrium is stable."""
        return float(np.min(self.b_min))

    def q_lo_at(self, damping: float) -> float:
        """The lowest inflow (SLPM) with a stable regulation equilibrium at this damping
        (N s/mm), NaN when none is stable; the grid cell is refined by root finding on Eq. 35."""
        ok = self.b_min < damping
        if not ok.any():
            return math.nan
        i = int(np.flatnonzero(ok)[np.argmin(self.q_slpm[ok])])
        x_lo = self.x_mm[i]
        if i > 0 and np.isfinite(self.b_min[i - 1]):  # Q_eq rises with x: the end lies below x[i]
            x_lo = brentq(
                lambda xi: min_damping_at(self.system, xi) - damping, self.x_mm[i - 1], self.x_mm[i], xtol=1e-13
            )
        return float(equilibrium_flow(self.system.valve, x_lo))


def regulation_boundary(system: ValveSystem, n: int = 2000) -> RegulationBoundary:
    """Eq. 35 and the sign of det J (Eq. 26) along the regulation branch (x_open to the Q+ fold,
    ``model.modes``) on ``n`` points, vectorised. The points crowd geometrically towards x_open,
    where Q_eq(x) rises fastest (c_v ~ psi c_i (x - x_open)), so the lower end is resolved
    from Q_in ~ 1e-6 SLPM up. The damping and Q_in of ``system`` are not used."""
    v = system.valve
    fns = ValveFunctions(v)
    span = mode_bounds(v).regulation_end_mm - v.x_open_mm
    u = np.unique(np.concatenate([np.geomspace(1e-9, 1.0, n // 2), np.linspace(0.0, 1.0, n - n // 2)[1:]]))
    x = v.x_open_mm + span * u
    p, j11, j12, j21, j22 = _nullcline_jacobian(system, fns, x)
    det = j11 * j22 - j12 * j21
    # tr J = j11 + (b_ref / b) j22(b_ref): the root of min_damping_at, on arrays
    with np.errstate(divide="ignore", invalid="ignore"):
        b_min = np.where(j22 <= 0, 0.0, np.where(j11 < 0, -v.damping * j22 / j11, np.inf))
    b_min = np.where(det > 0, b_min, np.inf)
    q = fns.flow_slpm(p, x)
    return RegulationBoundary(system, x, q, b_min, float(equilibrium_flow(v, x[-1])))


def _nullcline_jacobian(system: ValveSystem, fns: ValveFunctions, x: np.ndarray):
    """(p_S(x) kPa, J11, J12, J21, J22) of Eq. 22 on the nullcline dx/dt = 0 (Delta p = p_S(x)),
    on arrays of dome positions x (mm)."""
    p = fns.spring_pressure_kpa(x)
    c0 = system.c0
    return (
        p,
        -fns.evaluate("flow_ddp", p, x) / c0,
        -fns.evaluate("flow_dx", p, x) / c0,
        fns.evaluate("dome_velocity_ddp", p, x),
        fns.evaluate("dome_velocity_dx", p, x),
    )


def stable_along(system: ValveSystem, x_mm) -> np.ndarray:
    """Whether the equilibrium at each dome position x (mm) of the nullcline dx/dt = 0 would be
    stable, were its inflow applied (Fig. 8's green overlay): for x > x_open det J > 0 and
    tr J < 0 (Eq. 25) at the system's damping; for x <= x_open, the closed state (Q_in = 0, where
    c_v = 0 decouples dp), dp_S/dx > 0 (Eq. 21). Vectorised."""
    v = system.valve
    x = np.asarray(x_mm, float)
    fns = ValveFunctions(v)
    _, j11, j12, j21, j22 = _nullcline_jacobian(system, fns, x)
    is_open = x > v.x_open_mm
    open_ok = (j11 * j22 - j12 * j21 > 0) & (j11 + j22 < 0)
    return np.where(is_open, open_ok, fns.spring_pressure_slope(x) > 0)
