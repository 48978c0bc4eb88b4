"""The modes against the inflow rate Q_in (Figs. 2B, 2C, 2F and 15B): the period and the
partial cycle times of the oscillation mode, the regulation and fully open pressures, and
where the oscillation ends.

The period is that of the stable limit cycle (``cycles.Section``: the forward orbit from the
top of the section settles on it), the partial times T_open/T_closed are the parts of that
period with x above/below x_open (Fig. 2F). The pressures are those of the equilibria on the
regulation and fully open branches of ``model.modes``. The end of the oscillation is found by
bisection on the existence of the stable cycle and compared with the Q- fold of Eq. 19, where
the fully open state appears; the approach to it gives the law of the period's growth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from analog.model import modes
from analog.model.modes import Folds, folds
from analog.model.params import ValveSystem
from analog.analysis.cycles import LimitCycle, Section
from analog.analysis.equilibria import equilibria
from analog.analysis.stability import stable_inflow_ranges
from analog.analysis.trajectory import FlowSettings


def stable_cycle(system: ValveSystem, settings: FlowSettings = FlowSettings()) -> LimitCycle | None:
    """The outermost stable limit cycle (the oscillation mode) at the system's Q_in, or None:
    the forward orbit from the top of the section, when it settles on a cycle."""
    section = Section(system, None, settings)
    kind, dp = section.attractor_from(section.default_top_kpa())
    return section.cycle_at(dp, True) if kind == "cycle" else None


def partial_times(cycle: LimitCycle, x_open_mm: float) -> tuple[float, float]:
    """(T_open, T_closed) of one period, s: the time with x above / at or below x_open
    (Fig. 2F). The orbit's points include its x_open crossings (located as events), so no
    step straddles x_open."""
    t, x = cycle.t_s, cycle.x_mm
    is_open = 0.5 * (x[1:] + x[:-1]) > x_open_mm
    dt = np.diff(t)
    return float(dt[is_open].sum()), float(dt[~is_open].sum())


@dataclass(frozen=True)
class InflowRow:
    """One inflow (SLPM): the oscillation mode's period, partial times (s) and Δp range (kPa),
    NaN without a stable cycle; the regulation and fully open equilibria's Δp (kPa) and
    stability, None where the branch has no equilibrium at this Q_in."""

    q_in_slpm: float
    period_s: float
    t_open_s: float
    t_closed_s: float
    cycle_dp_min_kpa: float
    cycle_dp_max_kpa: float
    dp_regulation_kpa: float | None
    regulation_stable: bool | None
    dp_open_kpa: float | None
    open_stable: bool | None

    @property
    def oscillation(self) -> bool:
        """True when a stable limit cycle exists at this inflow."""
        return math.isfinite(self.period_s)

    def as_dict(self) -> dict:
        """Plain dict for JSON (NaN stays NaN; the CLI writes it as null)."""
        return dict(self.__dict__, oscillation=self.oscillation)


def inflow_row(system: ValveSystem, settings: FlowSettings = FlowSettings()) -> InflowRow:
    """The row of ``InflowRow`` at the system's Q_in."""
    q = system.q_in_slpm
    nan = float("nan")
    period = t_open = t_closed = dp_lo = dp_hi = nan
    if q > 0:
        c = stable_cycle(system, settings)
        if c is not None:
            period, (t_open, t_closed) = c.period_s, partial_times(c, system.valve.x_open_mm)
            dp_lo, dp_hi = c.dp_min_kpa, c.dp_max_kpa
    eqs = equilibria(system) if q > 0 else []
    reg = next((e for e in eqs if e.branch == modes.REGULATION), None)
    opn = next((e for e in eqs if e.branch == modes.FULLY_OPEN), None)
    return InflowRow(
        q,
        period,
        t_open,
        t_closed,
        dp_lo,
        dp_hi,
        None if reg is None else reg.dp_kpa,
        None if reg is None else reg.stable,
        None if opn is None else opn.dp_kpa,
        None if opn is None else opn.stable,
    )


@dataclass(frozen=True)
class OscillationEnd:
    """Where the stable cycle ceases to exist as Q_in rises (SLPM, bracketed to
    ``resolution_slpm``), beside the Q- fold; the period at distances ``approach_slpm`` below
    the end (s) and its growth per unit of ln(1/distance) (s), against 1/λ_u (s) of the saddle
    at the end, which a cycle that ends on the saddle (a homoclinic orbit) has; the period at
    the Q- fold itself (s, NaN when no cycle exists there)."""

    q_end_slpm: float
    resolution_slpm: float
    q_minus_slpm: float | None
    approach_slpm: tuple[float, ...]
    approach_period_s: tuple[float, ...]
    log_slope_s: float
    saddle_lambda_u: float | None
    period_at_q_minus_s: float

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return dict(
            self.__dict__, approach_slpm=list(self.approach_slpm), approach_period_s=list(self.approach_period_s)
        )


