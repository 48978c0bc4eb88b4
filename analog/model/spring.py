"""The extremes of the spring curve p_S(x) (Eqs. 8-10, 36): the snap-through and snap-back
pressures that the modes and the metrics are defined by."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from analog.model import physics as ph
from analog.model.memo import memo
from analog.model.numeric import ValveFunctions
from analog.model.params import ParameterError, ValveParams


@dataclass(frozen=True)
class SpringExtrema:
    """Local maximum (snap-through, p+_snap) and minimum (snap-back, p-_snap) of the spring
    pressure on one branch: positions in mm, pressures in kPa."""

    x_max_mm: float
    p_max_kpa: float
    x_min_mm: float
    p_min_kpa: float


#: the fields the spring law depends on (Eqs. 7-10, 36): the cache key of ``spring_extrema``,
#: so that a sweep over damping, Q_in or the conductance reuses one search
SPRING_FIELDS = ("b0_mm", "h0_mm", "k_s", "k_r", "k_s_soft", "k_r_soft", "x_shift_mm")


def spring_extrema(valve: ValveParams, branch: str = ph.OPEN) -> SpringExtrema:
    """The extremes of the spring curve that governs ``branch`` (for the modified model the
    open branch is the soft, shifted curve), searched over x in [-h0, 4 h0 + x_shift]."""
    key = (valve.piecewise, branch) + tuple(getattr(valve, f) for f in SPRING_FIELDS)
    return memo(_CACHE, key, lambda: _search(valve, branch))


_CACHE: dict[tuple, SpringExtrema] = {}


def _search(valve: ValveParams, branch: str) -> SpringExtrema:
    fns = ValveFunctions(valve)
    shift = valve.x_shift_mm if (valve.piecewise and branch == ph.OPEN) else 0.0
    lo, hi = -valve.h0_mm + shift, 4 * valve.h0_mm + shift
    f = ValveFunctions(valve).scalar(branch)["spring_pressure"]
    args = fns.args
    xs = np.linspace(lo, hi, 4001)
    ps = np.array([f(0.0, xi, *args) for xi in xs])
    slope = np.diff(ps)
    i_max = np.flatnonzero((slope[:-1] > 0) & (slope[1:] <= 0))
    i_min = np.flatnonzero((slope[:-1] < 0) & (slope[1:] >= 0))
    if len(i_max) == 0 or len(i_min) == 0:
        raise ParameterError("spring: this spring curve has no snap-through (no local max/min)")

    def refine(i, sign):
        r = minimize_scalar(lambda xi: sign * f(0.0, xi, *args), bracket=(xs[i], xs[i + 1], xs[i + 2]))
        return float(r.x), float(f(0.0, r.x, *args))

    x_max, p_max = refine(i_max[0], -1.0)
    x_min, p_min = refine(i_min[0], +1.0)
    return SpringExtrema(x_max, p_max, x_min, p_min)
