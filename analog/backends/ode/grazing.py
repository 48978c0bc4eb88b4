"""Grazing crossings of x_open on a scipy step's dense output.

An event function g = x - x_open that has the same sign at both ends of an accepted step can
still cross zero inside it: near a fold of limit cycles the orbit touches x_open and leaves
again within one step, and a sign test at step ends (``solve_ivp``'s, Hairer's) misses it.
Here such a step is searched on its dense output: the interpolant is sampled, each sampled
maximum of direction * g is refined by bounded minimisation (Brent) between its neighbours,
and the first one that reaches zero brackets the first crossing, located by brentq with
``solve_ivp``'s event tolerances. A cheap test skips every step that cannot reach x_open:
from both step ends the distance to x_open exceeds ``GRAZE_REACH`` times the step times the
larger end slope (for a parabola touching zero inside the step the nearer end is at most half
of h |slope| away; the factor leaves room for the higher terms).

Used by the transients' segment loop (``integrate``) and the analysis integrator
(``analysis/trajectory``); the compiled kernel does the same on its polynomial interpolants
(``backends/compiled/kernel._graze``).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, minimize_scalar

#: a step is searched when min(|g0|, |g1|) <= GRAZE_REACH * h * max(|g0'|, |g1'|) (mm)
GRAZE_REACH = 2.0
#: interior samples of the dense output per searched step
GRAZE_SAMPLES = 8
#: brentq tolerance of ``solve_ivp``'s event location, s
EVENT_XTOL = 4 * np.finfo(float).eps


def may_graze(g0: float, g1: float, s0: float, s1: float, h_s: float, direction: float) -> bool:
    """True when a step of length h_s (s) whose event function g (mm) goes from g0 to g1 with
    slopes s0, s1 (mm/s), both ends on the side before the crossing (direction * g < 0), could
    reach zero inside it (see the module docstring)."""
    if not (direction * g0 < 0.0 and direction * g1 < 0.0):
        return False
    return min(abs(g0), abs(g1)) <= GRAZE_REACH * h_s * max(abs(s0), abs(s1))


def grazing_time(sol, t0: float, t1: float, k: int, level: float, direction: float) -> float | None:
    """The first time in (t0, t1) (s) where component k of the step's dense output ``sol``
    reaches ``level`` (mm) coming from the side direction * (y_k - level) < 0, or None. The
    interpolant's own values at both ends must lie on that side (a polynomial that starts or
    ends past the level disagrees with the step's end points there, within round-off: the
    ordinary sign test at the step ends decides such a step)."""
    ts = np.linspace(t0, t1, GRAZE_SAMPLES + 2)
    hs = direction * (np.asarray(sol(ts))[k] - level)  # >= 0: crossed
    if not (hs[0] < 0.0 and hs[-1] < 0.0):
        return None

    def g(tt):
        return float(sol(tt)[k]) - level

    crossed = np.flatnonzero(hs >= 0.0)
    if crossed.size:  # a sample past the level: the crossing lies before it
        i = int(crossed[0])
        return brentq(g, ts[i - 1], ts[i], xtol=EVENT_XTOL, rtol=EVENT_XTOL)
    last = len(ts) - 1
    for i in range(len(ts)):
        if (i > 0 and hs[i] < hs[i - 1]) or (i < last and hs[i] < hs[i + 1]):
            continue  # not a sampled maximum of direction * g
        a, b = ts[max(i - 1, 0)], ts[min(i + 1, last)]
        best = minimize_scalar(
            lambda tt: -direction * g(tt),
            bounds=(a, b),
            method="bounded",
            options={"xatol": 1e-12 * max(t1 - t0, 1e-300)},
        )
        if -best.fun >= 0.0:
            return brentq(g, a, float(best.x), xtol=EVENT_XTOL, rtol=EVENT_XTOL)
    return None
