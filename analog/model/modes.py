"""Which mode a steady state belongs to: the one definition used by the analysis, the metrics
of a transient, the sweeps and the figures.

Every open steady state lies on the equilibrium curve x -> Q_eq(x) = c_v(x) sqrt(p_S(x))
(Eq. 19). The paper splits that curve at its folds (Sec. 4.2, Fig. 6): Q+_fold, the local
maximum of Q_eq, ends the regulation mode; Q-_fold, the local minimum, starts the fully open
state; between them dQ_eq/dx < 0, so det J < 0 and every equilibrium there is a saddle "for any
value of damping parameter b" (Eqs. 31-32). So, by the dome position x of a steady state:

- closed: x <= x_open (c_v = 0, Eq. 13);
- regulation: x_open < x <= x+_fold;
- saddle: x+_fold < x < x-_fold, not a mode (no transient settles on a saddle);
- fully open ("open"): x >= x-_fold.

Where Q_eq(x) is monotone (psi below psi_cusp) there are no folds, and "the regulation mode and
the fully open state cannot coexist" (Sec. 4.2); the paper then names no boundary but that of
Sec. 4.1: the fully open state is "a section starting at the local pressure minimum", x-_snap.
Stability is a separate question (Eqs. 25-35): a point of the regulation or open branch can be
unstable for some damping.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.optimize import brentq

from analog.model import physics as ph
from analog.model.numeric import ValveFunctions
from analog.model.params import ValveParams
from analog.model.spring import spring_extrema

CLOSED = "closed"
REGULATION = "regulation"
SADDLE = "saddle"
FULLY_OPEN = "open"
#: the branches of the equilibrium curve, by increasing x
BRANCHES = (CLOSED, REGULATION, SADDLE, FULLY_OPEN)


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
    """Folds of the equilibrium curve on the open branch: Q+_fold (local maximum of Q_eq,
    the upper end of regulation) and Q-_fold (local minimum, the lower end of the fully open
    state), SLPM, with their positions (mm) and pressures (kPa); None when Q_eq is monotone
    (no coexistence of regulation and fully open). ``q_reg_minus`` is Q_eq just above x_open,
    the lowest inflow with an open equilibrium (Eq. 38)."""

    q_plus_slpm: float | None
    x_plus_mm: float | None
    dp_plus_kpa: float | None
    q_minus_slpm: float | None
    x_minus_mm: float | None
    dp_minus_kpa: float | None
    q_reg_minus_slpm: float

    @property
    def coexistence(self) -> bool:
        """True when some inflows have both a regulation and a fully open equilibrium."""
        return self.q_plus_slpm is not None

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return dict(self.__dict__, coexistence=self.coexistence)


def _key(valve: ValveParams) -> tuple:
    # Eq. 19 has no damping: a sweep over b (or Q_in) reuses one search
    return tuple(getattr(valve, f.name) for f in fields(valve) if f.name != "damping")


def folds(valve: ValveParams, n: int = 4001) -> Folds:
    """The folds of Q_eq(x) between x_open and the open curve's pressure minimum + h0, located
    to 1e-13 mm after a scan of ``n`` points (cached per valve, damping aside)."""
    key = (_key(valve), n)
    if key not in _FOLDS:
        if len(_FOLDS) > 1024:
            _FOLDS.clear()
        _FOLDS[key] = _search_folds(valve, n)
    return _FOLDS[key]


_FOLDS: dict[tuple, Folds] = {}


def _search_folds(valve: ValveParams, n: int) -> Folds:
    lo = valve.x_open_mm + 1e-9 * max(1.0, abs(valve.x_open_mm))
    hi = spring_extrema(valve, ph.OPEN).x_min_mm + valve.h0_mm
    xs = np.linspace(lo, hi, n)
    sign = np.sign(_slopes(valve, xs))
    q_reg = equilibrium_flow(valve, valve.x_open_mm)   # open-side law at x_open: rho c_i sqrt(p_S)
    down = np.flatnonzero((sign[:-1] > 0) & (sign[1:] <= 0))   # local maximum of Q_eq
    up = np.flatnonzero((sign[:-1] < 0) & (sign[1:] >= 0))      # local minimum of Q_eq
    if len(down) == 0 or len(up) == 0:
        return Folds(None, None, None, None, None, None, float(q_reg))
    fns = ValveFunctions(valve)

    def locate(i):
        xf = brentq(lambda xi: equilibrium_flow_slope(valve, xi), xs[i], xs[i + 1], xtol=1e-13)
        return float(equilibrium_flow(valve, xf)), float(xf), float(fns.spring_pressure_kpa(xf))

    qp, xp, pp = locate(down[0])
    qm, xm, pm = locate(up[-1])
    return Folds(qp, xp, pp, qm, xm, pm, float(q_reg))


@dataclass(frozen=True)
class ModeBounds:
    """Where the modes lie along x (mm): closed up to ``x_open_mm``, regulation up to
    ``regulation_end_mm`` (x+_fold), saddles below ``open_start_mm`` (x-_fold), fully open from
    it. ``by_folds`` is False when Q_eq(x) has no folds; both ends are then the open curve's
    pressure minimum x-_snap (Sec. 4.1) and no saddle branch exists."""

    x_open_mm: float
    regulation_end_mm: float
    open_start_mm: float
    by_folds: bool

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return dict(self.__dict__)


def mode_bounds(valve: ValveParams) -> ModeBounds:
    """The positions (mm) that separate closed, regulation, saddle and fully open (module
    docstring): the folds of Eq. 19 (Sec. 4.2), or x-_snap when there are none."""
    fo = folds(valve)
    if fo.coexistence:
        return ModeBounds(valve.x_open_mm, fo.x_plus_mm, fo.x_minus_mm, True)
    x_snap = spring_extrema(valve, ph.OPEN).x_min_mm
    return ModeBounds(valve.x_open_mm, x_snap, x_snap, False)


def equilibrium_mode(valve: ValveParams, x_mm: float) -> str:
    """The branch of the equilibrium curve a steady state at dome position ``x_mm`` (mm) lies
    on: ``closed``, ``regulation``, ``saddle`` (between the folds: not a mode) or ``open``
    (the fully open state)."""
    b = mode_bounds(valve)
    if x_mm <= b.x_open_mm:
        return CLOSED
    if x_mm >= b.open_start_mm:
        return FULLY_OPEN
    return REGULATION if x_mm <= b.regulation_end_mm else SADDLE
