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
field, the equilibrium's branch combination. The residual is a one-segment shooting problem
on that field with a Poincaré section through y_H normal to Im q (the flow crosses it along
−Im q at the seed):

    φ(T; y0) − y0 = 0,   Im q · (y0 − y_H) = 0

in the unknowns (y0, T, μ); φ and its derivatives in y0, T and μ come from the variational
equations with the family's exact Jacobian (``hybrid``'s segment flow: DOP853 at rtol 1e-10,
compiled), so the monodromy matrix is exact to the integration and the multipliers give the
stability. Tests along the branch: ``LPC``, ``PD``, ``NS`` as on every branch of cycles, and
``GR:<valve>``: the margin by which the cycle keeps each valve on its side of x_open (its
turning point nearest x_open, refined on the dense output). Where that margin reaches 0 the
cycle grazes x_open: the circuit's cycle starts crossing it there (its switching sequence
changes) and this branch, on a fixed field, ends at the GR.

Units: states kPa and mm, T in s, μ the parameter's coordinate (``problems.Axis``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from analog.analysis.continuation import core
from analog.analysis.continuation.family import Family
from analog.analysis.continuation.hybrid import Segment, SegmentError, _segment_flow, nontrivial_multipliers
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
#: A branch ends on a homoclinic orbit when its period passes this many times its first value.
MAX_PERIOD_GROWTH = 50.0


class HopfCycle:
    """Cycles on one branch combination (see the module docstring): u = [y0, T, μ]."""

    def __init__(
        self,
        family: Family,
        branches: Sequence[str],
        axis: Axis,
        fixed: Sequence[float],
        point: np.ndarray,
        normal: np.ndarray,
        period_s: float,
    ):
        self.family, self.branches, self.axis, self.fixed = family, tuple(branches), axis, list(fixed)
        self.point, self.normal = np.asarray(point, float), np.asarray(normal, float)
        self.n = family.n
        self.segment = Segment(self.branches, 0)
        self.residual_tol = 1e-8
        self.step_tol = 1e-10
        # a unit of arclength: 1 kPa or mm of a state, 5 % of the period at the Hopf, 1/50 of the range
        self.scale = np.concatenate([np.ones(self.n), [0.05 * period_s], [axis.scale]])
        self._cache: tuple | None = None

    def params(self, u: np.ndarray) -> list[float]:
        """The family's parameters at u (the traced one from u's tail, the rest fixed)."""
        return [self.axis.value(float(u[-1]))] + self.fixed

    def _evaluate(self, u: np.ndarray):
        if self._cache is not None and np.array_equal(self._cache[0], u):
            return self._cache[1:]
        n = self.n
        y0, T = u[:n], float(u[n])
        params = self.params(u)
        g, jac, phi, sol = np.full(n + 1, math.nan), np.full((n + 1, n + 2), math.nan), None, None
        try:
            end, phi, s, sol = _segment_flow(
                self.family, self.segment, y0, T, params, [self.axis.dvalue(float(u[-1]))], dense=True
            )
            g = np.append(end - y0, float(np.dot(self.normal, y0 - self.point)))
            jac = np.zeros((n + 1, n + 2))
            jac[:n, :n] = phi - np.eye(n)
            jac[:n, n] = self.family.rates(self.branches, end, params)
            jac[:n, n + 1] = s[:, 0]
            jac[n, :n] = self.normal
        except SegmentError:
            phi, sol = None, None
        self._cache = (u.copy(), g, jac, phi, sol)
        return g, jac, phi, sol

    def residual(self, u: np.ndarray) -> np.ndarray:
        return self._evaluate(u)[0]

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        return self._evaluate(u)[1]

    def monodromy(self, u: np.ndarray) -> np.ndarray:
        """The monodromy matrix from y0 (exact: the variational equations over one period)."""
        phi = self._evaluate(u)[2]
        return np.full((self.n, self.n), math.nan) if phi is None else phi

    def multipliers(self, u: np.ndarray) -> np.ndarray:
        """The nontrivial Floquet multipliers (the one along the flow removed)."""
        m = self.monodromy(u)
        if not np.all(np.isfinite(m)):
            return np.full(self.n - 1, np.nan)
        return nontrivial_multipliers(m, self.family.rates(self.branches, u[: self.n], self.params(u)), np.ones(self.n))

    def orbit(self, u: np.ndarray, samples: int = MARGIN_SAMPLES) -> tuple[np.ndarray, np.ndarray] | None:
        """(t, y) of one period on ``samples`` points of the dense output; None if it failed."""
        sol = self._evaluate(u)[3]
        if sol is None:
            return None
        t = np.linspace(0.0, float(u[self.n]), samples)
        return t, np.asarray(sol.sol(t))[: self.n]

    def margins(self, u: np.ndarray) -> dict[str, float]:
        """Per valve, the margin (mm) by which the cycle keeps the dome on its branch's side of
        x_open: x − x_open at the lowest turning point of an open valve, x_open − x at the
        highest of a closed one (refined by Brent's method on the dense output); negative
        past a grazing."""
        from scipy.optimize import minimize_scalar

        sol = self._evaluate(u)[3]
        out: dict[str, float] = {}
        if sol is None:
            return {v: math.nan for v in self.family.valve_names}
        T = float(u[self.n])
        t = np.linspace(0.0, T, MARGIN_SAMPLES)
        ys = np.asarray(sol.sol(t))
        for v, (branch, k, xo) in enumerate(
            zip(self.branches, self.family.switch_index, self.family.x_open(self.params(u)))
        ):
            sign = 1.0 if branch == ph.OPEN else -1.0

            def margin(s: float, k: int = k, xo: float = xo, sign: float = sign) -> float:
                return sign * (float(sol.sol(min(max(s, 0.0), T))[k]) - xo)

            m = sign * (ys[k] - xo)
            i = int(np.argmin(m))
            lo, hi = t[max(i - 1, 0)], t[min(i + 1, len(t) - 1)]
            best = float(m[i])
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
        out = {
            "LPC": float(tangent[-1]),
            "PD": float(np.prod(mu + 1).real) if len(mu) else math.nan,
            "NS": float(np.prod([mu[i] * mu[j] - 1 for i in range(len(mu)) for j in range(i + 1, len(mu))]).real)
            if len(mu) > 1
            else math.nan,
        }
        out.update({f"GR:{v}": m for v, m in self.margins(u).items()})
        out.update(self.axis.range_tests(float(u[-1])))
        return out


