"""Limit cycles of Eqs. 14-15: shooting on a Poincare section, forward and backward in time.

Every periodic orbit of a planar system encloses an equilibrium. Through the chosen equilibrium
(x_eq, dp_eq) the four half-lines x = x_eq (dp above / below dp_eq) and dp = dp_eq (x right /
left of x_eq) are crossed by the flow in one direction only: on x = x_eq, dx/dt has the sign of
dp - p_S(x_eq) = dp - dp_eq; on dp = dp_eq, ddp/dt has the sign of c_v(x_eq) - c_v(x), and the
conductance grows with x (Eqs. 13, 37). So the flow turns clockwise in the (x, dp) plane and
the upper half-line {x = x_eq, dp > dp_eq} is a transversal Poincare section. The return map
P(dp) is integrated branch-wise (``trajectory.integrate``), which handles the jump of p_S and
c_v at x_open. Fixed points of P are the limit cycles; a cycle is stable when |P'| < 1.
Stable cycles are refined with the forward map, unstable ones with the backward map, on which
they attract (the paper integrates backward in time for the same reason, Sec. 5.2).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from analog.model.numeric import ValveFunctions
from analog.model.params import ParameterError, ValveSystem
from analog.analysis.equilibria import Equilibrium, equilibria, spring_extrema
from analog.analysis.trajectory import FlowSettings, Line, Path, integrate
from analog.model import physics as ph

#: Radius (in kPa and mm together) around an attracting equilibrium inside which a trajectory
#: counts as having converged to it: it then never returns to the section.
TARGET_RADIUS = 1e-6


@dataclass(frozen=True)
class ReturnPoint:
    """One evaluation of the return map: start and return on the section (kPa), return time
    (s) and how the trajectory ended (see ``trajectory.Path.stopped``)."""

    dp0_kpa: float
    dp1_kpa: float  # NaN when it did not return (went elsewhere, slid, or ran out of time)
    time_s: float
    stopped: str
    path: Path = field(repr=False, compare=False)


@dataclass(frozen=True)
class LimitCycle:
    """A periodic orbit: where it crosses the section (kPa, at x = x_section_mm), period (s),
    Floquet multiplier of the return map, stability, ranges of dp (kPa), x (mm) and
    Q_out (SLPM), and one period of the orbit (t s, dp kPa, x mm, q SLPM) from the section."""

    dp_section_kpa: float
    x_section_mm: float
    period_s: float
    multiplier: float
    stable: bool
    dp_min_kpa: float
    dp_max_kpa: float
    x_min_mm: float
    x_max_mm: float
    q_min_slpm: float
    q_max_slpm: float
    sliding: bool  # part of the orbit runs along x_open (the modified model's unstable cycles)
    t_s: np.ndarray = field(repr=False, compare=False)
    dp_kpa: np.ndarray = field(repr=False, compare=False)
    x_mm: np.ndarray = field(repr=False, compare=False)
    q_slpm: np.ndarray = field(repr=False, compare=False)

    def as_dict(self) -> dict:
        """JSON-safe summary (no arrays)."""
        return {
            k: getattr(self, k)
            for k in (
                "dp_section_kpa",
                "x_section_mm",
                "period_s",
                "multiplier",
                "stable",
                "dp_min_kpa",
                "dp_max_kpa",
                "x_min_mm",
                "x_max_mm",
                "q_min_slpm",
                "q_max_slpm",
                "sliding",
            )
        }


class Section:
    """The Poincare section {x = x_eq, dp > dp_eq} through one equilibrium, with its forward
    and backward return maps."""

    def __init__(self, system: ValveSystem, center: Equilibrium | None = None, settings: FlowSettings = FlowSettings()):
        eqs = equilibria(system)
        self.system = system
        self.settings = settings
        v = system.valve
        if center is None and not eqs:
            # No equilibrium (rho > 0 and Q_in below Q-_reg, Eq. 38): the cycles enclose the
            # grazing point of x_open, where the open-side spring pressure meets x_open. There
            # the conductance jumps from 0 to rho c_i > Q_in / sqrt(dp), so the half-lines
            # keep their crossing directions (see the module docstring).
            fns = ValveFunctions(v)
            x_c = v.x_open_mm + 1e-9 * max(1.0, abs(v.x_open_mm))
            f_open = fns.scalar(ph.OPEN)
            dp_c = f_open["spring_pressure"](0.0, x_c, *fns.args)
            if not f_open["flow"](dp_c, x_c, *fns.args) > system.q_in_slpm:  # no equilibrium: outflow wins there
                raise ParameterError(f"cycles: no equilibrium at Q_in = {system.q_in_slpm} SLPM to shoot around")
            self.center, self.x_mm, self.dp_eq, self.center_stable = None, x_c, float(dp_c), False
        else:
            self.center = center if center is not None else eqs[0]
            self.x_mm, self.dp_eq = self.center.x_mm, self.center.dp_kpa
            self.center_stable = self.center.stable
        fwd = [(e.dp_kpa, e.x_mm, TARGET_RADIUS) for e in eqs if e.stable]
        bwd = [(e.dp_kpa, e.x_mm, TARGET_RADIUS) for e in eqs if all(ev.real > 0 for ev in e.eigenvalues)]
        self._targets = {False: fwd, True: bwd}
        v = system.valve
        top = self.default_top_kpa()
        # far beyond any orbit of interest: the dome cannot pass -3 h0 or +6 h0 + x_shift
        self._box = (-top, 5 * top, -3 * v.h0_mm, 6 * v.h0_mm + v.x_shift_mm)
        d, xs = self.dp_eq, self.x_mm
        # forward: clockwise; right half-line down, lower up-crossing to the left, left half-line up,
        # upper half-line to the right. Backward: the same half-lines, counter-clockwise.
        self._lines = {
            False: [Line("dp", d, -1), Line("x", xs, -1), Line("dp", d, +1), Line("x", xs, +1)],
            True: [Line("dp", d, -1), Line("x", xs, +1), Line("dp", d, +1), Line("x", xs, -1)],
        }

    def ret(self, dp0_kpa: float, backward: bool = False) -> ReturnPoint:
        """Return map: from (dp0, x_eq) to the next crossing of the section (forward map P or,
        with ``backward``, its inverse). A trajectory that converges to the centre counts as
        returning to dp_eq (the limit of the map); one that converges elsewhere gives NaN."""
        path = integrate(
            self.system,
            dp0_kpa,
            self.x_mm,
            self._lines[backward],
            backward,
            self._targets[backward],
            self.settings,
            self._box,
        )
        if path.stopped == "lines":
            return ReturnPoint(dp0_kpa, path.end[0], float(path.t_s[-1]), path.stopped, path)
        if path.stopped == "target":
            dp_end, x_end = path.end
            near_center = (dp_end - self.dp_eq) ** 2 + (x_end - self.x_mm) ** 2 < 4 * TARGET_RADIUS**2
            return ReturnPoint(
                dp0_kpa, self.dp_eq if near_center else float("nan"), float(path.t_s[-1]), path.stopped, path
            )
        return ReturnPoint(dp0_kpa, float("nan"), float(path.t_s[-1]), path.stopped, path)

    def gap(self, dp0_kpa: float, backward: bool = False) -> float:
        """P(dp0) - dp0, kPa (positive: the orbit moves outward)."""
        return self.ret(dp0_kpa, backward).dp1_kpa - dp0_kpa

    def default_top_kpa(self) -> float:
        """Upper end of the section scan: twice the largest spring pressure on either branch,
        above which no orbit reaches (kPa)."""
        v = self.system.valve
        tops = [spring_extrema(v, ph.CLOSED).p_max_kpa]
        if v.piecewise:
            tops.append(spring_extrema(v, ph.OPEN).p_max_kpa)
        return 2.0 * max(max(tops), self.dp_eq)

    def cycle_at(self, dp_kpa: float, stable: bool, rel_step: float = 1e-4) -> LimitCycle:
        """Package the fixed point at ``dp_kpa``: one period of the orbit and its multiplier,
        from a central difference of the map on which it attracts (step rel_step*(dp - dp_eq))."""
        backward = not stable
        rp = self.ret(dp_kpa, backward)
        h = rel_step * (dp_kpa - self.dp_eq)
        slope = (self.ret(dp_kpa + h, backward).dp1_kpa - self.ret(dp_kpa - h, backward).dp1_kpa) / (2 * h)
        path = rp.path
        t, dp, x = path.t_s, path.dp_kpa, path.x_mm
        on_boundary = x == self.system.valve.x_open_mm
        sliding = bool(np.any(on_boundary[1:] & on_boundary[:-1] & (np.diff(t) > 0)))
        if stable:
            multiplier = slope
        else:
            # sliding collapses an interval of backward orbits onto one: P_b' = 0, so the
            # forward multiplier is infinite (forward orbits leave the band of x_open)
            multiplier = float("inf") if sliding or slope == 0 else 1.0 / slope
        if backward:  # present the orbit in forward time
            t, dp, x = t[-1] - t[::-1], dp[::-1], x[::-1]
        q = ValveFunctions(self.system.valve).flow_slpm(dp, x)
        return LimitCycle(
            float(dp_kpa),
            self.x_mm,
            float(rp.time_s),
            float(multiplier),
            bool(abs(multiplier) < 1),
            float(dp.min()),
            float(dp.max()),
            float(x.min()),
            float(x.max()),
            float(q.min()),
            float(q.max()),
            sliding,
            t,
            dp,
            x,
            q,
        )

    def scan(self, n: int = 60, top_kpa: float | None = None, lo_frac: float = 1e-4) -> list[ReturnPoint]:
        """Forward return map on n section points above dp_eq: a quarter spaced geometrically
        from lo_frac of the range (small cycles near a Hopf point), the rest evenly (large
        relaxation cycles lie close together near the fold)."""
        top = self.default_top_kpa() if top_kpa is None else top_kpa
        span = top - self.dp_eq
        n_geo = max(2, n // 4)
        offsets = np.unique(
            np.concatenate([span * np.geomspace(lo_frac, 0.05, n_geo), np.linspace(0.05 * span, span, n - n_geo)])
        )
        return [self.ret(self.dp_eq + o) for o in offsets]

    def fixed_point(self, dp0_kpa: float, backward: bool = False, max_returns: int = 60, tol_kpa: float = 1e-8):
        """Iterate the forward (or backward) map from dp0 until it settles.

        Returns ("cycle", dp*) when the returns converge to a fixed point, ("equilibrium",
        dp_eq) when the orbit falls onto the centre, ("none", nan) when it leaves, slides off
        or does not settle. Slow, geometric convergence (multipliers near 1, close to a Hopf
        point) is accelerated by secant steps on the gap P(d) - d; a secant step that lands
        outside the orbit's basin is discarded, and once the gap has taken both signs the
        fixed point is closed by a bracketed root search.
        """
        d, hist, fallback = dp0_kpa, [], None
        for _ in range(max_returns):
            rp = self.ret(d, backward)
            lost = rp.stopped == "target" or not np.isfinite(rp.dp1_kpa) or rp.dp1_kpa <= self.dp_eq
            if lost and fallback is not None:  # the secant step overshot: resume plain iteration
                d, fallback = fallback, None
                continue
            if lost:
                if rp.stopped == "target" or (np.isfinite(rp.dp1_kpa) and rp.dp1_kpa <= self.dp_eq):
                    return ("equilibrium", self.dp_eq)
                return ("none", float("nan"))
            g = rp.dp1_kpa - d
            if abs(g) < tol_kpa * max(1.0, d):
                return self._cycle_or_centre(rp.dp1_kpa)
            hist.append((d, g))
            pos = [h for h in hist if h[1] > 0]
            neg = [h for h in hist if h[1] < 0]
            if pos and neg:
                a = min(pos, key=lambda h: abs(h[1]))[0]
                b = min(neg, key=lambda h: abs(h[1]))[0]
                root = brentq(lambda z: self.gap(z, backward), min(a, b), max(a, b), xtol=1e-10, rtol=1e-12)
                return self._cycle_or_centre(float(root))
            d_next, fallback = rp.dp1_kpa, None
            if len(hist) >= 2 and abs(hist[-1][1]) > 0.3 * abs(hist[-2][1]):
                (d1, g1), (d2, g2) = hist[-2], hist[-1]
                if g2 != g1:
                    d_s = d2 - g2 * (d2 - d1) / (g2 - g1)
                    step = d_s - d2
                    if step * g2 > 0 and abs(step) <= 1000 * abs(g2) and d_s > self.dp_eq:
                        d_next, fallback = d_s, rp.dp1_kpa
            d = d_next
        return ("none", float("nan"))

    #: a fixed point of the return map this close to the centre (relative to max(1, dp_eq)) is the
    #: centre itself: an orbit spiralling into a stable focus returns ever closer to dp_eq, and
    #: its returns converge there, not on a cycle (a cycle beside a Hopf point is far wider:
    #: 3.3 kPa at 0.4 % from the initial model's b_H)
    CENTRE_REL = 1e-5

    def _cycle_or_centre(self, dp_kpa: float):
        if dp_kpa - self.dp_eq <= self.CENTRE_REL * max(1.0, abs(self.dp_eq)):
            return ("equilibrium", self.dp_eq)
        return ("cycle", dp_kpa)

    def attractor_from(self, dp0_kpa: float, max_returns: int = 60):
        """Where the forward orbit from (dp0, x_eq) settles: ("cycle", dp*), ("equilibrium",
        dp_eq) or ("none", nan); see ``fixed_point``."""
        return self.fixed_point(dp0_kpa, False, max_returns)


def _refine(section: Section, a: float, b: float, ga: float, gb: float, want_stable: bool) -> float | None:
    """Root of the map gap in [a, b]: the forward map for a stable cycle, the backward map
    (where an unstable cycle attracts) otherwise; None when the bracket does not hold."""
    if want_stable:
        return brentq(section.gap, a, b, xtol=1e-10, rtol=1e-12)
    fa, fb = section.gap(a, True), section.gap(b, True)
    if np.isfinite(fa) and np.isfinite(fb) and fa * fb < 0:
        return brentq(lambda d: section.gap(d, True), a, b, xtol=1e-10, rtol=1e-12)
    if np.isfinite(ga) and np.isfinite(gb) and ga * gb < 0:  # fall back on the forward map
        return brentq(section.gap, a, b, xtol=1e-10, rtol=1e-12)
    return None


def limit_cycles(
    system: ValveSystem,
    n: int = 60,
    settings: FlowSettings = FlowSettings(),
    center: Equilibrium | None = None,
    top_kpa: float | None = None,
) -> list[LimitCycle]:
    """All limit cycles around ``center`` (default: the lowest-x equilibrium) that cross the
    section between dp_eq and ``top_kpa``, found as sign changes of P(dp) - dp on an n-point
    scan, ordered from the inside out. A sign change from + to - (orbits move outward inside,
    inward outside) is a stable cycle; from - to + an unstable one."""
    section = Section(system, center, settings)
    points = section.scan(n, top_kpa)
    gaps = [p.dp1_kpa - p.dp0_kpa for p in points]
    cycles = []
    for (p, g), (q, h) in zip(zip(points, gaps), zip(points[1:], gaps[1:])):
        if not (np.isfinite(g) and np.isfinite(h)) or g * h >= 0:
            continue
        stable = g > 0 > h
        root = _refine(section, p.dp0_kpa, q.dp0_kpa, g, h, stable)
        if root is not None:
            cycles.append(section.cycle_at(root, stable))
    return cycles


def principal_cycles(
    system: ValveSystem, settings: FlowSettings = FlowSettings(), center: Equilibrium | None = None
) -> list[LimitCycle]:
    """The cycles that decide the modes, found by iteration instead of a scan (cheap enough
    for parameter sweeps): the outermost stable cycle (the forward orbit from the top of the
    section) and, when the centre attracts, the innermost unstable cycle around it (the
    backward orbit from just outside the centre), ordered from the inside out."""
    section = Section(system, center, settings)
    found = []
    kind, d = section.attractor_from(section.default_top_kpa())
    outer = section.cycle_at(d, True) if kind == "cycle" else None
    if outer is not None and section.center_stable:
        start = section.dp_eq + 1e-3 * (outer.dp_section_kpa - section.dp_eq)
        kind_u, d_u = section.fixed_point(start, backward=True)
        if kind_u == "cycle" and d_u < outer.dp_section_kpa * (1 - 1e-9):
            found.append(section.cycle_at(d_u, False))
    if outer is not None:
        found.append(outer)
    return found
