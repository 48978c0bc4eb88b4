"""The residuals the continuation core traces, on one valve branch combination of a circuit.

- ``EquilibriumProblem``: F(y; λ) = 0 in (y, μ), μ the parameter's coordinate (λ itself, or
  log λ for a parameter whose range spans decades, such as damping). Tests along it: ``LP``
  (the parameter's component of the tangent: it changes sign at a fold), ``H`` (the
  bialternate product ∏_{i<j}(λ_i + λ_j) of the Jacobian's eigenvalues: zero where a pair sums
  to zero, a Hopf point when the pair is complex, a neutral saddle when it is real), and one
  ``BEB:<valve>`` per valve (x − x_open: zero where the equilibrium reaches the valve's
  switching surface, a boundary equilibrium), plus the ends of the parameter's range.
- ``HopfProblem``: F = 0 and the bialternate product = 0 in (y, μ1, μ2): the Hopf curve in two
  parameters. Tests: ``BT`` (κ, the product of the critical pair: ω² on the Hopf curve, −κ² on
  the neutral saddle curve past a Bogdanov-Takens point), ``GH`` (the first Lyapunov
  coefficient: a generalised Hopf / Bautin point where it vanishes), boundaries and range ends.
- ``FoldProblem``: F = 0 and det F_y = 0 in (y, μ1, μ2): the fold curve. Tests: ``CP`` (the
  fold's quadratic coefficient: a cusp where it vanishes), ``BT`` (the product of the other
  eigenvalues: a second zero eigenvalue), boundaries and range ends.

The augmented rows' derivatives are central differences of exact Jacobians (step ``FD_REL``
of each unknown's scale): their error is O(step²) ~ 1e-12 relative, far below the corrector's
tolerance. Units: y as the ODE's states (kPa, mm), λ in the parameter's field units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Iterable, Sequence

import numpy as np

from analog.analysis.continuation.family import Family
from analog.analysis.continuation.lyapunov import first_lyapunov

#: Central-difference step of the augmented rows, relative to each unknown's scale.
FD_REL = 1e-6
#: Points per unit of the parameter's range: the scale of a parameter coordinate is its range / 50.
SCALE_DIVISIONS = 50.0


@dataclass(frozen=True)
class Axis:
    """A parameter axis: name (``<element>__<field>``), label (as the user spelt it), range
    [lo, hi] in the field's units, and whether it is traced in log λ (a positive range
    spanning more than two decades)."""

    name: str
    label: str
    lo: float
    hi: float
    log: bool

    @classmethod
    def of(cls, name: str, label: str, lo: float, hi: float) -> Axis:
        """An axis, in log coordinates when 0 < lo and hi/lo > 100 (damping over decades)."""
        a, b = min(lo, hi), max(lo, hi)
        return cls(name, label, a, b, a > 0 and b / a > 100)

    def mu(self, value: float) -> float:
        """The coordinate of ``value``."""
        return math.log(value) if self.log else value

    def value(self, mu: float) -> float:
        """The parameter's value at coordinate ``mu``."""
        return math.exp(mu) if self.log else mu

    def dvalue(self, mu: float) -> float:
        """d value / d mu."""
        return math.exp(mu) if self.log else 1.0

    @property
    def scale(self) -> float:
        """One unit of scaled arclength along this axis: its coordinate range / 50."""
        return (self.mu(self.hi) - self.mu(self.lo)) / SCALE_DIVISIONS

    def range_tests(self, mu: float) -> dict[str, float]:
        """Tests that change sign where the coordinate leaves [lo, hi]."""
        return {f"end:{self.label}:lo": mu - self.mu(self.lo), f"end:{self.label}:hi": self.mu(self.hi) - mu}


def bialternate(ev: Iterable[complex]) -> float:
    """∏_{i<j} (λ_i + λ_j), real for a real matrix; 1 for one state (no pair)."""
    prod = complex(1.0)
    ev = list(ev)
    for i in range(len(ev)):
        for j in range(i + 1, len(ev)):
            prod *= ev[i] + ev[j]
    return float(prod.real)