def _stable(mu: np.ndarray) -> bool:
    return bool(len(mu) == 0 or (np.all(np.isfinite(mu)) and np.all(np.abs(mu) < 1)))


def _point(problem: HopfCycle, u: np.ndarray, label: str) -> dict:
    mu = problem.multipliers(u)
    rec = {
        label: problem.axis.value(float(u[-1])),
        "period_s": float(u[problem.n]),
        "state": dict(zip(problem.family.state_names, (float(v) for v in u[: problem.n]))),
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
        row = np.zeros(n + 2)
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
    if np.all(np.isfinite(g)) and np.max(np.abs(g)) <= problem.residual_tol and v[n] > 0:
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
    guess = np.concatenate([y_h + 2 * r * q.real, [period_h], [mu_h + dmu]])
    u0 = _first_cycle(cycle, guess, direction, 2 * r * float(np.linalg.norm(q.real)))
    label = labels[0]
    hopf_rec = {
        "type": "H",
        label: axis.value(mu_h),
        "period_s": period_h,
        "omega_rad_s": omega,
        "l1": l1,
        "kind": "supercritical" if l1 < 0 else "subcritical",
        "state": dict(zip(fam.state_names, (float(v) for v in y_h))),
        "range": {name: [float(v), float(v)] for name, v in zip(fam.state_names, y_h)},
        "amplitude": 0.0,
        "located": "the Hopf point the branch starts from (amplitude 0, period 2π/ω)",
    }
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
    dvec = np.zeros(n + 2)
    dvec[:n] = direction  # away from the Hopf: the amplitude grows
    amp0 = cycle.amplitude(u0)

    def stop(p: core.Point) -> str | None:
        if p.u[n] > MAX_PERIOD_GROWTH * period_h:
            return f"the period grew past {MAX_PERIOD_GROWTH:g} times its value at the Hopf (a homoclinic orbit?)"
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

    tr = core.trace(cycle, u0, dvec, settings, stop=stop, located=ends)
    br = Branch(
        "cycle",
        label,
        branches=dict(zip(fam.valve_names, problem.branches)),
        status=tr.status,
        message=f"born at the {hopf_rec['kind']} Hopf point at {where}; {tr.message}",
    )
    br.points = [_point(cycle, p.u, label) for p in tr.points]
    br.special.append(hopf_rec)
    for loc in tr.special:
        name = loc.test
        if name.startswith("end:"):
            continue
        rec = _point(cycle, loc.point.u, label)
        if name.startswith("GR:"):
            rec.update(type="GR", valve=name[3:], located="the cycle's turning point reaches x_open")
        elif name == "LPC":
            rec.update(type="LPC")
        elif name == "PD":
            rec.update(type="PD")
        elif name == "NS":
            mu = cycle.multipliers(loc.point.u)
            if not any(abs(z.imag) > 1e-9 and abs(abs(z) - 1) < 1e-3 for z in mu):
                continue  # a real pair of product 1: a neutral saddle cycle, no bifurcation
            rec.update(type="NS")
        else:
            continue
        br.special.append(rec)
    return br


def hopf_cycle_branches(segments: Sequence, settings: core.Settings, labels: Sequence[str]) -> list[Branch]:
    """The branches of cycles born at every Hopf point (a complex critical pair) located on the
    equilibrium ``segments`` (``equilibria.trace_equilibria``)."""
    from analog.analysis.continuation.equilibria import _hopf_kind

    out = []
    for seg in segments:
        for loc in seg.trace.special:
            if loc.test != "H" or _hopf_kind(seg.problem, loc.point.u) is None:
                continue
            br = trace_hopf_cycle(seg.problem, loc.point.u, settings, labels)
            if br is not None:
                out.append(br)
                if br.status == "interrupted":
                    return out
    return out
