"""Branches of cycles born at Hopf points, stable and unstable, continued by shooting on the
Hopf equilibrium's branch combination.

A transient finds only stable cycles; a subcritical Hopf point gives an unstable one. As in
AUTO-07p, MatCont (``init_H_LC``) and BifurcationKit.jl (``guess_from_hopf``), a branch of
cycles starts at the Hopf point from its critical eigenvector: with A q = iω q (|q| = 1, q's
phase turned so that Re q ⊥ Im q) and the first Lyapunov coefficient l1 (``lyapunov.py``: the
normal form ż = (α(μ) + iω) z + ω l1 z|z|²), the cycle near the Hopf is

    y(t) ≈ y_H + 2 r Re(q e^{iωt}),   T ≈ 2π/ω,   r² = −α(μ) / (ω l1).

The first cycle is solved at a small fixed amplitude (``SEED_AMPLITUDE``: the Newton iteration
finds its parameter and period, so the normal form is only the guess; a fixed amplitude also
keeps Newton off the equilibrium, which solves the cycle's equations with any period).

Near a Hopf point the cycle is small and does not reach x_open, so it lives on one smooth
field, the equilibrium's branch combination. The residual is a multiple-shooting problem on
that field (``SHOOTING_SEGMENTS`` equal pieces of the period, starting at y_1 .. y_m) with a
Poincaré section through y_H normal to Im q (the flow crosses it along −Im q at the seed):

    φ(T/m; y_i) − y_{i+1} = 0 (cyclically),   Im q · (y_1 − y_H) = 0

in the unknowns (y_1 .. y_m, T, μ); φ and its derivatives in y_i, T and μ come from the
variational equations with the family's exact Jacobian (``hybrid``'s segment flow: DOP853 at
rtol 1e-10, compiled), so the monodromy matrix, the product of the pieces' Φ, is exact to the
integration and the multipliers give the stability. Tests along the branch: ``LPC``, ``PD``,
``NS`` as on every branch of cycles (a fold or a period doubling reported only with its
multiplier near +1 or −1), and ``GR:<valve>``: the margin by which the cycle keeps each valve on its side of x_open (its
turning point nearest x_open, refined on the dense output). Where that margin reaches 0 the
cycle grazes x_open: the circuit's cycle starts crossing it there (its switching sequence
changes) and this branch, on a fixed field, ends at the GR.

Units: states kPa and mm, T in s, μ the parameter's coordinate (``problems.Axis``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from analog.analysis.continuation import core
from analog.analysis.continuation.cycles import STALL_PARAM, STALL_PERIOD, STALL_POINTS
from analog.analysis.continuation.floquet import is_torus, multiplier_tests, near, nontrivial_multipliers
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.hybrid import Segment, SegmentError, segment_flow
from analog.analysis.continuation.lyapunov import first_lyapunov, hopf_pair
from analog.analysis.continuation.problems import Axis, EquilibriumProblem
from analog.analysis.continuation.record import Branch
from analog.model import physics as ph

#: The seed cycle's amplitude: the largest excursion of a state from y_H (kPa or mm).
SEED_AMPLITUDE = 1e-3
#: A branch ends when its cycle shrinks back below this fraction of the seed's amplitude (it
#: has reached an equilibrium again: another Hopf point).
SHRUNK = 0.5
#: Samples of the dense output per period for the margins to x_open (refined by Brent's method
#: around the nearest sample).
MARGIN_SAMPLES = 400
#: A branch ends on a homoclinic orbit when its period passes MAX_PERIOD_GROWTH times its value
#: at the Hopf point, or when, past HOMOCLINIC_PERIOD times that value, it grows while the
#: parameter stalls (``cycles.STALL_POINTS``, the rule of the other branches of cycles). The
#: floor keeps the rule off the start of a branch whose cycle grows over a tiny stretch of the
#: parameter (a subcritical Hopf with large l1: the whole branch may lie within 1e-3 of the range).
MAX_PERIOD_GROWTH = 50.0
HOMOCLINIC_PERIOD = 1.5
#: ... and only when the cycle passes a saddle closer than this fraction of its amplitude.
HOMOCLINIC_GAP = 0.01
#: Pieces of the period in the multiple shooting: an unstable cycle's flow map amplifies the
#: integration's noise by its multiplier (up to 1e47 on the modified model's regulation cycle
#: near its homoclinic end), each piece's only by the m-th root of it: with 4 pieces that branch
#: crawled to a stop at 1e10, with 16 it reaches its homoclinic orbit.
SHOOTING_SEGMENTS = 16
#: A branch stops when its last STALL_POINTS steps together are shorter than this (scaled
#: arclength; a step is at least ``Settings.h_min`` and usually ~0.1-1): the corrector only
#: crawls on, as it does on the modified model's regulation cycle at b = 5, whose multiplier
#: passes 1e40.
CRAWL = 1e-3
#: The most points of one branch (fewer than ``Settings.max_points`` allows): a cycle that the
#: continuation can follow reaches its end in far fewer (27 to 122 on the single valve's Hopf
#: points), and each point of a stiff unstable cycle costs about a second.
MAX_POINTS = 400
#: ... and when over STALL_POINTS points the parameter moves less than CRAWL_PARAM of its range
#: and the period less than CRAWL_PERIOD of itself (the modified model's regulation cycle at
#: b = 5 sat at Q_in = 31.61398 to 1e-10 for 300 points, its period creeping by 2e-4 in 20).
CRAWL_PARAM = 1e-8
CRAWL_PERIOD = 1e-3


CRAWLS = "the corrector crawls"


class HopfCycle:
    """Cycles on one branch combination (see the module docstring), by multiple shooting over
    ``SHOOTING_SEGMENTS`` equal pieces of the period: u = [y_1, ..., y_m, T, μ], piece i runs
    from y_i for T/m and must end at y_{i+1} (cyclically); the section holds y_1."""

    def __init__(
        self,
        family: Family,
        branches: Sequence[str],
        axis: Axis,
        fixed: Sequence[float],
        point: np.ndarray,
        normal: np.ndarray,
        period_s: float,
        pieces: int | None = None,
    ):
        self.family, self.branches, self.axis, self.fixed = family, tuple(branches), axis, list(fixed)
        self.point, self.normal = np.asarray(point, float), np.asarray(normal, float)
        self.n = family.n
        self.m = SHOOTING_SEGMENTS if pieces is None else int(pieces)
        self.segment = Segment(self.branches, 0)
        self.residual_tol = 1e-8
        self.step_tol = 1e-10
        # a unit of arclength: 1 kPa or mm of a state, 5 % of the period at the Hopf, 1/50 of the range
        self.scale = np.concatenate([np.ones(self.n * self.m), [0.05 * period_s], [axis.scale]])
        self._cache: tuple | None = None

    def params(self, u: np.ndarray) -> list[float]:
        """The family's parameters at u (the traced one from u's tail, the rest fixed)."""
        return [self.axis.value(float(u[-1]))] + self.fixed

    def period(self, u: np.ndarray) -> float:
        """The cycle's period T (s)."""
        return float(u[self.n * self.m])

    def start(self, u: np.ndarray) -> np.ndarray:
        """y_1, the cycle's point on the section (kPa, mm)."""
        return u[: self.n]

    def unknowns(self, y1: np.ndarray, period_s: float, mu: float) -> np.ndarray:
        """u for the cycle through y1 with period ``period_s`` at coordinate ``mu``: the other
        pieces' starts from integrating the field (a guess for Newton)."""
        ys = [np.asarray(y1, float)]
        for _ in range(self.m - 1):
            end, _, _, _ = segment_flow(
                self.family, self.segment, ys[-1], period_s / self.m, self.params(np.array([mu])), [1.0]
            )
            ys.append(end)
        return np.concatenate([*ys, [period_s], [mu]])

    def _evaluate(self, u: np.ndarray):
        if self._cache is not None and np.array_equal(self._cache[0], u):
            return self._cache[1:]
        n, m = self.n, self.m
        T = self.period(u)
        params = self.params(u)
        size = n * m + 2
        phis: list | None
        sols: list | None
        try:
            if not T > 0:
                raise SegmentError("the period is not positive")
            g, jac, phi_list, sol_list = np.empty(size - 1), np.zeros((size - 1, size)), [], []
            for i in range(m):
                j = (i + 1) % m
                y = u[i * n : (i + 1) * n]
                end, phi, s, sol = segment_flow(
                    self.family, self.segment, y, T / m, params, [self.axis.dvalue(float(u[-1]))], dense=True
                )
                r = slice(i * n, (i + 1) * n)
                g[r] = end - u[j * n : (j + 1) * n]
                jac[r, i * n : (i + 1) * n] = phi
                jac[r, j * n : (j + 1) * n] -= np.eye(n)
                jac[r, n * m] = self.family.rates(self.branches, end, params) / m
                jac[r, -1] = s[:, 0]
                phi_list.append(phi)
                sol_list.append(sol)
            g[-1] = float(np.dot(self.normal, u[:n] - self.point))
            jac[-1, :n] = self.normal
            phis, sols = phi_list, sol_list
        except SegmentError:
            g, jac, phis, sols = np.full(size - 1, math.nan), np.full((size - 1, size), math.nan), None, None
        self._cache = (u.copy(), g, jac, phis, sols)
        return g, jac, phis, sols

    def residual(self, u: np.ndarray) -> np.ndarray:
        return self._evaluate(u)[0]

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        return self._evaluate(u)[1]

    def monodromy(self, u: np.ndarray) -> np.ndarray:
        """The monodromy matrix from y_1: the product of the pieces' Φ (exact: the variational
        equations)."""
        phis = self._evaluate(u)[2]
        if phis is None:
            return np.full((self.n, self.n), math.nan)
        out = np.eye(self.n)
        for phi in phis:
            out = phi @ out
        return out

    def multipliers(self, u: np.ndarray) -> np.ndarray:
        """The nontrivial Floquet multipliers (the one along the flow removed)."""
        m = self.monodromy(u)
        if not np.all(np.isfinite(m)):
            return np.full(self.n - 1, np.nan)
        flow = self.family.rates(self.branches, self.start(u), self.params(u))
        return nontrivial_multipliers(m, flow, np.ones(self.n))

    def _sample(self, u: np.ndarray, samples: int):
        """(t, y, piece, local t) on ``samples`` points over the period; None if it failed."""
        sols = self._evaluate(u)[3]
        if sols is None:
            return None
        T = self.period(u)
        t = np.linspace(0.0, T, samples)
        piece = np.minimum((t / (T / self.m)).astype(int), self.m - 1)
        local = t - piece * (T / self.m)
        y = np.empty((self.n, samples))
        for i, sol in enumerate(sols):
            sel = piece == i
            if np.any(sel):
                y[:, sel] = np.asarray(sol.sol(local[sel])).reshape(-1, int(np.sum(sel)))[: self.n]
        return t, y, piece, local

    def orbit(self, u: np.ndarray, samples: int = MARGIN_SAMPLES) -> tuple[np.ndarray, np.ndarray] | None:
        """(t, y) of one period from y_1 on ``samples`` points of the dense output; None if it failed."""
        out = self._sample(u, samples)
        return None if out is None else (out[0], out[1])

    def margins(self, u: np.ndarray) -> dict[str, float]:
        """Per valve, the margin (mm) by which the cycle keeps the dome on its branch's side of
        x_open: x − x_open at the lowest turning point of an open valve, x_open − x at the
        highest of a closed one (refined by Brent's method on the dense output); negative
        past a grazing."""
        from scipy.optimize import minimize_scalar

        sampled = self._sample(u, MARGIN_SAMPLES)
        if sampled is None:
            return {v: math.nan for v in self.family.valve_names}
        t, ys, _, _ = sampled
        sols = self._evaluate(u)[3]
        T, m = self.period(u), self.m
        out: dict[str, float] = {}
        for v, (branch, k, xo) in enumerate(
            zip(self.branches, self.family.switch_index, self.family.x_open(self.params(u)))
        ):
            sign = 1.0 if branch == ph.OPEN else -1.0

            def margin(s: float, k: int = k, xo: float = xo, sign: float = sign) -> float:
                s = min(max(s, 0.0), T)
                i = min(int(s / (T / m)), m - 1)
                return sign * (float(sols[i].sol(s - i * (T / m))[k]) - xo)

            gap = sign * (ys[k] - xo)
            i = int(np.argmin(gap))
            lo, hi = t[max(i - 1, 0)], t[min(i + 1, len(t) - 1)]
            best = float(gap[i])
            if hi > lo:
                res = minimize_scalar(margin, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * T})
                best = min(best, float(res.fun))
            out[self.family.valve_names[v]] = best
        return out

    def amplitude(self, u: np.ndarray) -> float:
        """The cycle's largest half-range over the states (kPa or mm)."""
        o = self.orbit(u)
        return math.nan if o is None else float(np.max((o[1].max(axis=1) - o[1].min(axis=1)) / 2))

    def tests(self, u: np.ndarray, tangent: np.ndarray) -> dict[str, float]:
        mu = self.multipliers(u)
        out = {"LPC": float(tangent[-1]), **multiplier_tests(mu)}
        out.update({f"GR:{v}": m for v, m in self.margins(u).items()})
        out.update(self.axis.range_tests(float(u[-1])))
        return out


