"""Pseudo-arclength continuation of a solution curve of F(u) = 0, F: R^(m+1) -> R^m.

One corrector/predictor traces any problem (equilibria, Hopf and fold curves, cycles): what
differs between them is only the residual and its Jacobian (``problems.py``), as in AUTO-07p,
MatCont and BifurcationKit.jl. The method is Keller's: from a point u on the curve with unit
tangent t, the predictor u + h t is corrected by Newton's method on

    F(v) = 0,   t . (v - u) = h,

the tangent of the new point is the null vector of F'(v) oriented along t, and the step h
grows after an easy correction and halves after a failed one. The unknowns are scaled
(``Problem.scale``) so that one unit of arclength is a comparable change in every one.

Test functions (``Problem.tests``) are evaluated at every accepted point; a sign change between
two points is located by a bracketing root search (Brent) on the arclength of the secant step,
each trial point corrected onto the curve, to ``LOCATE_TOL`` in scaled arclength.

Units are the problem's; the core sees only scaled numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol
from collections.abc import Callable

import numpy as np

#: Newton on the corrector: at most this many iterations, done when the scaled update is
#: below STEP_TOL and the residual below the problem's tolerance.
MAX_NEWTON = 12
STEP_TOL = 1e-11
#: Special points are located to this scaled arclength (the unknowns' scale is their range/50:
#: 2e-12 of a unit is ~1e-13 of the range).
LOCATE_TOL = 1e-12
#: A step is refused when the tangent turns by more than this between two points (cos):
#: beyond it the corrector may have jumped to another branch.
MIN_COS = 0.97


class Problem(Protocol):
    """What the core needs of a problem: its residual and Jacobian in the unknowns u (the
    problem's own units), the scale of each unknown, the residual tolerance, the test
    functions by name, and whether a point is admissible (inside the domain the problem is
    valid on)."""

    scale: np.ndarray
    residual_tol: float

    def residual(self, u: np.ndarray) -> np.ndarray: ...

    def jacobian(self, u: np.ndarray) -> np.ndarray: ...

    def tests(self, u: np.ndarray, tangent: np.ndarray) -> dict[str, float]: ...


@dataclass
class Point:
    """A point of a traced curve: the unknowns u (problem units), the unit tangent in scaled
    unknowns, and the test functions' values there."""

    u: np.ndarray
    tangent: np.ndarray
    tests: dict[str, float]


@dataclass
class Located:
    """A special point: the test function that changed sign, the point, and the index of the
    accepted point after which it lies."""

    test: str
    point: Point
    after: int


@dataclass
class Trace:
    """A traced curve: its points, the special points located on it, why it stopped, and the
    corrector's cost (Newton iterations, residual evaluations)."""

    points: list[Point] = field(default_factory=list)
    special: list[Located] = field(default_factory=list)
    status: str = "running"
    message: str = ""
    newton_iterations: int = 0


@dataclass(frozen=True)
class Settings:
    """Step control in scaled arclength: first, smallest and largest step, and the most
    points of one curve."""

    h0: float = 0.05
    h_min: float = 1e-7
    h_max: float = 1.0
    max_points: int = 2000


def _scaled_jacobian(problem: Problem, u: np.ndarray) -> np.ndarray:
    return np.asarray(problem.jacobian(u), float) * problem.scale[None, :]


def tangent(problem: Problem, u: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """The unit tangent at u in scaled unknowns: the null vector of F'(u), oriented along
    ``previous`` (or with a positive last component, the parameter, when there is none)."""
    a = _scaled_jacobian(problem, u)
    # the null vector of an m x (m+1) matrix: the last right singular vector
    _, _, vt = np.linalg.svd(a)
    t = vt[-1]
    ref = previous if previous is not None else np.eye(len(t))[-1]
    if float(np.dot(t, ref)) < 0:
        t = -t
    return t / np.linalg.norm(t)


def correct(
    problem: Problem, u_pred: np.ndarray, t: np.ndarray, anchor: np.ndarray, h: float, count: list | None = None
) -> np.ndarray | None:
    """Newton's method on F(v) = 0 with the arclength condition t . (v - anchor)/scale = h
    from ``u_pred``; the corrected v, or None when it does not converge."""
    v = u_pred.copy()
    s = problem.scale
    for _ in range(MAX_NEWTON):
        f = np.asarray(problem.residual(v), float)
        if not np.all(np.isfinite(f)):
            return None
        g = float(np.dot(t, (v - anchor) / s)) - h
        a = np.vstack([_scaled_jacobian(problem, v), t])
        if not np.all(np.isfinite(a)):
            return None
        try:
            dv = np.linalg.solve(a, -np.append(f, g))
        except np.linalg.LinAlgError:
            return None
        v = v + dv * s
        if count is not None:
            count[0] += 1
        if np.max(np.abs(dv)) < getattr(problem, "step_tol", STEP_TOL) * (1 + np.max(np.abs(v / s))):
            f = np.asarray(problem.residual(v), float)
            if np.all(np.isfinite(f)) and np.max(np.abs(f)) <= problem.residual_tol:
                return v
    f = np.asarray(problem.residual(v), float)
    if np.all(np.isfinite(f)) and np.max(np.abs(f)) <= problem.residual_tol:
        return v
    return None


def newton(problem: Problem, u0: np.ndarray, fixed: int = -1) -> np.ndarray | None:
    """A point of the curve near u0 with unknown ``fixed`` (the parameter by default) held:
    how a branch's first point is put on the curve."""
    v = u0.astype(float).copy()
    keep = np.eye(len(v))[fixed]
    for _ in range(MAX_NEWTON * 2):
        f = np.asarray(problem.residual(v), float)
        a = np.vstack([np.asarray(problem.jacobian(v), float), keep])
        try:
            dv = np.linalg.solve(a, -np.append(f, 0.0))
        except np.linalg.LinAlgError:
            return None
        if not np.all(np.isfinite(dv)):
            return None
        v = v + dv
        if np.max(np.abs(dv / problem.scale)) < getattr(problem, "step_tol", STEP_TOL) * 10:
            break
    f = np.asarray(problem.residual(v), float)
    return v if np.all(np.isfinite(f)) and np.max(np.abs(f)) <= problem.residual_tol else None


def _locate(problem: Problem, a: Point, b: Point, h: float, name: str, count: list) -> Point | None:
    """The zero of test ``name`` between accepted points a and b (b at scaled arclength h
    along a's tangent), by Brent's method on the arclength, each trial corrected."""
    from scipy.optimize import brentq

    cache: dict[float, Point] = {}

    def g(s: float) -> float:
        if s <= 0:
            return a.tests[name]
        if s >= h:
            return b.tests[name]
        v = correct(problem, a.u + s * a.tangent * problem.scale, a.tangent, a.u, s, count)
        if v is None:
            raise _NoPoint
        t = tangent(problem, v, a.tangent)
        cache[s] = Point(v, t, problem.tests(v, t))
        return cache[s].tests[name]

    try:
        s = brentq(g, 0.0, h, xtol=LOCATE_TOL, rtol=4 * np.finfo(float).eps, maxiter=100)
    except (_NoPoint, ValueError, RuntimeError):
        return None
    if s not in cache:
        g(s) if 0 < s < h else None
    return cache.get(s, b if s >= h else a)


class _NoPoint(Exception):
    """A trial point of a location did not converge."""


def trace(
    problem: Problem,
    u0: np.ndarray,
    direction: np.ndarray | None,
    settings: Settings,
    stop: Callable[[Point], str | None],
    on_point: Callable[[Point], None] | None = None,
    located: Callable[[Located], str | None] | None = None,
) -> Trace:
    """Trace the curve through u0 (a point on it) in the direction of ``direction`` (scaled;
    default: increasing last unknown). ``stop(point)`` returns a reason to end at that point
    (the parameter left its range, the point left the problem's domain) or None;
    ``located(special)`` may end the curve at a special point (a boundary) by returning a
    reason. KeyboardInterrupt ends the trace with status ``interrupted`` and what was traced."""
    out = Trace()
    count = [0]
    try:
        t = tangent(problem, u0, direction)
        p = Point(u0, t, problem.tests(u0, t))
        out.points.append(p)
        if on_point:
            on_point(p)
        h = settings.h0
        while len(out.points) < settings.max_points:
            before = count[0]
            v = correct(problem, p.u + h * p.tangent * problem.scale, p.tangent, p.u, h, count)
            t_new = tangent(problem, v, p.tangent) if v is not None else None
            if v is None or t_new is None or float(np.dot(t_new, p.tangent)) < MIN_COS:  # t_new is None when v is
                h *= 0.5
                if h < settings.h_min:
                    out.status, out.message = "stopped", "the corrector did not converge at the smallest step"
                    return out
                continue
            iterations = count[0] - before
            q = Point(v, t_new, problem.tests(v, t_new))
            found = []
            for name in q.tests:
                ga, gb = p.tests.get(name, math.nan), q.tests[name]
                if math.isfinite(ga) and math.isfinite(gb) and ga * gb < 0:
                    sp_ = _locate(problem, p, q, h, name, count)
                    if sp_ is not None:
                        found.append(Located(name, sp_, len(out.points) - 1))
            # in the order met along the step
            found.sort(key=lambda s: float(np.dot((s.point.u - p.u) / problem.scale, p.tangent)))
            for loc in found:
                out.special.append(loc)
                ended = located(loc) if located is not None else None
                if ended:
                    out.points.append(loc.point)
                    # the end of the range is where a curve is done; anything else ends it early
                    out.status, out.message = ("done" if loc.test.startswith("end:") else "ended"), ended
                    return out
            out.points.append(q)
            if on_point:
                on_point(q)
            reason = stop(q)
            if reason:
                out.status, out.message = "done", reason
                return out
            p = q
            h = min(settings.h_max, h * 1.6) if iterations <= 3 else (h * 0.6 if iterations >= 7 else h)
        out.status, out.message = "stopped", f"reached the most points of a curve ({settings.max_points})"
        return out
    except KeyboardInterrupt:
        out.status, out.message = "interrupted", "interrupted: the curve so far is kept"
        return out
    finally:
        out.newton_iterations = count[0]
