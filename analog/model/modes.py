"""Which mode a steady state belongs to: the one definition used by the analysis, the metrics
of a transient, the sweeps and the figures (docs/model.md, "Modes").

Every open steady state of a valve lies on its equilibrium curve x -> Q_eq(x) = c_v(x) sqrt(p_S(x))
(Eq. 19). Along x that curve has three kinds of stretch (``branch_at``, by position alone):

- closed: x <= x_open (c_v = 0, Eq. 13; Sec. 4.1, item 1);
- the saddle stretch: dQ_eq/dx < 0, between the maximum Q+_fold and the minimum Q-_fold of
  Q_eq (Sec. 4.2, Fig. 6). For the paper's circuit (a flow source into the chamber) det J has
  the sign of dQ_eq/dx (Eqs. 26, 31), so every equilibrium there is a saddle "for any value of
  damping parameter b". With rho > 0 the maximum can sit at the jump of c_v at x_open itself
  (Eq. 37: Q_eq falls right above x_open); the saddle stretch then starts at x_open;
- fully open: x >= x-_snap, the open curve's pressure minimum, where "the fully open state ...
  starts" (Sec. 4.1, item 2). There dp_S/dx >= 0, so tr J < 0 and det J > 0 for every b: every
  equilibrium is stable, whatever the damping;
- regulation: the rest of the open section before the pressure minimum (Sec. 4.1, item 3:
  "the section connecting the previous two"; Delta p falls with the flow there in the initial
  model, and rises near x_open in the modified one, Sec. 5).

A steady state's *mode* (``state_mode``) adds its stability, from the eigenvalues of its
Jacobian: an open state with an eigenvalue of positive real part is never regulation or fully
open; it is a ``saddle`` when it also has one of negative real part and ``unstable`` (an
unstable node or spiral, which a stable cycle may surround: Sec. 4.3) when it has none. A stable
open state is ``regulation`` before x-_snap and ``open`` from it. Neither a saddle nor an
unstable state is a mode a transient settles in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from analog.model import physics as ph
from analog.model.memo import memo
from analog.model.numeric import ValveFunctions
from analog.model.params import ValveParams
from analog.model.spring import spring_extrema

# the names, defined where the metrics read them without this module's numerics
from analog.model.mode_names import (  # noqa: F401  (re-exported for the metrics' readers)
    BRANCHES,
    CLOSED,
    FULLY_OPEN,
    REGULATION,
    SADDLE,
    STATE_MODES,
    UNSTABLE,
    ModeBounds,
    bounds_fields,
    branch_in,
)

#: an eigenvalue this small against the largest one is zero (a line of steady states): it is
#: neither a growing nor a decaying direction
ZERO_EIGENVALUE_REL = 1e-9


def equilibrium_flow(valve: ValveParams, x_mm: float) -> float:
    """Q_eq(x) = c_v(x) sqrt(p_S(x)) on the open branch, SLPM (Eq. 19)."""
    fns = ValveFunctions(valve)
    f, a = fns.scalar(ph.OPEN), fns.args
    return f["flow"](f["spring_pressure"](0.0, x_mm, *a), x_mm, *a)


def equilibrium_flow_slope(valve: ValveParams, x_mm: float) -> float:
    """dQ_eq/dx along the open branch, SLPM/mm (Eq. 31), from the exact derivatives."""
    fns = ValveFunctions(valve)
    f, a = fns.scalar(ph.OPEN), fns.args
    p = f["spring_pressure"](0.0, x_mm, *a)
    return f["flow_dx"](p, x_mm, *a) + f["flow_ddp"](p, x_mm, *a) * f["spring_pressure_dx"](0.0, x_mm, *a)


def _slopes(valve: ValveParams, xs: np.ndarray) -> np.ndarray:
    """dQ_eq/dx on an array of x > x_open, SLPM/mm (the scan of ``folds``, vectorised)."""
    fns = ValveFunctions(valve)
    p = fns.spring_pressure_kpa(xs)
    return fns.evaluate("flow_dx", p, xs) + fns.evaluate("flow_ddp", p, xs) * fns.spring_pressure_slope(xs)


@dataclass(frozen=True)
class Folds:
    """Folds of the equilibrium curve on the open branch: Q+_fold (the first local maximum of
    Q_eq, where the saddle stretch starts) and Q-_fold (the last local minimum, where it ends),
    SLPM, with their positions (mm) and pressures (kPa); None when Q_eq rises monotonically
    (no saddle stretch). ``plus_at_jump``: Q_eq falls right above x_open (rho > 0, Eq. 37), so
    its maximum is the jump of c_v at x_open itself (x+ = x_open, Q+ = Q-_reg) and no slope
    root marks it. ``q_reg_minus`` is Q_eq just above x_open, the lowest inflow with an open
    equilibrium (Eq. 38)."""

    q_plus_slpm: float | None
    x_plus_mm: float | None
    dp_plus_kpa: float | None
    q_minus_slpm: float | None
    x_minus_mm: float | None
    dp_minus_kpa: float | None
    q_reg_minus_slpm: float
    plus_at_jump: bool = False

    @property
    def coexistence(self) -> bool:
        """True when Q_eq(x) has a maximum and a minimum: some inflows have an equilibrium on
        each side of the saddle stretch besides the saddle (Sec. 4.2)."""
        return self.q_plus_slpm is not None

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return dict(self.__dict__, coexistence=self.coexistence)


def _key(valve: ValveParams) -> tuple:
    return tuple(value for _, value in bounds_fields(valve))


def folds(valve: ValveParams, n: int = 4001) -> Folds:
    """The folds of Q_eq(x) between x_open and the open curve's pressure minimum + h0, located
    to 1e-13 mm after a scan of ``n`` points (cached per valve, damping aside)."""
    return memo(_FOLDS, (_key(valve), n), lambda: _search_folds(valve, n))


_FOLDS: dict[tuple, Folds] = {}


def _search_folds(valve: ValveParams, n: int) -> Folds:
    lo = valve.x_open_mm + 1e-9 * max(1.0, abs(valve.x_open_mm))
    hi = spring_extrema(valve, ph.OPEN).x_min_mm + valve.h0_mm
    xs = np.linspace(lo, hi, n)
    sign = np.sign(_slopes(valve, xs))
    q_reg = equilibrium_flow(valve, valve.x_open_mm)  # open-side law at x_open: rho c_i sqrt(p_S)
    down = np.flatnonzero((sign[:-1] > 0) & (sign[1:] <= 0))  # local maximum of Q_eq
    up = np.flatnonzero((sign[:-1] < 0) & (sign[1:] >= 0))  # local minimum of Q_eq
    # Q_eq falling from x_open on: the maximum is the jump of c_v at x_open (rho > 0), a fold
    # that no root of the slope marks (with rho near 1 the interior maximum has moved into it)
    at_jump = bool(sign[0] < 0)
    if (len(down) == 0 and not at_jump) or len(up) == 0:
        return Folds(None, None, None, None, None, None, float(q_reg))
    fns = ValveFunctions(valve)

    def locate(i):
        xf = brentq(lambda xi: equilibrium_flow_slope(valve, xi), xs[i], xs[i + 1], xtol=1e-13)
        return float(equilibrium_flow(valve, xf)), float(xf), float(fns.spring_pressure_kpa(xf))

    if at_jump:
        qp, xp, pp = float(q_reg), float(valve.x_open_mm), float(fns.spring_pressure_kpa(lo))
    else:
        qp, xp, pp = locate(down[0])
    qm, xm, pm = locate(up[-1])
    return Folds(qp, xp, pp, qm, xm, pm, float(q_reg), at_jump)


def mode_bounds(valve: ValveParams) -> ModeBounds:
    """The positions (mm) that separate closed, regulation, the saddle stretch and fully open
    (module docstring): the folds of Eq. 19 (Sec. 4.2) and the pressure minimum (Sec. 4.1)."""
    fo = folds(valve)
    x_snap = max(spring_extrema(valve, ph.OPEN).x_min_mm, valve.x_open_mm)
    if fo.coexistence:
        assert fo.x_plus_mm is not None and fo.x_minus_mm is not None  # coexistence: both folds exist
        return ModeBounds(valve.x_open_mm, fo.x_plus_mm, fo.x_minus_mm, x_snap, True)
    return ModeBounds(valve.x_open_mm, x_snap, x_snap, x_snap, False)


def branch_at(valve: ValveParams, x_mm: float) -> str:
    """The stretch of the equilibrium curve at dome position ``x_mm`` (mm), by position alone:
    ``closed``, ``regulation``, ``saddle`` (dQ_eq/dx < 0: a saddle in the paper's circuit for
    every damping) or ``open`` (from the pressure minimum: stable for every damping). Whether a
    regulation point is stable depends on the damping: ``state_mode`` says."""
    return branch_in(mode_bounds(valve), x_mm)


def growing_and_decaying(eigenvalues, zero_rel: float = ZERO_EIGENVALUE_REL) -> tuple[int, int]:
    """How many eigenvalues (1/s) have a positive and how many a negative real part; those
    below ``zero_rel`` times the largest in size are zero and count as neither."""
    ev = [complex(e) for e in eigenvalues]
    scale = max((abs(e) for e in ev), default=0.0)
    moving = [e for e in ev if abs(e) > zero_rel * scale]
    return sum(e.real > 0 for e in moving), sum(e.real < 0 for e in moving)


def state_mode(valve: ValveParams, x_mm: float, eigenvalues) -> str:
    """The mode of a steady state with the valve's dome at ``x_mm`` (mm) and the Jacobian's
    ``eigenvalues`` (1/s; of the single valve, or of the whole circuit it sits in): ``closed``
    at or below x_open; an open state with a growing direction is a ``saddle`` (with a decaying
    one too) or ``unstable`` (none); a stable open state is ``regulation`` before the pressure
    minimum and ``open`` (fully open) from it. Zero eigenvalues (a line of steady states) are
    neutral."""
    if x_mm <= valve.x_open_mm:
        return CLOSED
    growing, decaying = growing_and_decaying(eigenvalues)
    if growing:
        return SADDLE if decaying else UNSTABLE
    return FULLY_OPEN if x_mm >= mode_bounds(valve).open_start_mm else REGULATION


def equilibrium_mode(valve: ValveParams, x_mm: float) -> str:
    """The stretch of the equilibrium curve at ``x_mm`` (mm): ``branch_at`` (kept for callers
    that name a position; the mode of a steady state is ``state_mode``)."""
    return branch_at(valve, x_mm)