def nearest_saddle(problem: EquilibriumProblem, cycle: HopfCycle, u: np.ndarray) -> tuple[np.ndarray, float] | None:
    """(state, distance) of the saddle equilibrium that the cycle at u passes closest to: the
    equilibrium of the combination found by Newton from the cycle's slowest point, and the
    cycle's closest approach to it (kPa and mm, Euclidean); None when that equilibrium is not
    a saddle (real eigenvalues of both signs)."""
    o = cycle.orbit(u)
    if o is None:
        return None
    params = cycle.params(u)
    speeds = np.array([np.linalg.norm(cycle.family.rates(cycle.branches, y, params)) for y in o[1].T])
    # Newton from the slowest points of each slow stretch (local minima of the speed)
    slow = [i for i in range(len(speeds)) if speeds[i] <= speeds[i - 1] and speeds[i] <= speeds[(i + 1) % len(speeds)]]
    best = None
    for i in sorted(slow, key=lambda i: speeds[i])[:5]:
        v = core.newton(problem, np.append(o[1][:, i], u[-1]))
        if v is None:
            continue
        ev = problem.eigenvalues(v)
        if not (np.all(np.abs(ev.imag) < 1e-12) and ev.real.min() < 0 < ev.real.max()):
            continue
        d = float(np.min(np.linalg.norm(o[1] - v[: problem.n, None], axis=0)))
        if best is None or d < best[1]:
            best = (v[: problem.n], d)
    return best


