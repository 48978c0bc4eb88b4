"""Error metrics that suit a relaxation oscillator with switching: invariants, not raw traces.

Why not pointwise trace errors alone: a period error of 1e-4 puts a trace 1e-4 of a period out
of phase per cycle, so after a few cycles |dp(t) - dp_ref(t)| is dominated by the phase drift
at the steep snap-through fronts (where dp falls by ~70 kPa in a few ms) and says nothing about
whether the limit cycle itself is right. So errors are measured on invariants (period, per-cycle
peaks and troughs, open/closed times, the first opening time, an equilibrium) and on one cycle
of the waveform *after phase alignment*.

All features of a candidate are taken from the back end's own time points (no interpolation
onto a grid), with two refinements that apply equally to every back end: crossing
times are interpolated linearly between the two points around the crossing
(``analog.results.metrics.crossings``), and a sampled extremum is refined by the parabola through it and
its two neighbours, so that a method is not charged for where its output points happen to lie.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from analog.results.metrics import OSCILLATION, compute_metrics, crossings
from analog.model.params import ValveParams
from analog.backends.result import Run, ValveTrace

#: Metric names, in the order of the CSV columns.
METRICS = ("period", "peak", "trough", "peaks", "switching", "first_open", "equilibrium", "waveform")


@dataclass(frozen=True)
class Features:
    """Invariants of a run over a window [t_from_s, t_to_s]: times in s, pressures in kPa, x in mm.

    ``peak_kpa``/``trough_kpa`` are medians over complete cycles of each cycle's maximum and
    minimum of dp; ``t_open_s``/``t_closed_s`` medians of the time per cycle with x above /
    below x_open; ``t_first_open_s`` the first upward crossing of x_open in the whole run.
    Entries that do not apply (no oscillation, never opens) are NaN.
    """

    mode: str
    period_s: float
    peak_kpa: float
    trough_kpa: float
    t_open_s: float
    t_closed_s: float
    t_first_open_s: float
    dp_final_kpa: float
    x_final_mm: float
    up_crossings_s: tuple[float, ...]
    mid_level_kpa: float

    def as_dict(self) -> dict:
        """Plain dict (the crossing list left out)."""
        d = asdict(self)
        d.pop("up_crossings_s")
        return d


def refined_extremum(t: np.ndarray, y: np.ndarray, i: int) -> float:
    """Value at the vertex of the parabola through samples i-1, i, i+1 (the sample itself at
    the ends or when the three points are not convex/concave around it)."""
    if i <= 0 or i >= len(y) - 1:
        return float(y[i])
    t0, t1, t2 = t[i - 1] - t[i], 0.0, t[i + 1] - t[i]
    y0, y1, y2 = y[i - 1], y[i], y[i + 1]
    denom = (t0 - t1) * (t0 - t2) * (t1 - t2)
    if denom == 0:
        return float(y1)
    a = (t2 * (y1 - y0) + t1 * (y0 - y2) + t0 * (y2 - y1)) / denom
    b = (t2 * t2 * (y0 - y1) + t1 * t1 * (y2 - y0) + t0 * t0 * (y1 - y2)) / denom
    if a == 0:
        return float(y1)
    tv = -b / (2 * a)
    if not (t0 <= tv <= t2):
        return float(y1)
    c = y1 - a * t1 * t1 - b * t1
    return float(a * tv * tv + b * tv + c)


def features(result: Run | ValveTrace, valve: ValveParams, t_from_s: float, t_to_s: float) -> Features:
    """Features of ``result`` over the window (the mode as ``analog.results.metrics`` classifies it)."""
    m = compute_metrics(result, valve, t_from_s, t_to_s)
    nan = float("nan")
    if m.mode == "failed":
        return Features("failed", nan, nan, nan, nan, nan, nan, nan, nan, (), nan)
    t, dp, x = result.t_s, result.dp_kpa, result.x_mm
    opens_all = crossings(t, x, valve.x_open_mm, +1)
    first_open = float(opens_all[0]) if len(opens_all) else nan
    w = (t >= t_from_s) & (t <= t_to_s)
    tw, dpw = t[w], dp[w]
    mid = 0.5 * (float(dpw.max()) + float(dpw.min()))
    ups = crossings(tw, dpw, mid, +1)
    peak = trough = nan
    # a run that located its turning points on its dense solution (the compiled back end)
    # carries the extrema as samples; a parabola through irregular neighbours would move them
    exact = bool(result.stats.get("turning_points"))
    if m.mode == OSCILLATION and len(ups) >= 2:
        peaks, troughs = [], []
        for a, b in zip(ups[:-1], ups[1:]):
            idx = np.flatnonzero((tw >= a) & (tw <= b))
            if len(idx) < 3:
                continue
            i_max = idx[np.argmax(dpw[idx])]
            i_min = idx[np.argmin(dpw[idx])]
            if exact:
                peaks.append(float(dpw[i_max]))
                troughs.append(float(dpw[i_min]))
            else:
                peaks.append(refined_extremum(tw, dpw, int(i_max)))
                troughs.append(refined_extremum(tw, dpw, int(i_min)))
        if peaks:
            peak, trough = float(np.median(peaks)), float(np.median(troughs))
    return Features(
        m.mode,
        m.period_s,
        peak,
        trough,
        m.t_open_s,
        m.t_closed_s,
        first_open,
        m.dp_final_kpa,
        m.x_final_mm,
        tuple(float(u) for u in ups),
        mid,
    )


def _worst(*values: float) -> float:
    """The largest of the values that are not NaN (NaN when all are)."""
    real = [v for v in values if not math.isnan(v)]
    return max(real) if real else float("nan")


def _rel(a: float, b: float) -> float:
    """|a - b| / |b|, NaN when either is NaN."""
    if math.isnan(a) or math.isnan(b):
        return float("nan")
    return abs(a - b) / abs(b) if b != 0 else abs(a - b)


def waveform_error(result: Run, ref_dense, ref: Features, t_from_s: float, t_to_s: float, scale_kpa: float) -> float:
    """RMS of dp - dp_ref over one cycle after phase alignment, divided by ``scale_kpa``.

    Oscillation: the candidate's last complete cycle in the window, starting at its upward
    mid-level crossing u_c, is shifted onto the reference's crossing u_r nearest to it, and its
    own points are compared with the reference's dense solution at t - u_c + u_r over one
    reference period. Steady modes: the candidate's points over the window, without shift.
    ``ref_dense(t) -> (dp, x)`` evaluates the reference.
    """
    if not result.ok:
        return float("nan")
    t, dp = result.t_s, result.dp_kpa
    if math.isnan(ref.period_s):
        w = (t >= t_from_s) & (t <= t_to_s)
        ref_dp, _ = ref_dense(t[w])
        return float(np.sqrt(np.mean((dp[w] - ref_dp) ** 2)) / scale_kpa)
    w = (t >= t_from_s) & (t <= t_to_s)
    ups = crossings(t[w], dp[w], ref.mid_level_kpa, +1)
    if len(ups) < 2 or not ref.up_crossings_s:
        return float("nan")
    u_c = float(ups[-2])
    u_r = min(ref.up_crossings_s, key=lambda u: abs(u - u_c))
    cyc = (t >= u_c) & (t <= u_c + ref.period_s)
    ref_dp, _ = ref_dense(t[cyc] - u_c + u_r)
    return float(np.sqrt(np.mean((dp[cyc] - ref_dp) ** 2)) / scale_kpa)


def errors(
    result: Run, valve: ValveParams, ref: Features, ref_dense, t_from_s: float, t_to_s: float
) -> dict[str, float]:
    """Relative errors of ``result`` against the reference, one per name in ``METRICS``.

    period, peak, trough, t_open/t_closed ("switching", the worse of the two), first opening
    time: relative to the reference value. "peaks" is the worse of peak and trough.
    "equilibrium" (steady cases): the worse of dp_final and x_final relative to the reference's
    final state. "waveform": see ``waveform_error``, scaled by the reference's peak-to-peak
    dp (oscillation) or its final dp (steady). A run that fails, or lands in another mode than
    the reference, gets ``inf`` everywhere: it is not a less accurate answer, it is a wrong one.
    """
    cand = features(result, valve, t_from_s, t_to_s)
    if cand.mode != ref.mode:
        return {k: float("inf") for k in METRICS}
    out = {k: float("nan") for k in METRICS}
    if ref.mode == OSCILLATION:
        out["period"] = _rel(cand.period_s, ref.period_s)
        out["peak"] = _rel(cand.peak_kpa, ref.peak_kpa)
        out["trough"] = _rel(cand.trough_kpa, ref.trough_kpa)
        out["peaks"] = _worst(out["peak"], out["trough"])
        out["switching"] = _worst(_rel(cand.t_open_s, ref.t_open_s), _rel(cand.t_closed_s, ref.t_closed_s))
        scale = ref.peak_kpa - ref.trough_kpa
    else:
        out["equilibrium"] = _worst(_rel(cand.dp_final_kpa, ref.dp_final_kpa), _rel(cand.x_final_mm, ref.x_final_mm))
        scale = abs(ref.dp_final_kpa)
    out["first_open"] = _rel(cand.t_first_open_s, ref.t_first_open_s)
    out["waveform"] = waveform_error(result, ref_dense, ref, t_from_s, t_to_s, scale)
    return out


def headline(errs: dict[str, float], mode: str) -> float:
    """The one number a case is ranked by: for an oscillation the worst of period and peaks
    (the study's target), for a steady mode the equilibrium error."""
    if mode == OSCILLATION:
        return _worst(errs["period"], errs["peaks"])
    return errs["equilibrium"]
