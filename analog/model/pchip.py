"""A monotone piecewise-cubic Hermite interpolant (pchip), as plain numbers.

The slopes are those of Fritsch and Butland (F. N. Fritsch, J. Butland, "A method for
constructing local monotone piecewise cubic interpolants", SIAM J. Sci. Stat. Comput. 5, 1984),
as ``scipy.interpolate.PchipInterpolator`` computes them: at an inner knot the weighted harmonic
mean of the two neighbouring secants, at an end the one-sided three-point estimate. One change,
for data that increase strictly (the only kind this package interpolates): an end slope is held
at or above ``floor`` (scipy sets it to 0 where the three-point estimate turns negative), so the
derivative of the interpolant stays > 0 everywhere (``min_slope``), not only >= 0.

The pieces are written out here (``Pieces``: knots, values, slopes and the cubic's coefficients
per interval), so that every back end evaluates the same polynomial: the element's laws build
their sympy expression from these numbers (``elements/actuator``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


def secants(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(y[k+1] - y[k]) / (x[k+1] - x[k]) per interval."""
    return np.diff(y) / np.diff(x)


def slopes(x: ArrayLike, y: ArrayLike, floor: Sequence[float] | None = None) -> np.ndarray:
    """Fritsch-Butland slopes at the knots of strictly increasing data (x and y increasing).

    ``floor``: lowest end slopes (first, last), each at most its end secant; default 0 as
    scipy. With two knots the interpolant is the straight line (both slopes the secant)."""
    xs, ys = np.asarray(x, float), np.asarray(y, float)
    h, delta = np.diff(xs), secants(xs, ys)
    if len(xs) == 2:
        return np.array([delta[0], delta[0]])
    d = np.empty(len(xs))
    # inner knots: the weighted harmonic mean of the two secants (all secants > 0 here)
    w1, w2 = 2 * h[1:] + h[:-1], h[1:] + 2 * h[:-1]
    d[1:-1] = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    lo = (0.0, 0.0) if floor is None else floor
    d[0] = _end_slope(h[0], h[1], delta[0], delta[1], lo[0])
    d[-1] = _end_slope(h[-1], h[-2], delta[-1], delta[-2], lo[1])
    return d


def _end_slope(h0: float, h1: float, delta0: float, delta1: float, floor: float) -> float:
    """scipy's three-point end slope, at least ``floor``. For increasing data it stays below
    2 delta0 (so scipy's 3 delta0 cap never acts); it may turn negative, where scipy takes 0."""
    d = ((2 * h0 + h1) * delta0 - h0 * delta1) / (h0 + h1)
    return max(d, floor)


@dataclass(frozen=True)
class Pieces:
    """The cubic on each interval [x[k], x[k+1]]: with t = x - x[k],
    y(x) = y[k] + t (d[k] + t (c2[k] + t c3[k])), dy/dx = d[k] + t (2 c2[k] + 3 c3[k] t)."""

    x: tuple[float, ...]
    y: tuple[float, ...]
    d: tuple[float, ...]
    c2: tuple[float, ...]
    c3: tuple[float, ...]

    def interval(self, x: np.ndarray) -> np.ndarray:
        """Index of the interval each x falls in (the end intervals beyond the knots)."""
        return np.clip(np.searchsorted(self.x, x, side="right") - 1, 0, len(self.x) - 2)

    def value(self, x) -> np.ndarray:
        """y(x) inside the knots; beyond them the straight line of the end slope."""
        x = np.asarray(x, float)
        k = self.interval(x)
        xk, yk, dk = (np.asarray(a)[k] for a in (self.x, self.y, self.d))
        t = x - xk
        inside = yk + t * (dk + t * (np.asarray(self.c2)[k] + t * np.asarray(self.c3)[k]))
        below = self.y[0] + self.d[0] * (x - self.x[0])
        above = self.y[-1] + self.d[-1] * (x - self.x[-1])
        return np.where(x < self.x[0], below, np.where(x > self.x[-1], above, inside))

    def slope(self, x) -> np.ndarray:
        """dy/dx; beyond the knots the end slope (constant)."""
        x = np.asarray(x, float)
        k = self.interval(x)
        t = x - np.asarray(self.x)[k]
        inside = np.asarray(self.d)[k] + t * (2 * np.asarray(self.c2)[k] + 3 * np.asarray(self.c3)[k] * t)
        return np.where(x < self.x[0], self.d[0], np.where(x > self.x[-1], self.d[-1], inside))

    def min_slope(self) -> tuple[float, int]:
        """(lowest dy/dx over all intervals, the interval where it is): at the knots or at the
        vertex of the quadratic dy/dx inside an interval."""
        k = int(np.argmin(self.d))
        best = (float(self.d[k]), min(k, len(self.x) - 2))  # a knot: the interval it starts (the last ends)
        for k in range(len(self.x) - 1):
            h = self.x[k + 1] - self.x[k]
            if self.c3[k] > 0:  # a minimum of d + 2 c2 t + 3 c3 t^2 at t = -c2 / (3 c3)
                t = -self.c2[k] / (3 * self.c3[k])
                if 0 < t < h:
                    v = self.d[k] + t * (2 * self.c2[k] + 3 * self.c3[k] * t)
                    if v < best[0]:
                        best = (float(v), k)
        return best


def pieces(x: ArrayLike, y: ArrayLike, floor: Sequence[float] | None = None) -> Pieces:
    """The monotone cubic through (x, y) with the ``slopes`` (see ``Pieces``)."""
    xa, ya = np.asarray(x, float), np.asarray(y, float)
    d = slopes(xa, ya, floor)
    h, delta = np.diff(xa), secants(xa, ya)
    c2 = (3 * delta - 2 * d[:-1] - d[1:]) / h
    c3 = (d[:-1] + d[1:] - 2 * delta) / h**2
    return Pieces(
        tuple(map(float, xa)), tuple(map(float, ya)), tuple(map(float, d)), tuple(map(float, c2)), tuple(map(float, c3))
    )