def _stable(mu: np.ndarray) -> bool:
    return bool(len(mu) == 0 or (np.all(np.isfinite(mu)) and np.all(np.abs(mu) < 1)))


def _point(problem: HopfCycle, u: np.ndarray, label: str) -> dict:
    mu = problem.multipliers(u)
    rec = {
        label: problem.axis.value(float(u[-1])),
        "period_s": problem.period(u),
        "state": dict(zip(problem.family.state_names, (float(v) for v in problem.start(u)))),
        "multipliers": [[float(z.real), float(z.imag)] for z in sorted(mu, key=lambda z: -abs(z))],
        "stable": _stable(mu),
    }
    o = problem.orbit(u)
    if o is not None:
        names = problem.family.state_names
        rec["range"] = {names[i]: [float(o[1][i].min()), float(o[1][i].max())] for i in range(problem.n)}
        rec["amplitude"] = float(np.max((o[1].max(axis=1) - o[1].min(axis=1)) / 2))
    rec["x_open_margin_mm"] = problem.margins(u)
    return rec


def hopf_seed(problem: EquilibriumProblem, u_h: np.ndarray) -> dict | None:
    """What the normal form says at the Hopf point u_h = [y_H, μ_H] of ``problem``: ω, l1, the
    rotated eigenvector q (Re q ⊥ Im q, |Re q| ≥ |Im q|, |q| = 1), α' = d Re λ / dμ (from the
    equilibria at μ_H ± a small step), and the cycle's r² per unit of μ, −α'/(ω l1); None when
    the critical pair is not complex."""
    fam, n = problem.family, problem.n
    params = problem.params(u_h)
    a = fam.jacobian(problem.branches, u_h[:n], params)
    pair = hopf_pair(a)
    if pair is None:
        return None
    omega, q, _ = pair
    second, third = fam.derivative_tensors(problem.branches, u_h[:n], params)
    l1, _ = first_lyapunov(a, second, third)
    # turn q's phase so that Re q ⊥ Im q, Re q the longer: then the seed's start (θ = 0) lies on
    # the section and the flow crosses it along −Im q
    phase = 0.5 * math.atan2(-2 * float(np.dot(q.real, q.imag)), float(np.dot(q.real, q.real) - np.dot(q.imag, q.imag)))
    q = q * np.exp(1j * phase)
    if np.linalg.norm(q.real) < np.linalg.norm(q.imag):
        q = q * 1j
    step = 1e-4 * problem.axis.scale
    rates = []
    for d in (step, -step):
        v = core.newton(problem, np.append(u_h[:n], u_h[-1] + d))
        if v is None:
            return None
        ev = problem.eigenvalues(v)
        rates.append(float(max(ev, key=lambda z: z.imag).real))
    alpha_prime = (rates[0] - rates[1]) / (2 * step)
    return {"omega": omega, "q": q, "l1": l1, "alpha_prime": alpha_prime}