def critical_pair(ev: Iterable[complex]) -> tuple[complex, complex]:
    """The pair of eigenvalues whose sum is smallest in modulus (the Hopf or neutral pair)."""
    ev = list(ev)
    best = min(
        ((i, j) for i in range(len(ev)) for j in range(i + 1, len(ev))), key=lambda ij: abs(ev[ij[0]] + ev[ij[1]])
    )
    return ev[best[0]], ev[best[1]]


def null_vectors(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit right and left null vectors (of the eigenvalue nearest 0) of a real matrix."""
    ev, vec = np.linalg.eig(a)
    q = np.real(vec[:, int(np.argmin(np.abs(ev)))])
    evt, vect = np.linalg.eig(a.T)
    p = np.real(vect[:, int(np.argmin(np.abs(evt)))])
    return q / np.linalg.norm(q), p / np.linalg.norm(p)


class _OnCombination:
    """Shared parts: the family, the branch combination, the fixed parameters."""

    scale: np.ndarray  # each unknown's (core.Problem.scale), set by each problem's __init__

    def __init__(self, family: Family, branches: Sequence[str], axes: Sequence[Axis], fixed: Sequence[float]):
        self.family = family
        self.branches = tuple(branches)
        self.axes = list(axes)
        self.fixed = list(fixed)  # the values of the family's parameters not traced here
        self.n = family.n
        self.residual_tol = 1e-7

    def params(self, u: np.ndarray) -> list[float]:
        """The family's parameters at u (traced ones from u's tail, the rest fixed)."""
        traced = [ax.value(float(m)) for ax, m in zip(self.axes, u[self.n : self.n + len(self.axes)])]
        return traced + self.fixed

    def boundary_tests(self, y: np.ndarray, params: Sequence[float]) -> dict[str, float]:
        xo = self.family.x_open(params)
        return {f"BEB:{v}": float(y[k] - x) for v, k, x in zip(self.family.valve_names, self.family.switch_index, xo)}

    def f(self, u: np.ndarray) -> np.ndarray:
        return self.family.rates(self.branches, u[: self.n], self.params(u))

    def f_jacobian(self, u: np.ndarray) -> np.ndarray:
        """[F_y, F_mu1, (F_mu2)]."""
        p = self.params(u)
        cols = [self.family.jacobian(self.branches, u[: self.n], p)]
        for i, ax in enumerate(self.axes):
            d = self.family.parameter_derivative(self.branches, u[: self.n], p, i)
            cols.append((d * ax.dvalue(float(u[self.n + i])))[:, None])
        return np.hstack(cols)

    def eigenvalues(self, u: np.ndarray) -> np.ndarray:
        j = self.family.jacobian(self.branches, u[: self.n], self.params(u))
        return np.linalg.eigvals(j) if np.all(np.isfinite(j)) else np.full(self.n, np.nan)

    def _row_derivative(self, g, u: np.ndarray) -> np.ndarray:
        row = np.empty(len(u))
        for i in range(len(u)):
            e = np.zeros(len(u))
            e[i] = FD_REL * self.scale[i]
            row[i] = (g(u + e) - g(u - e)) / (2 * e[i])
        return row


class EquilibriumProblem(_OnCombination):
    """Equilibria on one branch combination in one parameter (see the module docstring)."""

    def __init__(self, family: Family, branches: Sequence[str], axis: Axis, fixed: Sequence[float] = ()):
        super().__init__(family, branches, [axis], fixed)
        self.axis = axis
        self.scale = np.append(np.ones(self.n), axis.scale)

    def residual(self, u: np.ndarray) -> np.ndarray:
        return self.f(u)

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        return self.f_jacobian(u)

    def tests(self, u: np.ndarray, tangent: np.ndarray) -> dict[str, float]:
        ev = self.eigenvalues(u)
        out = {"LP": float(tangent[-1]), "H": bialternate(ev) if self.n > 1 else math.nan}
        out.update(self.boundary_tests(u[: self.n], self.params(u)))
        out.update(self.axis.range_tests(float(u[-1])))
        return out


class HopfProblem(_OnCombination):
    """The Hopf curve in two parameters (see the module docstring)."""

    def __init__(self, family: Family, branches: Sequence[str], axes: Sequence[Axis], fixed: Sequence[float] = ()):
        super().__init__(family, branches, axes, fixed)
        self.scale = np.concatenate([np.ones(self.n), [ax.scale for ax in axes]])

    def _g(self, u: np.ndarray) -> float:
        ev = self.eigenvalues(u)
        return bialternate(ev) if np.all(np.isfinite(ev)) else math.nan

    def residual(self, u: np.ndarray) -> np.ndarray:
        return np.append(self.f(u), self._g(u))

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        return np.vstack([self.f_jacobian(u), self._row_derivative(self._g, u)])

    def lyapunov(self, u: np.ndarray) -> tuple[float, float]:
        """(l1, ω) at u."""
        p = self.params(u)
        a = self.family.jacobian(self.branches, u[: self.n], p)
        second, third = self.family.derivative_tensors(self.branches, u[: self.n], p)
        return first_lyapunov(a, second, third)

    def tests(self, u: np.ndarray, tangent: np.ndarray) -> dict[str, float]:
        a, b = critical_pair(self.eigenvalues(u))
        kappa = float((a * b).real)
        out = {"BT": kappa, "GH": self.lyapunov(u)[0] if kappa > 0 else math.nan}
        out.update(self.boundary_tests(u[: self.n], self.params(u)))
        for ax, m in zip(self.axes, u[self.n :]):
            out.update(ax.range_tests(float(m)))
        return out


class FoldProblem(_OnCombination):
    """The fold curve in two parameters (see the module docstring)."""

    def __init__(self, family: Family, branches: Sequence[str], axes: Sequence[Axis], fixed: Sequence[float] = ()):
        super().__init__(family, branches, axes, fixed)
        self.scale = np.concatenate([np.ones(self.n), [ax.scale for ax in axes]])
        self._q_ref: tuple[np.ndarray, np.ndarray] | None = None  # (q, p) at the last point

    def _g(self, u: np.ndarray) -> float:
        j = self.family.jacobian(self.branches, u[: self.n], self.params(u))
        return float(np.linalg.det(j)) if np.all(np.isfinite(j)) else math.nan

    def residual(self, u: np.ndarray) -> np.ndarray:
        return np.append(self.f(u), self._g(u))

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        return np.vstack([self.f_jacobian(u), self._row_derivative(self._g, u)])

    def cusp_coefficient(self, u: np.ndarray) -> float:
        """The fold's quadratic coefficient ⟨p, B(q, q)⟩/2 with unit null vectors q (right) and
        p (left), each kept in the orientation of the last point so the sign is continuous along
        the curve. (Normalising p by p · q instead, as for the normal form, would flip its sign at
        a Bogdanov-Takens point, where p · q = 0: a false cusp.)"""
        p = self.params(u)
        a = self.family.jacobian(self.branches, u[: self.n], p)
        second, _ = self.family.derivative_tensors(self.branches, u[: self.n], p)
        q, left = null_vectors(a)
        if self._q_ref is None:
            self._q_ref = (q, left)
        q = q if float(np.dot(q, self._q_ref[0])) >= 0 else -q
        left = left if float(np.dot(left, self._q_ref[1])) >= 0 else -left
        self._q_ref = (q, left)
        return float(np.dot(left, np.einsum("ijk,j,k->i", second, q, q)) / 2)

    def tests(self, u: np.ndarray, tangent: np.ndarray) -> dict[str, float]:
        ev = sorted(self.eigenvalues(u), key=abs)
        out = {"BT": float(np.prod(ev[1:]).real) if self.n > 1 else math.nan, "CP": self.cusp_coefficient(u)}
        out.update(self.boundary_tests(u[: self.n], self.params(u)))
        for ax, m in zip(self.axes, u[self.n :]):
            out.update(ax.range_tests(float(m)))
        return out
