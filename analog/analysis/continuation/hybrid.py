"""A cycle of a circuit as a sequence of smooth segments between x_open crossings, and the
grazing curve of such cycles in two parameters (or the grazing point in one), traced, not sampled.

Why segments: near a grazing the flow map that shooting (``cycles.py``) differentiates is not
smooth: the time of a crossing that turns tangent to x_open moves like 1/ẋ, and the saltation
across the modified model's jump in the spring grows without bound, so a one-parameter branch of
cycles can only stop where its corrector gives up. Written as a multi-segment boundary-value
problem with the switching sequence fixed, as COCO's hybrid periodic orbits do (``hspo``: one
segment per mode, event conditions at the segment ends), every piece is smooth and the grazing
is one more regular equation: the field that arrives at the grazing crossing has no component
across x_open there.

Unknowns u = [y_1, ..., y_N, T_1, ..., T_N, μ_1, (μ_2)]: the state where each segment starts
(on a valve's x_open), each segment's duration, the traced parameters' coordinates. Segment i
runs on one fixed branch combination from y_i for T_i and must end at y_{i+1} (cyclically), on
the x_open of the valve whose crossing ends it. Residual:

    φ_i(T_i; y_i) − y_{i+1} = 0       (n per segment: continuity)
    y_i[x_v(i−1)] − x_open = 0        (1 per segment: it starts on the switching surface)
    f_g(y_{g+1})[x_v(g)] = 0          (1: the grazing; segment g's field is tangent at its end)

N (n + 1) + 1 equations in N (n + 1) + p unknowns: a square system in one parameter (p = 1: the
grazing point, solved by Newton) and a curve in two (p = 2: traced by the core). It is regular
where the field's second derivative across the surface does not vanish at the grazing, as the
core's rank test checks at every step.

A segment between two different valves' crossings may shrink to 0 s: the cycle then passes
through the corner where both x_open meet (a corner collision), and past it the two crossings
come in the other order, a new sequence whose equations the same point solves
(``swapped_at_corner``).

φ_i and its derivatives in y_i, T_i and μ come from integrating the variational equations
(Φ' = J Φ, S' = J S + ∂f/∂μ) with the family's exact Jacobian and parameter derivatives
(DOP853 at ``RTOL``: scipy's steps in compiled code, ``segment_kernel``, on the field printed
from the same sympy laws, ``segment_code``): no finite differences in the Jacobian of the problem.

Units: states kPa and mm, durations s, parameters their fields' units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Sequence

import numpy as np

from analog.analysis.continuation.family import Family
from analog.backends.compiled.interrupt import interruptible
from analog.analysis.continuation.floquet import multiplier_tests, nontrivial_multipliers
from analog.analysis.continuation.problems import Axis
from analog.model import physics as ph
from analog.model.params import ParameterError

#: Tolerances of the segments' variational integration (relative, absolute in kPa and mm).
RTOL, ATOL = 1e-10, 1e-12


@dataclass(frozen=True)
class Segment:
    """One smooth piece of a cycle: its valve branch combination and the valve (index into the
    family's valves) whose x_open crossing ends it."""

    branches: tuple[str, ...]
    ends_on: int


class _NoGraze(Exception):
    """The problem has no grazing row (a branch of cycles)."""


class SegmentError(RuntimeError):
    """A segment's integration failed (the field is not defined along it)."""


class SegmentSolution:
    """A segment's integration as the compiled DOP853 returns it: the step times ``t`` (s),
    ``nfev`` right-hand sides, and ``sol(t)``, scipy's DOP853 dense output (7th order) of the
    augmented state at times t (shape (dim,) or (dim, len(t)), states first), evaluated as
    scipy's ``OdeSolution`` does (the step whose left end is the last one below t)."""

    def __init__(self, ts: np.ndarray, y_old: np.ndarray, coefficients: np.ndarray, nfev: int):
        self.t, self.nfev = ts, int(nfev)
        self._y_old, self._f = y_old, coefficients

    def sol(self, t) -> np.ndarray:
        t = np.asarray(t, float)
        if not len(self._f):
            raise ValueError("the segment was integrated without dense output")
        step = np.clip(np.searchsorted(self.t, np.atleast_1d(t), side="left") - 1, 0, len(self._f) - 1)
        x = ((np.atleast_1d(t) - self.t[step]) / (self.t[step + 1] - self.t[step]))[:, None]
        y = np.zeros((len(step), self._f.shape[2]))
        for i, f in enumerate(self._f[step].transpose(1, 0, 2)[::-1]):
            y += f
            y *= x if i % 2 == 0 else 1 - x
        y += self._y_old[step]
        return y[0] if t.ndim == 0 else y.T


class _Line:
    """The solution z0 + t dz of a segment of duration ≤ 0 (``_taylor_segment_flow``)."""

    def __init__(self, z0: np.ndarray, dz: np.ndarray):
        self.t, self.nfev, self._z0, self._dz = np.zeros(1), 1, z0, dz

    def sol(self, t) -> np.ndarray:
        t = np.asarray(t, float)
        return self._z0 + t * self._dz if t.ndim == 0 else self._z0[:, None] + np.outer(self._dz, t)


def _taylor_segment_flow(
    family: Family, seg: Segment, y0: np.ndarray, duration: float, params: list[float], dvalues: Sequence[float]
):
    """``segment_flow`` of a duration ≤ 0: y0 + T f(y0), Φ = I + T f_y(y0), S = T f_μ(y0)."""
    n, p = family.n, len(dvalues)
    rate, jac = family.rates(seg.branches, y0, params), family.jacobian(seg.branches, y0, params)
    fmu = np.column_stack(
        [family.parameter_derivative(seg.branches, y0, params, m) * dvalues[m] for m in range(p)]
    ).reshape(n, p)
    z0 = np.concatenate([y0, np.eye(n).ravel(), np.zeros(n * p)])
    dz = np.concatenate([rate, jac.ravel(), fmu.ravel()])
    return y0 + duration * rate, np.eye(n) + duration * jac, duration * fmu, _Line(z0, dz)


def segment_flow(
    family: Family,
    seg: Segment,
    y0: np.ndarray,
    duration: float,
    params: list[float],
    dvalues: Sequence[float],
    dense: bool = False,
):
    """(y(T), Φ = dy(T)/dy0, S = dy(T)/dμ_j for each traced parameter, solution) of one segment:
    the compiled DOP853 of ``segment_kernel`` (scipy's steps, in numba) where the family's laws
    can be printed as numba code, else scipy's ``solve_ivp``.

    A duration T ≤ 0 gives the segment's first-order Taylor polynomial at its start, y0 + T f(y0)
    (with its exact derivatives): a segment between two valves' crossings shrinks to 0 at a
    corner collision (``HybridCycle.corners``), and the equations must go on smoothly a little
    past it for the corrector to locate T = 0, the one point where their value matters (the
    flow itself, run backwards, would be as stiff as the closed valve's contraction is fast)."""
    n, p = family.n, len(dvalues)
    if not math.isfinite(duration):
        raise SegmentError("a segment's duration is not finite")
    if duration <= 0:
        return _taylor_segment_flow(family, seg, np.asarray(y0, float), duration, params, dvalues)
    module = family.segment_module(seg.branches)
    if module is None:
        return scipy_segment_flow(family, seg, y0, duration, params, dvalues, dense)
    from analog.analysis.continuation import segment_kernel  # compiled (or loaded) on first use

    z0 = np.concatenate([np.asarray(y0, float), np.eye(n).ravel(), np.zeros(n * p)])
    # a Ctrl-C that lands inside a compiled call on the main thread comes back from numba as a
    # SystemError: ``interruptible`` holds it until the call returns (a segment takes ms)
    status, z, ts, y_old, coefficients, nfev = interruptible(
        lambda _control: segment_kernel.integrate(
            module.parts,
            z0,
            float(duration),
            family.constants(params),
            np.asarray(dvalues, float),
            n,
            p,
            len(family.indices),
            RTOL,
            ATOL,
            bool(dense),
        )
    )
    if status != segment_kernel.OK or not np.all(np.isfinite(z)):
        raise SegmentError(
            "a segment's integration failed: the step size fell below the spacing of the "
            "floats (the field is not defined along it)"
        )
    solution = SegmentSolution(
        ts.ravel(), y_old, coefficients.reshape(len(coefficients), segment_kernel.DENSE_ROWS, len(z)), nfev
    )
    return z[:n], z[n : n + n * n].reshape(n, n), z[n + n * n :].reshape(n, p), solution


def scipy_segment_flow(
    family: Family,
    seg: Segment,
    y0: np.ndarray,
    duration: float,
    params: list[float],
    dvalues: Sequence[float],
    dense: bool = False,
):
    """``segment_flow`` through scipy's ``solve_ivp`` (DOP853) and the lambdified field."""
    from scipy.integrate import solve_ivp

    n, p = family.n, len(dvalues)
    f, fy, fmu_all = family.field_at(seg.branches, params)
    scale = np.asarray(dvalues, float)

    def rhs(_t, z):
        y = z[:n]
        try:
            rate, jac, fmu = f(y), fy(y), fmu_all(y)[:, :p] * scale
        except (ArithmeticError, ValueError):
            return np.full(len(z), np.nan)
        phi = z[n : n + n * n].reshape(n, n)
        s = z[n + n * n :].reshape(n, p)
        return np.concatenate([rate, (jac @ phi).ravel(), (jac @ s + fmu).ravel()])

    z0 = np.concatenate([y0, np.eye(n).ravel(), np.zeros(n * p)])
    sol = solve_ivp(rhs, (0.0, duration), z0, method="DOP853", rtol=RTOL, atol=ATOL, dense_output=dense)
    if not sol.success or not np.all(np.isfinite(sol.y[:, -1])):
        raise SegmentError(f"a segment's integration failed: {sol.message}")
    z = sol.y[:, -1]
    return z[:n], z[n : n + n * n].reshape(n, n), z[n + n * n :].reshape(n, p), sol


class HybridCycle:
    """The multi-segment problem of the module docstring on ``family``'s parameters ``axes``
    (one: the grazing point; two: the grazing curve), the family's other parameters held at
    ``fixed``; ``graze``: the index of the segment whose end is tangent to x_open. Without
    ``graze`` (None) and with one axis it is the branch of cycles of that switching sequence
    (a curve: N (n + 1) equations in N (n + 1) + 1 unknowns)."""

    def __init__(
        self,
        family: Family,
        segments: Sequence[Segment],
        axes: Sequence[Axis],
        fixed: Sequence[float],
        graze: int | None,
        period_s: float,
    ):
        if family._x_open_param:
            raise ParameterError(
                "param: x_open moves the switching surface of the segments; trace the grazing in other parameters"
            )
        self.family, self.segments, self.axes, self.fixed = family, list(segments), list(axes), list(fixed)
        self.graze = graze
        self.n, self.N, self.p = family.n, len(segments), len(axes)
        self.residual_tol = 1e-8
        self.step_tol = 1e-10
        self.scale = np.concatenate(
            [np.ones(self.n * self.N), np.full(self.N, 0.05 * period_s), [ax.scale for ax in axes]]
        )
        self._cache: tuple | None = None

    # layout of u
    def states(self, u: np.ndarray) -> list[np.ndarray]:
        """Each segment's start state (kPa, mm)."""
        return [u[i * self.n : (i + 1) * self.n] for i in range(self.N)]

    def durations(self, u: np.ndarray) -> np.ndarray:
        """Each segment's duration (s)."""
        return u[self.n * self.N : self.n * self.N + self.N]

    def params(self, u: np.ndarray) -> list[float]:
        """The family's parameters at u (traced from u's tail, the rest fixed)."""
        return [ax.value(float(m)) for ax, m in zip(self.axes, u[-self.p :])] + self.fixed

    def _evaluate(self, u: np.ndarray):
        if self._cache is not None and np.array_equal(self._cache[0], u):
            return self._cache[1], self._cache[2]
        n, N, p = self.n, self.N, self.p
        params = self.params(u)
        dvalues = [ax.dvalue(float(m)) for ax, m in zip(self.axes, u[-p:])]
        ys, ts = self.states(u), self.durations(u)
        xo = self.family.x_open(params)
        rows = N * (n + 1) + (self.graze is not None)
        g = np.empty(rows)
        jac = np.zeros((rows, len(u)))
        sols, phis = [], []
        try:
            for i, seg in enumerate(self.segments):
                j = (i + 1) % N
                end, phi, s, sol = segment_flow(self.family, seg, ys[i], float(ts[i]), params, dvalues, dense=True)
                sols.append(sol)
                phis.append(phi)
                r = slice(i * n, (i + 1) * n)
                g[r] = end - ys[j]
                jac[r, i * n : (i + 1) * n] = phi
                jac[r, j * n : (j + 1) * n] -= np.eye(n)
                # d end / d T: the field at the end (at the start for the Taylor polynomial of T ≤ 0)
                jac[r, n * N + i] = self.family.rates(seg.branches, end if ts[i] > 0 else ys[i], params)
                jac[r, -p:] = s
                # segment j starts on the x_open of the valve whose crossing ended segment i
                k = self.family.switch_index[seg.ends_on]
                g[N * n + j] = ys[j][k] - xo[seg.ends_on]
                jac[N * n + j, j * n + k] = 1.0
            if self.graze is None:
                raise _NoGraze
            seg = self.segments[self.graze]
            at = ys[(self.graze + 1) % N]
            k = self.family.switch_index[seg.ends_on]
            g[-1] = self.family.rates(seg.branches, at, params)[k]
            jac[-1, ((self.graze + 1) % N) * n : ((self.graze + 1) % N + 1) * n] = self.family.jacobian(
                seg.branches, at, params
            )[k]
            for m in range(p):
                jac[-1, len(u) - p + m] = self.family.parameter_derivative(seg.branches, at, params, m)[k] * dvalues[m]
        except _NoGraze:
            pass
        except SegmentError:
            g, jac = np.full(rows, math.nan), np.full((rows, len(u)), math.nan)
            sols, phis = [], []
        self._cache = (u.copy(), g, jac, sols, phis)
        return g, jac

    def residual(self, u: np.ndarray) -> np.ndarray:
        return self._evaluate(u)[0]

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        return self._evaluate(u)[1]

    def solutions(self, u: np.ndarray) -> tuple[list, list[np.ndarray]]:
        """Each segment's dense solution (scipy's, states then variations) and its Φ at u;
        empty when a segment failed."""
        self._evaluate(u)
        assert self._cache is not None  # _evaluate has set it
        return self._cache[3], self._cache[4]

    def arrival_speeds(self, u: np.ndarray) -> list[float]:
        """Per segment, the speed (mm/s) at which its own field carries the ending valve's dome
        across x_open at the segment's end, positive in the crossing's direction: it falls to 0
        where the crossing turns tangent (a grazing) and is negative past it."""
        params = self.params(u)
        ys = self.states(u)
        out = []
        for i, seg in enumerate(self.segments):
            k = self.family.switch_index[seg.ends_on]
            rate = float(self.family.rates(seg.branches, ys[(i + 1) % self.N], params)[k])
            out.append(-rate if seg.branches[seg.ends_on] == ph.OPEN else rate)
        return out

    def monodromy(self, u: np.ndarray) -> np.ndarray:
        """The monodromy matrix from segment 1's start: the product of each segment's Φ and the
        saltation matrix S = I + (f⁺ − f⁻) e_kᵀ / f⁻_k of the crossing that ends it (the jump
        of the field across x_open; it grows without bound as the crossing turns tangent)."""
        _, phis = self.solutions(u)
        if not phis:
            return np.full((self.n, self.n), math.nan)
        params = self.params(u)
        ys = self.states(u)
        m = np.eye(self.n)
        for i, (seg, phi) in enumerate(zip(self.segments, phis)):
            nxt = self.segments[(i + 1) % self.N]
            at = ys[(i + 1) % self.N]
            k = self.family.switch_index[seg.ends_on]
            before, after = self.family.rates(seg.branches, at, params), self.family.rates(nxt.branches, at, params)
            if not abs(before[k]) > 0:
                return np.full((self.n, self.n), math.nan)  # a tangent crossing: no saltation
            salt = np.eye(self.n) + np.outer(after - before, np.eye(self.n)[k]) / before[k]
            m = salt @ phi @ m
        return m

    def multipliers(self, u: np.ndarray) -> np.ndarray:
        """The nontrivial Floquet multipliers (the one along the flow removed)."""
        m = self.monodromy(u)
        if not np.all(np.isfinite(m)):
            return np.full(self.n - 1, np.nan)
        y1 = self.states(u)[0]
        flow = self.family.rates(self.segments[0].branches, y1, self.params(u))
        return nontrivial_multipliers(m, flow, np.ones(self.n))

    def period(self, u: np.ndarray) -> float:
        """The cycle's period (s): the sum of the durations."""
        return float(np.sum(self.durations(u)))

    def sides_kept(self, u: np.ndarray) -> float:
        """The smallest margin (mm) by which every segment keeps its valves on their branches'
        sides of x_open between its ends (negative: the switching sequence is not the cycle's
        any more; a crossing was skipped or added)."""
        params = self.params(u)
        xo = self.family.x_open(params)
        sols, _ = self.solutions(u)
        if not sols:
            return math.nan
        worst = math.inf
        for T, seg, sol in zip(self.durations(u), self.segments, sols):
            if not T > 0:
                continue  # past a corner collision (``corners``): that test ends the branch, not this one
            inner = sol.sol(np.linspace(0.0, float(T), 202)[1:-1])
            for v, (branch, k) in enumerate(zip(seg.branches, self.family.switch_index)):
                margin = inner[k] - xo[v] if branch == ph.OPEN else xo[v] - inner[k]
                worst = min(worst, float(np.min(margin)))
        return worst

    def corners(self) -> list[int]:
        """The segments that run between the crossings of two different valves: where one's
        duration falls to 0 the two crossings coincide, the cycle passes through the corner
        where both valves' x_open meet (a corner collision), and past it the two crossings come
        in the other order (``swapped_at_corner``)."""
        return [i for i, seg in enumerate(self.segments) if self.segments[i - 1].ends_on != seg.ends_on]

    def ranges(self, u: np.ndarray) -> dict[str, list[float]]:
        """Each node pressure's [min, max] over the cycle (kPa), from the segments' dense output."""
        sols, _ = self.solutions(u)
        out: dict[str, list[float]] = {}
        for i, name in enumerate(self.family.state_names):
            if name.startswith("p(") and sols:
                vals = np.concatenate(
                    [sol.sol(np.linspace(0.0, float(T), 101))[i] for sol, T in zip(sols, self.durations(u))]
                )
                out[name] = [float(vals.min()), float(vals.max())]
        return out

    def tests(self, u: np.ndarray, tangent: np.ndarray) -> dict[str, float]:
        out: dict[str, float] = {}
        if self.graze is None:
            out["LPC"] = float(tangent[-1])
            # PD with one multiplier, NS with two or more (a test left out is never located)
            out.update({k: v for k, v in multiplier_tests(self.multipliers(u)).items() if not math.isnan(v)})
            for i, speed in enumerate(self.arrival_speeds(u)):
                out[f"GR:end:{i}"] = speed
            durations = self.durations(u)
            for i in self.corners():
                out[f"CC:{i}"] = float(durations[i])
        out["GR:inside"] = self.sides_kept(u)
        for ax, m in zip(self.axes, u[-self.p :]):
            out.update(ax.range_tests(float(m)))
        return out


def segments_of(
    family: Family, t: np.ndarray, y: np.ndarray, params: Sequence[float]
) -> tuple[list[Segment], list[np.ndarray], list[float]]:
    """The segments of one period of a cycle (t, y from the kernel, which puts a point on x_open
    at every crossing): each segment's branch combination, the valve ending it, its start state
    and its duration. Raises ParameterError when the period has no crossing."""
    xo = family.x_open(params)
    marks = [m for m in range(len(t)) if any(y[k, m] == x for k, x in zip(family.switch_index, xo))]
    if not marks:
        raise ParameterError("the cycle crosses no x_open: it has no switching sequence to follow")
    segs, starts, durations = [], [], []
    for a, b in zip(marks, marks[1:] + [marks[0]]):
        if b > a:
            mid = y[:, (a + b) // 2] if b - a > 1 else 0.5 * (y[:, a] + y[:, b])
            duration = float(t[b] - t[a])
        else:  # the last segment wraps round to the first crossing of the next period
            mid = y[:, min(a + 1, len(t) - 1)]
            duration = float(t[-1] - t[a] + t[b] - t[0])
        ending = next(v for v, (k, x) in enumerate(zip(family.switch_index, xo)) if y[k, b] == x)
        segs.append(Segment(family.branch_of(mid, params), ending))
        starts.append(y[:, a].astype(float))
        durations.append(duration)
    return segs, starts, durations


def swapped_at_corner(
    segments: Sequence[Segment], u: np.ndarray, n: int, corner: int
) -> tuple[list[Segment], np.ndarray]:
    """The switching sequence and unknowns past a corner collision: segment ``corner`` (between
    valve a's crossing, which ends the segment before it, and valve b's, which ends it) has
    duration 0 in u. Past the corner b crosses first: the segment before ends on b, the new
    segment in between has b switched and a not yet, and ends on a. At the corner the same
    states and durations (the new segment's 0) solve both sequences' equations exactly."""
    N = len(segments)
    before, gone = segments[corner - 1], segments[corner]
    a, b = before.ends_on, gone.ends_on
    between = list(before.branches)
    between[b] = segments[(corner + 1) % N].branches[b]  # b's branch once it has crossed
    new = list(segments)
    new[corner - 1] = Segment(before.branches, b)
    new[corner] = Segment(tuple(between), a)
    v = np.asarray(u, float).copy()
    v[n * N + corner] = 0.0
    return new, v


def slowest_crossing(
    family: Family, segments: Sequence[Segment], starts: Sequence[np.ndarray], params: Sequence[float]
) -> int:
    """The segment whose end crossing its own field reaches most slowly (the one that grazes)."""
    speeds = []
    for i, seg in enumerate(segments):
        end = starts[(i + 1) % len(segments)]
        speeds.append(abs(float(family.rates(seg.branches, end, params)[family.switch_index[seg.ends_on]])))
    return int(np.argmin(speeds))


#: Forward-difference step of the fold row's derivative, relative to each unknown's scale.
FOLD_FD_REL = 1e-7


class FoldOfCycles(HybridCycle):
    """The fold of cycles (LPC) of one switching sequence in two parameters: the cycles'
    equations plus the bordered fold condition of MatCont, s(u) = 0, where

        [G_w  b] [v]   [0]
        [c^T  0] [s] = [1],

    G_w the Jacobian of the cycle's equations in the states and durations (singular at a fold),
    and b, c its left and right null vectors at the starting fold (kept fixed). s is smooth and
    changes sign through the fold; its derivative row is a forward difference of the exact
    Jacobian (step ``FOLD_FD_REL`` of each unknown's scale)."""

    def __init__(
        self,
        family: Family,
        segments: Sequence[Segment],
        axes: Sequence[Axis],
        fixed: Sequence[float],
        period_s: float,
        at: np.ndarray,
    ):
        super().__init__(family, segments, axes, fixed, None, period_s)
        gw = self._block(at)
        u_, _, vt = np.linalg.svd(gw)
        self._b, self._c = u_[:, -1], vt[-1]
        self._fold_cache: tuple | None = None

    def _block(self, u: np.ndarray) -> np.ndarray:
        """G_w at u, its columns scaled as the unknowns."""
        m = self.N * (self.n + 1)
        return HybridCycle.jacobian(self, u)[:, :m] * self.scale[:m][None, :]

    def _s(self, u: np.ndarray) -> float:
        gw = self._block(u)
        if not np.all(np.isfinite(gw)):
            return math.nan
        m = len(gw)
        bordered = np.zeros((m + 1, m + 1))
        bordered[:m, :m], bordered[:m, m], bordered[m, :m] = gw, self._b, self._c
        rhs = np.zeros(m + 1)
        rhs[-1] = 1.0
        try:
            return float(np.linalg.solve(bordered, rhs)[-1])
        except np.linalg.LinAlgError:
            return math.nan

    def _fold(self, u: np.ndarray):
        if self._fold_cache is not None and np.array_equal(self._fold_cache[0], u):
            return self._fold_cache[1], self._fold_cache[2]
        g0, j0 = HybridCycle.residual(self, u).copy(), HybridCycle.jacobian(self, u).copy()
        s0 = self._s(u)
        row = np.empty(len(u))
        for i in range(len(u)):
            step = FOLD_FD_REL * self.scale[i]
            e = np.zeros(len(u))
            e[i] = step
            row[i] = (self._s(u + e) - s0) / step
        g, jac = np.append(g0, s0), np.vstack([j0, row])
        self._fold_cache = (u.copy(), g, jac)
        return g, jac

    def residual(self, u: np.ndarray) -> np.ndarray:
        return self._fold(u)[0]

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        return self._fold(u)[1]

    def tests(self, u: np.ndarray, tangent: np.ndarray) -> dict[str, float]:
        out = {f"GR:end:{i}": v for i, v in enumerate(self.arrival_speeds(u))}
        out["GR:inside"] = self.sides_kept(u)
        for ax, m in zip(self.axes, u[-self.p :]):
            out.update(ax.range_tests(float(m)))
        return out