def _first_cycle(problem: HopfCycle, u: np.ndarray, direction: np.ndarray, amplitude: float) -> np.ndarray | None:
    """Newton on the cycle's equations with its amplitude along ``direction`` held (μ and T free)."""
    v = u.astype(float).copy()
    n = problem.n
    for _ in range(2 * core.MAX_NEWTON):
        g, jac = problem.residual(v), problem.jacobian(v)
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(jac))):
            return None
        row = np.zeros(len(v))
        row[:n] = direction
        a = np.vstack([jac, row])
        rhs = -np.append(g, float(np.dot(direction, v[:n] - problem.point)) - amplitude)
        try:
            dv = np.linalg.solve(a, rhs)
        except np.linalg.LinAlgError:
            return None
        v = v + dv
        if np.max(np.abs(dv / problem.scale)) < problem.step_tol * 10:
            break
    g = problem.residual(v)
    if np.all(np.isfinite(g)) and np.max(np.abs(g)) <= problem.residual_tol and problem.period(v) > 0:
        return v
    return None


def trace_hopf_cycle(
    problem: EquilibriumProblem,
    u_h: np.ndarray,
    settings: core.Settings,
    labels: Sequence[str],
) -> Branch | None:
    """The branch of cycles born at the Hopf point u_h = [y_H, μ_H] of the equilibria
    ``problem`` (one branch combination), traced away from the Hopf by shooting on that
    combination's field until it grazes x_open (GR), folds back onto an equilibrium, meets
    the end of the range or a homoclinic orbit. None when the Hopf pair is not complex."""
    seed = hopf_seed(problem, u_h)
    if seed is None:
        return None
    fam, n, axis = problem.family, problem.n, problem.axis
    omega, q, l1, alpha_prime = seed["omega"], seed["q"], seed["l1"], seed["alpha_prime"]
    y_h, mu_h = u_h[:n], float(u_h[-1])
    period_h = 2 * math.pi / omega
    normal = q.imag / np.linalg.norm(q.imag)
    direction = q.real / np.linalg.norm(q.real)
    cycle = HopfCycle(fam, problem.branches, axis, problem.fixed, y_h, normal, period_h)
    # y ≈ y_H + 2 r Re(q e^{iθ}): its largest excursion is 2 r max_i |q_i|
    r = SEED_AMPLITUDE / (2 * float(np.max(np.abs(q))))
    dmu = -omega * l1 * r * r / alpha_prime if alpha_prime and math.isfinite(l1) else 0.0
    try:
        guess = cycle.unknowns(y_h + 2 * r * q.real, period_h, mu_h + dmu)
        u0 = _first_cycle(cycle, guess, direction, 2 * r * float(np.linalg.norm(q.real)))
    except SegmentError:
        u0 = None
    label = labels[0]
    hopf_rec = _hopf_record(fam, label, axis.value(mu_h), y_h, period_h, omega, l1)
    where = f"{label} = {axis.value(mu_h):.7g}"
    if u0 is None:
        return Branch(
            "cycle",
            label,
            branches=dict(zip(fam.valve_names, problem.branches)),
            special=[hopf_rec],
            status="stopped",
            message=f"from the Hopf point at {where}: the seed cycle did not converge",
        )
    dvec = np.zeros(len(u0))
    dvec[:n] = direction  # away from the Hopf: the amplitude grows
    amp0 = cycle.amplitude(u0)
    history: list[core.Point] = []

    def stop(p: core.Point) -> str | None:
        history.append(p)
        period = cycle.period(p.u)
        if period > MAX_PERIOD_GROWTH * period_h:
            return f"the period grew past {MAX_PERIOD_GROWTH:g} times its value at the Hopf (a homoclinic orbit?)"
        if len(history) > STALL_POINTS:
            old = history[-1 - STALL_POINTS]
            moved = abs(axis.value(float(p.u[-1])) - axis.value(float(old.u[-1])))
            grew = period / cycle.period(old.u) - 1
            if (
                moved < STALL_PARAM * (axis.hi - axis.lo)
                and grew > STALL_PERIOD
                and period > HOMOCLINIC_PERIOD * period_h
            ):
                saddle = nearest_saddle(problem, cycle, p.u)
                if saddle is not None and saddle[1] < HOMOCLINIC_GAP * cycle.amplitude(p.u):
                    at = ", ".join(f"{k} = {v:.5g}" for k, v in zip(fam.state_names, saddle[0]))
                    return (
                        f"the period grows without bound ({cycle.period(old.u):.4g} to {period:.4g} s over the last "
                        f"{STALL_POINTS} points) while {axis.label} stalls at {axis.value(float(p.u[-1])):.7g}, and "
                        f"the cycle passes within {saddle[1]:.3g} (kPa, mm) of the saddle at {at}: it approaches "
                        "a homoclinic orbit (the saddle's loop), where it ends"
                    )
            steps = sum(
                float(np.linalg.norm((a.u - b.u) / cycle.scale))
                for a, b in zip(history[-STALL_POINTS - 1 :], history[-STALL_POINTS:])
            )
            stalled = moved < CRAWL_PARAM * (axis.hi - axis.lo) and abs(grew) < CRAWL_PERIOD
            if steps < CRAWL or stalled:
                return (
                    f"{CRAWLS}: over its last {STALL_POINTS} steps ({steps:.2g} of a unit) {axis.label} moved by "
                    f"{moved:.2g} and the period by {grew:.2g} of itself (the multiplier "
                    f"is {np.max(np.abs(cycle.multipliers(p.u))):.3g}: the shooting's conditioning)"
                )
        if cycle.amplitude(p.u) < SHRUNK * amp0:
            return "the cycle shrinks back onto an equilibrium (another Hopf point), where the branch ends"
        if not all(math.isfinite(v) for k, v in p.tests.items() if k.startswith("GR:")):
            return "the cycle's integration failed"
        return None

    def ends(loc: core.Located) -> str | None:
        if loc.test.startswith("end:"):
            return "reached the end of the range"
        if loc.test.startswith("GR:"):
            return (
                f"grazing: the cycle touches {loc.test[3:]}'s x_open; past it the circuit's cycle crosses x_open "
                "(its switching sequence changes) and this branch, on the Hopf equilibrium's field, ends"
            )
        return None

    tr = core.trace(
        cycle, u0, dvec, replace(settings, max_points=min(settings.max_points, MAX_POINTS)), stop=stop, located=ends
    )
    if tr.message.startswith(CRAWLS):
        tr.status = "stopped"
    if tr.status == "stopped":
        tr.message += _stop_notes(problem, cycle, tr)
    br = Branch(
        "cycle",
        label,
        branches=dict(zip(fam.valve_names, problem.branches)),
        status=tr.status,
        message=f"born at the {hopf_rec['kind']} Hopf point at {where}; {tr.message}",
    )
    br.points = [_point(cycle, p.u, label) for p in tr.points]
    br.special.append(hopf_rec)
    br.special += [rec for loc in tr.special if (rec := _special_record(cycle, loc, label)) is not None]
    return br


