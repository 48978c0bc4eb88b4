"""Nullclines (Eqs. 16-20) in the three projections of Fig. 5, and the folds of the
equilibrium curve (Q-_fold, Q+_fold of Fig. 6).

Every open equilibrium lies on the curve x -> (Q_eq(x), dp_eq(x)) = (c_v(x) sqrt(p_S(x)),
p_S(x)) (Eq. 19): the nullcline dx/dt = 0 mapped into the x-Q_out and Q_out-dp planes. Where
Q_eq(x) has a local maximum (Q+_fold) and a local minimum (Q-_fold), inflows between the two
have three equilibria: regulation and fully open coexist (Sec. 4.2). The folds live in
``analog.model.modes``, which defines the modes by them; they are re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from analog.model import physics as ph
from analog.model.numeric import ValveFunctions
from analog.model.params import ValveParams, ValveSystem
from analog.model.modes import Folds, equilibrium_flow, equilibrium_flow_slope, folds  # noqa: F401 -- part of this module's API
from analog.analysis.equilibria import spring_extrema


@dataclass(frozen=True)
class Nullclines:
    """Nullclines on a grid of x (mm). ``dp_x`` = p_S(x) is dx/dt = 0 (kPa, both branches);
    ``q_x`` = c_v(x) sqrt(p_S(x)) is the same nullcline in the x-Q_out plane (SLPM, Eq. 19);
    ``dp_q`` is dDelta p/dt = 0 for the system's Q_in: dp = (Q_in / c_v(x))^2 (Eq. 20, kPa;
    NaN where the valve is closed, where no steady flow exists)."""

    x_mm: np.ndarray
    dp_x_kpa: np.ndarray
    q_x_slpm: np.ndarray
    dp_q_kpa: np.ndarray
    q_in_slpm: float


def x_grid(valve: ValveParams, n: int = 2001, x_hi_mm: float | None = None) -> np.ndarray:
    """x from the rest position -h0 to beyond the open curve's pressure minimum (mm), with
    x_open itself and a point just above it included (the curves jump there)."""
    hi = x_hi_mm if x_hi_mm is not None else spring_extrema(valve, ph.OPEN).x_min_mm + 0.6 * valve.h0_mm
    xs = np.linspace(-valve.h0_mm, hi, n)
    eps = 1e-9 * max(1.0, abs(valve.x_open_mm))
    return np.unique(np.concatenate([xs, [valve.x_open_mm, valve.x_open_mm + eps]]))


def nullclines(system: ValveSystem, x_mm: np.ndarray | None = None) -> Nullclines:
    """Both nullclines of Eqs. 14-15 on ``x_mm`` (default ``x_grid``)."""
    v = system.valve
    x = x_grid(v) if x_mm is None else np.asarray(x_mm, float)
    fns = ValveFunctions(v)
    p_s = fns.spring_pressure_kpa(x)
    c_v = fns.conductance(x)
    q = fns.flow_slpm(p_s, x)  # the simulated orifice law, at dp = p_S
    dp_q = _pressure_for_flow(fns, system.q_in_slpm, x, c_v)
    return Nullclines(x, p_s, q, dp_q, system.q_in_slpm)


def _pressure_for_flow(fns: ValveFunctions, q_slpm: float, x: np.ndarray, c_v: np.ndarray) -> np.ndarray:
    """dp (kPa) with flow(dp, x) = q on the open branch (NaN where c_v = 0): the plain-root
    inverse (q/c_v)^2, polished by Newton steps on the regularised law that is simulated."""
    is_open = c_v > 0
    dp = np.full(x.shape, np.nan)
    xo = x[is_open]
    d = (q_slpm / c_v[is_open]) ** 2
    for _ in range(4):
        slope = fns.evaluate("flow_ddp", d, xo)
        d = d - (fns.flow_slpm(d, xo) - q_slpm) / np.where(slope > 0, slope, np.inf)
    dp[is_open] = d
    return dp
