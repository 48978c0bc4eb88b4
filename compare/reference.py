"""Reference solutions: far tighter than anything studied, with the x_open crossings located.

The reference integrates each branch of Eqs. 14-15 with its own smooth right-hand side
(the circuit ODE of ``analog.backends.ode.assemble``, rendered from ``analog.model.physics``), stops exactly at the
x_open crossing (a terminal event) and restarts on the other branch, like the scipy back end,
but keeps every segment's dense output so that it can be evaluated anywhere: the waveform error
compares a candidate's own points with it, and the reference's peaks and troughs are taken from
a fine resampling of it rather than from wherever its steps happened to land.

Default: DOP853 at rtol 1e-13 (the study cases are only mildly stiff: |lambda| ~ A_v/b * dp_S/dx
~ 1e3 /s against a period of 0.5-1.2 s, and DOP853 is ten times cheaper than Radau here).
``convergence`` shows how much halving the tolerance moves the features; the study reports
that beside its smallest error.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import brentq

from analog.backends.ode.assemble import assemble
from analog.backends.ode.integrate import integrate
from analog.circuit.single_valve import single_valve_circuit
from analog.model.numeric import ValveFunctions
from analog.model.params import InitialState, ValveSystem
from analog.backends.result import ValveTrace
from analog.backends.settings import ScipySettings

from .errors import Features, features

#: Reference integrator settings. atol in kPa and mm (both states are O(1..100)).
REF_METHOD = "DOP853"
REF_RTOL = 1e-13
REF_ATOL = 1e-12
#: Spacing of the resampling the reference's features are taken from, s.
FINE_DT_S = 2e-5


@dataclass
class Reference:
    """A reference run: its raw ValveTrace, the dense segments and its features over the window."""

    system: ValveSystem
    start: InitialState
    duration_s: float
    t_from_s: float
    t_to_s: float
    method: str
    rtol: float
    result: ValveTrace
    features: Features
    wall_s: float
    _bounds: np.ndarray | None = field(repr=False, default=None)
    _segments: list = field(repr=False, default_factory=list)

    def dense(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        """(dp kPa, x mm) of the reference at times ``t_s`` (array), from the dense output of the
        segment each time falls in."""
        t = np.atleast_1d(np.asarray(t_s, float))
        t = np.clip(t, 0.0, self.duration_s)
        assert self._bounds is not None  # reference() builds it with its segments' bounds
        idx = np.clip(np.searchsorted(self._bounds, t, side="right") - 1, 0, len(self._segments) - 1)
        dp, x = np.empty(t.shape), np.empty(t.shape)
        for k in np.unique(idx):
            m = idx == k
            y = self._segments[k](t[m])
            dp[m], x[m] = y[0], y[1]
        return dp, x


def _integrate(system: ValveSystem, start: InitialState, duration_s: float, method: str, rtol: float, atol: float):
    """The back end's branch-wise integration (x_open events, restarts, chatter guard) with
    dense output kept; returns (segments, bounds, t, y)."""
    run = integrate(
        assemble(single_valve_circuit(system, start)),
        duration_s,
        ScipySettings(method=method, rtol=rtol, atol=atol),
        dense_output=True,
    )
    if run.status != "ok":
        raise RuntimeError(f"reference ({method}, rtol {rtol:g}) failed: {run.message}")
    return run.segments, run.bounds, run.t, run.y


def reference(
    system: ValveSystem,
    start: InitialState,
    duration_s: float,
    t_from_s: float,
    t_to_s: float,
    method: str = REF_METHOD,
    rtol: float = REF_RTOL,
    atol: float = REF_ATOL,
) -> Reference:
    """Compute the reference run and its features over [t_from_s, t_to_s]."""
    t0 = time.perf_counter()
    segments, bounds, t, y = _integrate(system, start, duration_s, method, rtol, atol)
    fns = ValveFunctions(system.valve)
    raw = ValveTrace(
        "reference",
        t,
        y[0],
        y[1],
        fns.flow_slpm(y[0], y[1]),
        time.perf_counter() - t0,
        stats={"method": method, "rtol": rtol, "segments": len(segments)},
    )
    ref = Reference(
        system,
        start,
        duration_s,
        t_from_s,
        t_to_s,
        method,
        rtol,
        raw,
        features=None,  # type: ignore[arg-type]  # filled in below, from the reference's own dense output
        wall_s=raw.wall_s,
        _bounds=bounds,
        _segments=segments,
    )
    # Features over the window from a uniform fine resampling (the reference's own steps are
    # long and uneven); the first opening, before the window, from the raw points, whose event
    # points lie on x_open itself.
    fine_t = np.linspace(t_from_s, t_to_s, int(round((t_to_s - t_from_s) / FINE_DT_S)) + 1)
    dp, x = ref.dense(fine_t)
    fine = ValveTrace("reference", fine_t, dp, x, fns.flow_slpm(dp, x), raw.wall_s)
    feats = replace(
        features(fine, system.valve, t_from_s, t_to_s),
        t_first_open_s=features(raw, system.valve, t_from_s, t_to_s).t_first_open_s,
    )
    if not np.isnan(feats.t_open_s):
        t_open, t_closed = _switching_times(ref, fine_t, x, system.valve.x_open_mm)
        feats = replace(feats, t_open_s=t_open, t_closed_s=t_closed)
    if not np.isnan(feats.peak_kpa):
        peak, trough = _extrema(ref, fine_t, dp, feats.up_crossings_s)
        feats = replace(feats, peak_kpa=peak, trough_kpa=trough)
    ref.features = feats
    return ref


def _extrema(ref: Reference, t: np.ndarray, dp: np.ndarray, ups) -> tuple[float, float]:
    """Median per-cycle maximum and minimum of Delta p (kPa), each found on the dense output by
    a bounded search around the best sample of the fine grid: a parabola through grid samples
    leaves an error of about 1e-6 relative at the peak, which the compiled back end (whose
    turning points lie on its own dense solution) resolves."""
    from scipy.optimize import minimize_scalar

    peaks: list[float] = []
    troughs: list[float] = []
    for a, b in zip(ups[:-1], ups[1:]):
        idx = np.flatnonzero((t >= a) & (t <= b))
        if len(idx) < 3:
            continue
        for i, sign, out in ((idx[np.argmax(dp[idx])], -1.0, peaks), (idx[np.argmin(dp[idx])], 1.0, troughs)):
            lo, hi = t[max(i - 1, 0)], t[min(i + 1, len(t) - 1)]
            r = minimize_scalar(
                lambda tt, sign=sign: sign * float(ref.dense(np.array([tt]))[0][0]),
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": 1e-13},
            )
            found = sign * r.fun  # the extremum's value; never worse than the best sample
            out.append(max(found, dp[i]) if sign < 0 else min(found, dp[i]))
    return float(np.median(peaks)), float(np.median(troughs))


def _switching_times(ref: Reference, t: np.ndarray, x: np.ndarray, x_open: float) -> tuple[float, float]:
    """Median open and closed times per cycle (s), as ``analog.results.metrics`` pairs them, with each
    x_open crossing located by root finding on the dense output instead of by linear
    interpolation (which is only second order where x curves fast, at the snap)."""
    s = x - x_open

    def roots(mask) -> np.ndarray:
        return np.array(
            [
                brentq(lambda tt: float(ref.dense(tt)[1][0]) - x_open, t[i], t[i + 1], xtol=1e-15)
                for i in np.flatnonzero(mask)
            ]
        )

    opens = roots((s[:-1] <= 0) & (s[1:] > 0))
    closes = roots((s[:-1] > 0) & (s[1:] <= 0))
    t_open = [c - o for o in opens for c in closes[closes > o][:1]]
    t_closed = [o - c for c in closes for o in opens[opens > c][:1]]
    nan = float("nan")
    return (float(np.median(t_open)) if t_open else nan, float(np.median(t_closed)) if t_closed else nan)


#: Feature fields compared by ``convergence``.
CONVERGENCE_FIELDS = (
    "period_s",
    "peak_kpa",
    "trough_kpa",
    "t_open_s",
    "t_closed_s",
    "t_first_open_s",
    "dp_final_kpa",
    "x_final_mm",
)


def convergence(ref: Reference) -> dict[str, float]:
    """Relative change of each feature when the reference's rtol (and atol) is halved.

    The reference is trusted to the largest of these; errors reported below it are at the
    reference's own floor.
    """
    half = reference(
        ref.system, ref.start, ref.duration_s, ref.t_from_s, ref.t_to_s, ref.method, ref.rtol / 2, REF_ATOL / 2
    )
    out = {}
    for name in CONVERGENCE_FIELDS:
        a, b = getattr(ref.features, name), getattr(half.features, name)
        out[name] = float("nan") if (np.isnan(a) or np.isnan(b)) else abs(a - b) / max(abs(b), 1e-300)
    return out