def _hopf_record(fam: Family, label: str, value: float, y_h: np.ndarray, period_h: float, omega: float, l1: float):
    """The H point a branch starts from: its parameter ``value``, period 2π/ω (s), ω (rad/s),
    l1 and kind, and its state (amplitude 0)."""
    return {
        "type": "H",
        label: value,
        "period_s": period_h,
        "omega_rad_s": omega,
        "l1": l1,
        "kind": "supercritical" if l1 < 0 else "subcritical",
        "state": dict(zip(fam.state_names, (float(v) for v in y_h))),
        "range": {name: [float(v), float(v)] for name, v in zip(fam.state_names, y_h)},
        "amplitude": 0.0,
        "located": "the Hopf point the branch starts from (amplitude 0, period 2π/ω)",
    }


def _stop_notes(problem: EquilibriumProblem, cycle: HopfCycle, tr) -> str:
    """What a stopped branch's message adds: how the period and the parameter behaved over its
    last points (the shooting loses the cycle as its multiplier grows like e^{λ_u T} near a
    saddle's loop), and how near its last cycle passes the nearest saddle (kPa, mm)."""
    axis, notes = cycle.axis, ""
    if len(tr.points) > STALL_POINTS:
        old, last = tr.points[-1 - STALL_POINTS].u, tr.points[-1].u
        notes += (
            f" (over its last {STALL_POINTS} points the period went from {cycle.period(old):.4g} to "
            f"{cycle.period(last):.4g} s "
            f"while {axis.label} moved from {axis.value(float(old[-1])):.10g} to {axis.value(float(last[-1])):.10g})"
        )
    saddle = nearest_saddle(problem, cycle, tr.points[-1].u)
    if saddle is not None:
        at = ", ".join(f"{k} = {v:.5g}" for k, v in zip(problem.family.state_names, saddle[0]))
        notes += f"; the last cycle passes within {saddle[1]:.3g} (kPa, mm) of the saddle at {at}"
    return notes


