"""Time profiles of inputs and schedules: a constant or a piecewise-linear list of points.

One profile feeds both back ends: ngspice gets ``DC v`` or ``PWL(t1 v1 t2 v2 ...)``, scipy
evaluates the same points by linear interpolation and restarts its integration at every corner
(``breakpoints``), so neither back end steps over a kink.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

from analog.model.params import ParameterError
from analog.model.checks import check_number

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True)
class Profile:
    """A value over time: ``points`` ((t_s, value), ...) with strictly increasing times,
    held constant before the first and after the last point. One point is a constant."""

    points: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if not self.points:
            raise ParameterError("profile: needs at least one point")
        pts = []
        for i, pt in enumerate(self.points):
            if not isinstance(pt, (tuple, list)) or len(pt) != 2:
                raise ParameterError(f"profile point {i}: expected [t_s, value], got {pt!r}")
            pts.append(
                (
                    check_number(f"profile point {i} time", pt[0], nonneg=True),
                    check_number(f"profile point {i} value", pt[1]),
                )
            )
        for (t0, _), (t1, _) in zip(pts, pts[1:]):
            if not t1 > t0:
                hint = f"; a step needs an edge, e.g. [{t0:g}, before], [{t0 + 1e-3:g}, after]" if t1 == t0 else ""
                raise ParameterError(f"profile: times must increase strictly, got {t0} then {t1}{hint}")
        object.__setattr__(self, "points", tuple(pts))

    # derived from the checked points on first use (cached in the instance, so the ODE's calls
    # pay one attribute look-up, as before); numpy is imported here, by the back ends' calls, not
    # with the module: a listing of the element kinds loads no numpy
    @cached_property
    def _t(self) -> np.ndarray:
        import numpy as np

        return np.array([p[0] for p in self.points])

    @cached_property
    def _v(self) -> np.ndarray:
        import numpy as np

        return np.array([p[1] for p in self.points])

    @cached_property
    def _times(self) -> list[float]:
        return [p[0] for p in self.points]

    @classmethod
    def constant(cls, value: float) -> Profile:
        """A constant profile."""
        return cls(((0.0, value),))

    @classmethod
    def pulse(cls, base: float, value: float, t_on_s: float, t_off_s: float, edge_s: float) -> Profile:
        """``base``, then ``value`` from t_on to t_off, with linear edges of ``edge_s`` seconds
        (a finite edge keeps both back ends on the same, continuous schedule)."""
        edge_s = check_number("edge_s", edge_s, positive=True)
        if not t_off_s > t_on_s + edge_s:
            raise ParameterError(f"pulse: needs t_off > t_on + edge, got {t_on_s}, {t_off_s}, {edge_s}")
        pts = [(t_on_s, base), (t_on_s + edge_s, value), (t_off_s, value), (t_off_s + edge_s, base)]
        if t_on_s > 0:
            pts.insert(0, (0.0, base))
        return cls(tuple(pts))

    @property
    def is_constant(self) -> bool:
        """True when the value never changes."""
        first = self.points[0][1]
        return all(v == first for _, v in self.points)

    def __call__(self, t_s: float) -> float:
        """Value at time t_s (linear interpolation; held at the ends). Scalar and cheap: the
        ODE calls it on every right-hand-side evaluation."""
        pts = self.points
        if len(pts) == 1 or t_s <= pts[0][0]:
            return pts[0][1]
        if t_s >= pts[-1][0]:
            return pts[-1][1]
        i = bisect.bisect_right(self._times, t_s)
        (t0, v0), (t1, v1) = pts[i - 1], pts[i]
        return v0 + (v1 - v0) * (t_s - t0) / (t1 - t0)

    def breakpoints(self) -> tuple[float, ...]:
        """Times of the corners (where the slope changes), s."""
        return () if self.is_constant else tuple(float(t) for t, _ in self.points)

    def max_abs(self) -> float:
        """Largest |value|."""
        return float(max(abs(v) for _, v in self.points))


def profile_from(what: str, spec) -> Profile:
    """A Profile from a scene value: a number (constant) or a list of [t_s, value] points."""
    if isinstance(spec, Profile):
        return spec
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return Profile.constant(check_number(what, spec))
    if isinstance(spec, list):
        try:
            return Profile(tuple(tuple(p) if isinstance(p, list) else p for p in spec))
        except ParameterError as exc:
            raise ParameterError(f"{what}: {exc}") from None
    raise ParameterError(f"{what}: expected a number or a list of [t_s, value] points, got {spec!r}")
