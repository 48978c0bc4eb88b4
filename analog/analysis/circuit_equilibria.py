"""Steady states of any circuit: every valve branch combination, at frozen inputs.

The single valve has its equilibria in closed form along Eq. 19 (``equilibria.py``); a circuit
of several valves, chambers and restrictions has not. Here the assembled ODE of the circuit
(``backends/ode/assemble``: the same sympy laws as every back end, with the analytic Jacobian)
is solved for rhs(y) = 0 on each combination of valve branches, with each valve's dome position
held on its branch's side of x_open (closed: x <= x_open; open: x > x_open), by a damped Newton
iteration from many starting guesses. The eigenvalues of the Jacobian at each root give its
stability (stable when every real part is < 0, Sec. 5 of the paper), and each valve's mode
follows from its dome position and that stability (``model.modes.state_mode``: closed,
regulation, open, or saddle/unstable for an open valve in a state with a growing direction).

A root search finds steady states; it cannot prove there are no others. The guesses are the
caller's (a transient's end, its mean over a cycle) plus spread points: per valve, dome
positions over its branch, with the node pressures set so that each valve's pressure difference
holds its dome there (dp = p_S(x), Eq. 15 at rest).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from analog.backends.ode.assemble import CircuitOde
from analog.circuit.circuit import Circuit
from analog.circuit.elements.valve import Valve
from analog.model import physics as ph
from analog.model.modes import ZERO_EIGENVALUE_REL, mode_bounds, state_mode
from analog.model.numeric import ValveFunctions
from analog.model.spring import spring_extrema
from analog.analysis.equilibria import classify

#: Newton stops when every rate is below this (kPa/s for pressures, mm/s for dome positions):
#: far below any rate a transient shows, far above the rounding of rates of ~1e3.
RESIDUAL_TOL = 1e-8
MAX_ITERATIONS = 200
#: Two roots are one steady state when every state agrees to this, relative to 1 + |y|.
SAME_ROOT_REL = 1e-7
#: Spread guesses per valve: closed, and open beyond the last fold; the most tried on one combination.
SPREAD_OPEN = 5
SPREAD_CLOSED = 3
MAX_GUESSES = 300
# ZERO_EIGENVALUE_REL (model.modes): an eigenvalue this small against the largest one is zero,
# the steady state is not isolated (a line of them, e.g. a node no flow reaches when its valves
# are closed); the modes treat such a direction as neutral.

LIMIT_NOTE = (
    "a root search from many starting points (the transient's end and spread points on every "
    "branch combination): it finds steady states but cannot prove there are no others"
)


@dataclass(frozen=True)
class SteadyState:
    """One steady state of a circuit: the valve branch combination it lies on, the state
    (``state_names`` order: node pressures kPa, dome positions mm), the Jacobian's eigenvalues
    (1/s), their kind, each valve's mode by its dome position and the state's stability
    (``model.modes.state_mode``), and the largest remaining rate (kPa/s or mm/s)."""

    branches: tuple[str, ...]
    y: tuple[float, ...]
    eigenvalues: tuple[complex, ...]
    kind: str
    modes: tuple[str, ...]
    residual: float
    isolated: bool

    @property
    def stable(self) -> bool:
        """Every eigenvalue in the open left half plane (and the steady state isolated)."""
        return self.isolated and all(ev.real < 0 for ev in self.eigenvalues)

    def as_dict(self, state_names: Sequence[str], valve_names: Sequence[str]) -> dict:
        """Plain dict for JSON: the state by name, branches and modes by valve."""
        return {
            "state": dict(zip(state_names, self.y)),
            "branches": dict(zip(valve_names, self.branches)),
            "modes": dict(zip(valve_names, self.modes)),
            "kind": self.kind,
            "stable": self.stable,
            "isolated": self.isolated,
            "residual": self.residual,
            "eigenvalues": [[ev.real, ev.imag] for ev in self.eigenvalues],
        }


@dataclass(frozen=True)
class Combination:
    """What the search did on one branch combination: guesses tried and steady states found."""

    branches: tuple[str, ...]
    n_guesses: int
    n_found: int


def kind_of(eigenvalues: Sequence[complex]) -> str:
    """Name a steady state from its eigenvalues (1/s): the planar names of the single-valve
    analysis for two states, otherwise stable/unstable node or spiral, or a saddle with its
    number of unstable directions."""
    ev = list(eigenvalues)
    scale = max((abs(e) for e in ev), default=0.0)
    if any(abs(e) <= ZERO_EIGENVALUE_REL * scale for e in ev):
        return "not isolated (zero eigenvalue)"
    if len(ev) == 2:
        return classify(tuple(ev))
    spiral = any(abs(e.imag) > 1e-12 * max(1.0, abs(e)) for e in ev)
    n_unstable = sum(e.real > 0 for e in ev)
    if n_unstable == 0:
        return "stable spiral" if spiral else "stable node"
    if n_unstable == len(ev):
        return "unstable spiral" if spiral else "unstable node"
    return f"saddle ({n_unstable} unstable)"


def combinations(n_valves: int) -> list[tuple[str, ...]]:
    """Every branch combination of ``n_valves`` valves, all closed first."""
    return [tuple(c) for c in itertools.product((ph.CLOSED, ph.OPEN), repeat=n_valves)]


class _Bounds:
    """The side of x_open each valve's dome keeps on one combination (closed: x <= x_open,
    open: x > x_open, kept a hair above so the open laws apply)."""

    def __init__(self, ode: CircuitOde, branches: Sequence[str]):
        self.index = np.array(ode.switch_index, int)
        xo = np.array(ode.x_open_mm, float)
        is_open = np.array([b == ph.OPEN for b in branches])
        hair = 1e-9 * np.maximum(1.0, np.abs(xo))
        self.lo = np.where(is_open, xo + hair, -np.inf)
        self.hi = np.where(is_open, np.inf, xo)

    def project(self, y: np.ndarray) -> np.ndarray:
        out = y.copy()
        out[self.index] = np.clip(out[self.index], self.lo, self.hi)
        return out


def newton(rhs, jac, t_s: float, y0: np.ndarray, bounds: _Bounds) -> tuple[np.ndarray, float] | None:
    """A root of rhs(t_s, y) near ``y0`` by damped Newton steps with the analytic Jacobian,
    each step halved until the rates shrink and kept on the combination's side of x_open;
    least squares where the Jacobian is singular. (root, largest rate) or None."""
    y = bounds.project(np.asarray(y0, float))
    f = np.asarray(rhs(t_s, y), float)
    norm = float(np.max(np.abs(f)))
    for _ in range(MAX_ITERATIONS):
        if not math.isfinite(norm):
            return None
        if norm < RESIDUAL_TOL:
            return y, norm
        j = np.asarray(jac(t_s, y), float)
        try:
            step = np.linalg.solve(j, -f)
        except np.linalg.LinAlgError:
            step = np.linalg.lstsq(j, -f, rcond=None)[0]
        if not np.all(np.isfinite(step)):
            return None
        lam = 1.0
        while lam > 1e-10:
            trial = bounds.project(y + lam * step)
            ft = np.asarray(rhs(t_s, trial), float)
            nt = float(np.max(np.abs(ft)))
            if math.isfinite(nt) and nt < norm:
                break
            lam *= 0.5
        else:
            return None  # no step reduces the rates: no root this way (or one on x_open's edge)
        y, f, norm = trial, ft, nt
    return (y, norm) if norm < RESIDUAL_TOL else None


def _spread_positions(valve, branch: str) -> np.ndarray:
    """Dome positions (mm) over a branch: the rest position up to x_open when closed; when
    open, x_open, the folds of Eq. 19 and the points between them (each monotone piece of
    Q_eq(x) holds at most one root of the single valve), then on to beyond the open curve's
    pressure minimum (the range ``equilibria.py`` scans)."""
    xo = valve.x_open_mm
    if branch == ph.CLOSED:
        return np.linspace(min(-valve.h0_mm, xo), xo, SPREAD_CLOSED)
    b = mode_bounds(valve)
    hi = max(spring_extrema(valve, ph.OPEN).x_min_mm, xo) + 4 * valve.h0_mm
    edge = xo + 1e-6 * max(1.0, abs(xo))
    marks = np.unique([edge] + [m for m in (b.saddle_start_mm, b.saddle_end_mm, b.open_start_mm) if m > edge])
    between = 0.5 * (marks[:-1] + marks[1:])
    beyond = np.linspace(marks[-1], hi, SPREAD_OPEN)[1:]
    return np.unique(np.concatenate([marks, between, beyond]))


def spread_guesses(ode: CircuitOde, branches: Sequence[str], base: np.ndarray, t_s: float) -> list[np.ndarray]:
    """Starting points on one combination: dome positions spread over each valve's branch
    (all products, or a fixed random choice of ``MAX_GUESSES`` of them), node pressures moved
    from ``base`` by the least change that gives each valve dp = p_S(x) (its dome at rest)."""
    circuit: Circuit = ode.circuit
    valves = [cast(Valve, circuit.element(n)) for n in ode.valve_names]  # each names a valve
    grids = [_spread_positions(v.valve, b) for v, b in zip(valves, branches)]
    combos = list(itertools.product(*grids))
    if len(combos) > MAX_GUESSES:
        pick = np.random.default_rng(0).choice(len(combos), MAX_GUESSES, replace=False)
        combos = [combos[i] for i in sorted(pick)]
    index = {name: i for i, name in enumerate(ode.state_names)}
    a = np.zeros((len(valves), len(ode.state_names)))
    known = np.zeros(len(valves))
    for k, v in enumerate(valves):
        for node, sign in ((v.inlet, 1.0), (v.outlet, -1.0)):
            name = f"p({node})"
            if name in index:
                a[k, index[name]] = sign
            else:  # the atmosphere or a pressure source: a known pressure at t_s
                known[k] += sign * float(ode.trace(name, np.array([t_s]), base[:, None])[0])
    out = []
    for xs in combos:
        y = base.copy()
        y[ode.switch_index] = xs
        target = np.array(
            [
                ValveFunctions(v.valve).scalar(b)["spring_pressure"](0.0, x, *ValveFunctions(v.valve).args)
                for v, b, x in zip(valves, branches, xs)
            ]
        )
        y += np.linalg.lstsq(a, target - known - a @ y, rcond=None)[0]
        out.append(y)
    return out


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(np.abs(a - b) <= SAME_ROOT_REL * (1.0 + np.abs(a))))


def steady_states(
    ode: CircuitOde, t_s: float, guesses: Sequence[np.ndarray] = ()
) -> tuple[list[SteadyState], list[Combination]]:
    """Every steady state found of the circuit's ODE with its inputs frozen at time ``t_s``
    (s), on every valve branch combination, from ``guesses`` (states in ``ode.state_names``
    order) and spread points; ordered by combination, then by state. See the module docstring
    for what a root search can and cannot say."""
    found: list[SteadyState] = []
    report = []
    valves = [cast(Valve, ode.circuit.element(n)) for n in ode.valve_names]  # each names a valve
    bases = [np.asarray(g, float) for g in guesses] or [ode.y0.copy()]
    for branches in combinations(len(ode.valve_names)):
        rhs, jac = ode.functions(branches)
        bounds = _Bounds(ode, branches)
        starts = list(bases) + [ode.y0.copy()]
        for base in bases[:1]:
            starts += spread_guesses(ode, branches, base, t_s)
        roots: list[tuple[np.ndarray, float]] = []
        for start in starts:
            res = newton(rhs, jac, t_s, start, bounds)
            if res is not None and not any(_same(res[0], r) for r, _ in roots):
                roots.append(res)
        roots.sort(key=lambda r: tuple(r[0]))
        for y, norm in roots:
            eig = np.linalg.eigvals(np.asarray(jac(t_s, y), float)).astype(complex)
            ev = tuple(sorted(eig, key=lambda z: (z.real, z.imag)))
            kind = kind_of(ev)
            modes = tuple(state_mode(v.valve, float(y[k]), ev) for v, k in zip(valves, ode.switch_index))
            found.append(
                SteadyState(
                    tuple(branches),
                    tuple(float(v) for v in y),
                    ev,
                    kind,
                    modes,
                    norm,
                    not kind.startswith("not isolated"),
                )
            )
        report.append(Combination(tuple(branches), len(starts), len(roots)))
    return found, report
