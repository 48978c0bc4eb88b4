"""Periodic orbits of any circuit continued in one parameter, by shooting on the compiled kernel.

The residual is the shooting residual of ``analysis.shooting`` (a Poincaré section half-way up
one valve's open excursion as the phase condition): G(y0, T; λ) = [y(T; y0) − y0; y0[i] − level],
n + 1 equations in the n + 2 unknowns (y0, T, μ), traced by the same pseudo-arclength core as
the equilibria (``core.trace``). Its Jacobian in (y0, T) is [[M − I, f(y(T))], [e_i, 0]] with the
monodromy matrix M from forward differences of the flow map (``ShootingProblem``), and in λ a
forward difference of G in the kernel's constants; the kernel locates every x_open switching
(and, since the grazing fix, a crossing that enters and leaves inside one step), so the
saltation at each switching is inside M.

Tests along a branch of cycles, from the Floquet multipliers μ_i (the nontrivial ones: M's
eigenvalues without the one along the flow):

- ``LPC``: the parameter's component of the tangent (a fold of cycles: a multiplier at +1);
- ``PD``: ∏(μ_i + 1) (period doubling: a multiplier at −1);
- ``NS``: ∏_{i<j}(μ_i μ_j − 1) over the nontrivial multipliers (a complex pair on the unit
  circle: a torus; a real pair with product 1 is a neutral saddle cycle, not reported);
- ``GR:<valve>``: the signed distance x − x_open of the valve's turning point nearest to x_open
  over the period (grazing: the cycle touches x_open, and its sequence of switchings changes
  there). The turning points come from the kernel's steps (a parabola through the three points
  around each), so a grazing is located to the accuracy of that parabola, ~1e-9 mm at the
  shooting tolerances.

The modified model's unstable cycle slides along x_open (``analysis/cycles.py``): a forward
shooting cannot follow it (an infinite multiplier). A stable branch that ends in such a fold is
reported where it grazes x_open (GR), which is the fold in that model.

Units: states kPa and mm, T in s, λ in its field's units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from analog.analysis.continuation import core
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.floquet import is_torus, multiplier_tests, near, nontrivial_multipliers
from analog.analysis.continuation.problems import Axis
from analog.analysis.continuation.record import Branch
from analog.analysis.shooting import ShootingError, ShootingProblem
from analog.model.params import ParameterError


#: Forward-difference step of dG/dλ, relative to max(|λ|, 1e-3 of the range's scale).
PARAM_STEP_REL = 1e-6
#: A branch of cycles ends on a homoclinic orbit when, over STALL_POINTS points, the parameter
#: moves by less than STALL_PARAM of its range while the period grows by more than STALL_PERIOD
#: (the period diverges logarithmically there, so the continuation only crawls on).
STALL_POINTS = 20
STALL_PARAM = 2e-3
STALL_PERIOD = 0.02
#: A branch of cycles stops when the period grows past this many times its first value (the
#: cycle approaches a homoclinic orbit: the period diverges there).
MAX_PERIOD_GROWTH = 50.0


def turning_distance(t: np.ndarray, x: np.ndarray, x_open: float) -> float:
    """Signed x − x_open (mm) of the turning point of x(t) nearest to x_open, each turning
    point refined by the parabola through its step points; NaN when x has none."""
    best = math.nan
    for i in range(1, len(x) - 1):
        if (x[i] - x[i - 1]) * (x[i + 1] - x[i]) < 0:
            t0, t1, t2 = t[i - 1], t[i], t[i + 1]
            denom = (t0 - t1) * (t0 - t2) * (t1 - t2)
            if denom == 0:
                value = x[i]
            else:
                a = (t2 * (x[i] - x[i - 1]) + t1 * (x[i - 1] - x[i + 1]) + t0 * (x[i + 1] - x[i])) / denom
                b = (t2**2 * (x[i - 1] - x[i]) + t1**2 * (x[i + 1] - x[i - 1]) + t0**2 * (x[i] - x[i + 1])) / denom
                c = x[i] - a * t1**2 - b * t1
                value = c - b * b / (4 * a) if a != 0 else x[i]
            d = value - x_open
            if not math.isfinite(best) or abs(d) < abs(best):
                best = d
    return best


def approach_speeds(shooting: ShootingProblem, t: np.ndarray, y: np.ndarray, k: np.ndarray) -> dict[str, float | None]:
    """Per valve, the slowest |dx/dt| (mm/s) with which its dome reaches x_open over the period,
    on the side it comes from (the open branch's field at a closing, the closed one's at an
    opening), at the kernel's points on x_open; None when it does not cross. It falls to 0
    where a crossing becomes tangent to x_open: a grazing (in the modified model the closing
    reaches x_open at the open spring's pressure there, the edge of the sliding band)."""
    p = shooting.prepared
    module = p.module
    kk = module.derived(np.asarray(k, float))
    u = np.ascontiguousarray(p.uv[:, 0])
    out: dict[str, float | None] = {}
    rate = np.empty(shooting.n)
    for j, (v, i, xo) in enumerate(zip(shooting.valve_names, shooting.switch_index, shooting.x_open_mm)):
        speeds = []
        for m in range(1, y.shape[1]):
            if y[i, m] == xo and y[i, m - 1] != xo:
                came_open = y[i, m - 1] > xo
                code = shooting.branch_code(y[:, m - 1])
                code = code | (1 << j) if came_open else code & ~(1 << j)
                module.rhs(code, 0.0, np.ascontiguousarray(y[:, m]), u, kk, rate)
                speeds.append(abs(float(rate[i])))
        out[v] = min(speeds) if speeds else None
    return out


#: A branch that stops with a crossing this much slower than at its start is reported as ending
#: at a grazing (the crossing becomes tangent to x_open, where the cycle cannot be continued).
GRAZING_SLOWDOWN = 0.05


class CycleProblem:
    """Cycles in one parameter (see the module docstring) on ``family``'s first parameter."""

    def __init__(
        self,
        family: Family,
        axis: Axis,
        shooting: ShootingProblem,
        section,
        period_s: float,
        fixed: Sequence[float] = (),
    ):
        if family._x_open_param:
            raise ParameterError(
                "param: x_open moves the cycles' section and switching surface; continue cycles in another parameter"
            )
        self.family, self.axis, self.shooting, self.section = family, axis, shooting, section
        self.fixed = list(fixed)
        self.n = family.n
        self.residual_tol = 1e-8
        # the flow map is reproducible to ~1e-11 times a cycle's sensitivity (``shooting.NEWTON_TOL``)
        self.step_tol = 1e-9
        # a unit of arclength: 1 kPa or mm of a state, 5 % of the first period, 1/50 of the range
        self.scale = np.concatenate([np.ones(self.n), [0.05 * period_s], [axis.scale]])
        self._cache: tuple | None = None

    def k(self, u: np.ndarray, dmu: float = 0.0) -> np.ndarray:
        """The kernel's constants at u's parameter (shifted by dmu in its coordinate)."""
        return np.array(self.family.k([self.axis.value(float(u[-1]) + dmu)] + self.fixed), float)

    def _both(self, u: np.ndarray):
        if self._cache is not None and np.array_equal(self._cache[0], u):
            return self._cache[1], self._cache[2]
        y0, T = u[: self.n], float(u[self.n])
        try:
            if not T > 0:
                raise ShootingError("the period is not positive")
            g, j = self.shooting.residual_jacobian(y0, T, self.section, self.k(u))
            dmu = PARAM_STEP_REL * max(abs(float(u[-1])), self.axis.scale * 1e-3)
            g2 = self.shooting.residual(y0, T, self.section, self.k(u, dmu))
            jac = np.hstack([j, ((g2 - g) / dmu)[:, None]])
        except ShootingError:
            g, jac = np.full(self.n + 1, math.nan), np.full((self.n + 1, self.n + 2), math.nan)
        self._cache = (u.copy(), g, jac)
        return g, jac

    def residual(self, u: np.ndarray) -> np.ndarray:
        return self._both(u)[0]

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        return self._both(u)[1]

    def multipliers(self, u: np.ndarray) -> np.ndarray:
        """The nontrivial Floquet multipliers at u (from the Jacobian's forward differences)."""
        _, jac = self._both(u)
        if not np.all(np.isfinite(jac)):
            return np.full(self.n - 1, np.nan)
        m = jac[: self.n, : self.n] + np.eye(self.n)
        y0 = u[: self.n]
        return nontrivial_multipliers(m, self.shooting.field(y0, self.k(u)), self.shooting.scale(y0))

    def orbit(self, u: np.ndarray):
        """(t, y) of one period from u's section point."""
        return self.shooting.run(u[: self.n], float(u[self.n]), self.k(u))

    def tests(self, u: np.ndarray, tangent: np.ndarray) -> dict[str, float]:
        mu = self.multipliers(u)
        out = {"LPC": float(tangent[-1]), **multiplier_tests(mu)}
        try:
            t, y = self.orbit(u)
            for v, k, xo in zip(
                self.family.valve_names,
                self.family.switch_index,
                self.family.x_open([self.axis.value(float(u[-1]))] + self.fixed),
            ):
                out[f"GR:{v}"] = turning_distance(t, y[k], xo)
        except ShootingError:
            pass
        out.update(self.axis.range_tests(float(u[-1])))
        return out


def _ends_at(problem: CycleProblem):
    def ends(loc: core.Located) -> str | None:
        if loc.test.startswith("end:"):
            return "reached the end of the range"
        if loc.test.startswith("GR:"):
            return f"grazing: the cycle touches {loc.test[3:]}'s x_open (its sequence of switchings changes here)"
        if loc.test == "LPC" and not near(problem.multipliers(loc.point.u), 1.0):
            return (
                "the branch turns with no Floquet multiplier near +1: not a smooth fold; the flow map is not "
                "smooth here (a change of the switching sequence), and the branch ends at the turn"
            )
        return None

    return ends


def _point(problem: CycleProblem, u: np.ndarray, label: str) -> dict:
    mu = problem.multipliers(u)
    rec: dict[str, Any] = {
        label: problem.axis.value(float(u[-1])),
        "period_s": float(u[problem.n]),
        "state": dict(zip(problem.family.state_names, (float(v) for v in u[: problem.n]))),
        "multipliers": [[float(z.real), float(z.imag)] for z in sorted(mu, key=lambda z: -abs(z))],
        "stable": bool(np.all(np.isfinite(mu)) and np.all(np.abs(mu) < 1)),
    }
    try:
        t, y = problem.orbit(u)
        nodes = [i for i, name in enumerate(problem.family.state_names) if name.startswith("p(")]
        rec["range"] = {problem.family.state_names[i]: [float(y[i].min()), float(y[i].max())] for i in nodes}
        valves = list(
            zip(
                problem.family.valve_names,
                problem.family.switch_index,
                problem.family.x_open([rec[label]] + problem.fixed),
            )
        )
        rec["openings"] = {v: int(np.sum((y[k][1:] > xo) & (y[k][:-1] <= xo))) for v, k, xo in valves}
        rec["approach_speed_mm_s"] = approach_speeds(problem.shooting, t, y, problem.k(u))
    except ShootingError:
        pass
    return rec


def trace_cycle(
    family: Family, axis: Axis, orbit, settings: core.Settings, fixed: Sequence[float] = (), direction: float = 1.0
) -> Branch:
    """The branch of cycles through ``orbit`` (a ``shooting.PeriodicOrbit`` at the parameter's
    start value) over ``axis``, as a Branch record (kind ``cycle``)."""
    shooting = ShootingProblem(family.circuit, t_inputs_s=family.t_s)
    section = shooting.section(orbit.section.valve, orbit.section.level_mm)
    problem = CycleProblem(family, axis, shooting, section, orbit.period_s, fixed)
    y0 = np.array([orbit.state[n] for n in family.state_names], float)
    u0 = np.concatenate([y0, [orbit.period_s], [axis.mu(family.start[0])]])
    t0 = core.newton(problem, u0)
    if t0 is None:
        return Branch(
            "cycle",
            axis.label,
            status="stopped",
            message="the first cycle did not converge under the continuation's corrector",
        )
    period0 = float(t0[problem.n])
    dvec = np.zeros(len(t0))
    dvec[-1] = direction

    history: list[core.Point] = []

    def stop(p: core.Point) -> str | None:
        history.append(p)
        if p.u[problem.n] > MAX_PERIOD_GROWTH * period0:
            return f"the period grew past {MAX_PERIOD_GROWTH:g} times its first value (a homoclinic orbit?)"
        if len(history) > STALL_POINTS:
            old = history[-1 - STALL_POINTS]
            moved = abs(axis.value(float(p.u[-1])) - axis.value(float(old.u[-1])))
            grew = p.u[problem.n] / old.u[problem.n] - 1
            if moved < STALL_PARAM * (axis.hi - axis.lo) and grew > STALL_PERIOD:
                return (
                    f"the period grows without bound ({old.u[problem.n]:.4g} to {p.u[problem.n]:.4g} s over the "
                    f"last {STALL_POINTS} points) while {axis.label} stalls at {axis.value(float(p.u[-1])):.6g}: "
                    "the cycle approaches a homoclinic orbit (a saddle's loop), where it ends"
                )
        if any(v < 0 for k, v in p.tests.items() if k.startswith("end:")):
            return "reached the end of the range"
        return None

    tr = core.trace(problem, t0, dvec, settings, stop=stop, located=_ends_at(problem))
    br = Branch("cycle", axis.label, status=tr.status, message=tr.message)
    br.points = [_point(problem, p.u, axis.label) for p in tr.points]
    for loc in tr.special:
        name = loc.test
        if name.startswith("end:"):
            continue
        rec = _point(problem, loc.point.u, axis.label)
        if name.startswith("GR:"):
            rec.update(type="GR", valve=name[3:])
        elif name == "LPC":
            if not near(problem.multipliers(loc.point.u), 1.0):
                continue  # not a fold: the branch ends here and its message says why
            rec.update(type="LPC")
        elif name == "PD":
            rec.update(type="PD")
        elif name == "NS":
            mu = problem.multipliers(loc.point.u)
            if not is_torus(mu):
                continue  # a real pair of product 1: a neutral saddle cycle, no bifurcation
            rec.update(type="NS")
        else:
            continue
        br.special.append(rec)
    if tr.status == "stopped" and len(br.points) > 1:
        first, last = br.points[0].get("approach_speed_mm_s", {}), br.points[-1].get("approach_speed_mm_s", {})
        slow = [v for v in last if last[v] is not None and first.get(v) and last[v] < GRAZING_SLOWDOWN * first[v]]
        if slow:
            rec = dict(br.points[-1], type="GR", valve=slow[0], located="at the last converged point")
            br.special.append(rec)
            br.status = "ended"
            br.message = (
                f"grazing: {slow[0]}'s dome reaches x_open at {last[slow[0]]:.3g} mm/s (from "
                f"{first[slow[0]]:.3g} at the start): the crossing turns tangent and the cycle ends at "
                f"{axis.label} = {br.points[-1][axis.label]:.7g} (to the corrector's smallest step)"
            )
    return br