def oscillation_end(
    system: ValveSystem,
    q_lo: float,
    q_hi: float,
    settings: FlowSettings = FlowSettings(),
    rel_tol: float = 1e-8,
    approach=(1e-2, 1e-3, 1e-4, 1e-5, 1e-6),
) -> OscillationEnd:
    """Bisect [q_lo, q_hi] (SLPM; a stable cycle at q_lo, none at q_hi) for the end of the
    oscillation to ``rel_tol``, then sample the period ``approach`` SLPM below it."""

    def at(q):
        return ValveSystem(system.valve, float(q), system.c0)

    if stable_cycle(at(q_lo), settings) is None or stable_cycle(at(q_hi), settings) is not None:
        raise ValueError(f"oscillation_end: need a stable cycle at {q_lo:g} SLPM and none at {q_hi:g}")
    while q_hi - q_lo > rel_tol * q_hi:
        mid = 0.5 * (q_lo + q_hi)
        if stable_cycle(at(mid), settings) is None:
            q_hi = mid
        else:
            q_lo = mid
    q_end = q_lo
    ds = tuple(d for d in approach if d > 2 * (q_hi - q_lo))
    periods = []
    for d in ds:
        c = stable_cycle(at(q_end - d), settings)
        periods.append(float("nan") if c is None else c.period_s)
    ok = [(math.log(1 / d), p) for d, p in zip(ds, periods) if math.isfinite(p)]
    fit = ok[-3:]
    slope = float(np.polyfit([u for u, _ in fit], [p for _, p in fit], 1)[0]) if len(ok) >= 2 else float("nan")
    saddles = [e for e in equilibria(at(q_end)) if e.branch == modes.SADDLE]
    lam = float(max(ev.real for ev in saddles[0].eigenvalues)) if saddles else None
    fo = folds(system.valve)
    t_fold = float("nan")
    if fo.coexistence and fo.q_minus_slpm is not None and fo.q_minus_slpm <= q_end:  # (set with coexistence)
        c = stable_cycle(at(fo.q_minus_slpm), settings)
        t_fold = float("nan") if c is None else c.period_s
    return OscillationEnd(float(q_end), float(q_hi - q_lo), fo.q_minus_slpm, ds, tuple(periods), slope, lam, t_fold)


@dataclass(frozen=True)
class InflowCurves:
    """The rows over a Q_in grid, the folds of Eq. 19, the inflow intervals (SLPM) where the
    regulation branch is stable at this damping (``stability.stable_inflow_ranges``), the
    shortest period (highest frequency) and its inflow (SLPM, refined between grid points),
    and the end of the oscillation."""

    rows: tuple[InflowRow, ...]
    folds: Folds
    regulation_stable_slpm: tuple[tuple[float, float], ...]
    q_fastest_slpm: float | None
    period_fastest_s: float | None
    end: OscillationEnd | None
    damping: float

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return {
            "damping": self.damping,
            "rows": [r.as_dict() for r in self.rows],
            "folds": self.folds.as_dict(),
            "regulation_stable_slpm": [list(r) for r in self.regulation_stable_slpm],
            "q_fastest_slpm": self.q_fastest_slpm,
            "period_fastest_s": self.period_fastest_s,
            "end": None if self.end is None else self.end.as_dict(),
        }


def inflow_curves(
    system: ValveSystem, q_values, settings: FlowSettings = FlowSettings(), refine: bool = True
) -> InflowCurves:
    """``InflowRow`` at each Q_in of ``q_values`` (SLPM, ascending) for the system's valve
    and damping; with ``refine``, the fastest oscillation (bounded minimisation of the period
    between the grid neighbours of the shortest one, to 1e-3 SLPM) and the end of the
    oscillation (``oscillation_end`` between the last grid inflow with a cycle and the next)."""
    qs = sorted(float(q) for q in q_values)
    rows = tuple(inflow_row(ValveSystem(system.valve, q, system.c0), settings) for q in qs)
    q_fast = t_fast = None
    end = None
    osc = [i for i, r in enumerate(rows) if r.oscillation]
    if osc:
        i = min(osc, key=lambda k: rows[k].period_s)
        q_fast, t_fast = rows[i].q_in_slpm, rows[i].period_s
        if refine and 0 < i < len(rows) - 1 and rows[i - 1].oscillation and rows[i + 1].oscillation:

            def period(q):
                c = stable_cycle(ValveSystem(system.valve, float(q), system.c0), settings)
                return math.inf if c is None else c.period_s

            r = minimize_scalar(
                period, bounds=(rows[i - 1].q_in_slpm, rows[i + 1].q_in_slpm), method="bounded", options={"xatol": 1e-3}
            )
            if r.fun < t_fast:
                q_fast, t_fast = float(r.x), float(r.fun)
        last = osc[-1]
        if refine and last + 1 < len(rows):
            end = oscillation_end(system, rows[last].q_in_slpm, rows[last + 1].q_in_slpm, settings)
    stable_reg = tuple((r.q_lo_slpm, r.q_hi_slpm) for r in stable_inflow_ranges(system))
    return InflowCurves(rows, folds(system.valve), stable_reg, q_fast, t_fast, end, system.valve.damping)