def _special_record(cycle: HopfCycle, loc: core.Located, label: str) -> dict | None:
    """The record of a located special point of the branch, None where the sign change is not
    the bifurcation it names (or is the range's end)."""
    name = loc.test
    if name.startswith("end:"):
        return None
    rec = _point(cycle, loc.point.u, label)
    if name.startswith("GR:"):
        rec.update(type="GR", valve=name[3:], located="the cycle's turning point reaches x_open")
    elif name == "LPC":
        if not near(cycle.multipliers(loc.point.u), 1.0):
            return None  # the branch turned without a multiplier at +1: not a fold of cycles
        rec.update(type="LPC")
    elif name == "PD":
        if not near(cycle.multipliers(loc.point.u), -1.0):
            return None  # a sign change of the multipliers' noise, not a multiplier at −1
        rec.update(type="PD")
    elif name == "NS":
        if not is_torus(cycle.multipliers(loc.point.u)):
            return None  # a real pair of product 1: a neutral saddle cycle, no bifurcation
        rec.update(type="NS")
    else:
        return None
    return rec


def hopf_cycle_branches(segments: Sequence, settings: core.Settings, labels: Sequence[str]) -> list[Branch]:
    """The branches of cycles born at every Hopf point (a complex critical pair) located on the
    equilibrium ``segments`` (``equilibria.trace_equilibria``)."""
    from analog.analysis.continuation.equilibria import hopf_kind

    out = []
    for seg in segments:
        for loc in seg.trace.special:
            if loc.test != "H" or hopf_kind(seg.problem, loc.point.u) is None:
                continue
            br = trace_hopf_cycle(seg.problem, loc.point.u, settings, labels)
            if br is not None:
                out.append(br)
                if br.status == "interrupted":
                    return out
    return out


#: A Hopf-born branch meets another branch of cycles where both have a point within this
#: (relative) in the parameter and in the period.
SAME_CYCLE_REL = 1e-6


def note_meetings(hopf_branches: Sequence[Branch], others: Sequence[Branch], label: str) -> None:
    """Say in each Hopf-born branch's message where its grazing point (GR) lies on another
    branch of cycles (one continued on its switching sequence from a transient's cycle): the
    two branches are one family of cycles, joined at the grazing."""
    for br in hopf_branches:
        for gr in (s for s in br.special if s["type"] == "GR"):
            for other in others:
                near = [
                    p
                    for p in other.points
                    if abs(p[label] - gr[label]) <= SAME_CYCLE_REL * abs(gr[label])
                    and abs(p["period_s"] - gr["period_s"]) <= SAME_CYCLE_REL * gr["period_s"]
                ]
                if near:
                    p = min(near, key=lambda p: abs(p[label] - gr[label]))
                    br.message += (
                        f"; there it meets the branch of cycles continued from a transient on its switching "
                        f"sequence (its point at {label} = {p[label]:.10g}, period {p['period_s']:.10g} s)"
                    )
                    gr["meets"] = {label: p[label], "period_s": p["period_s"]}
                    break
