"""Metrics of a Run over a time window: mode, period, peaks, per-cycle open/closed times.

Oscillations are compared by invariants (period, peaks, equilibrium), not by raw traces that
drift in phase. Crossing times are linearly interpolated between the back end's own points.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from analog.model import modes
from analog.model.params import ParameterError, ValveParams
from analog.backends.result import Run, ValveTrace
from analog.results.files import json_safe

OSCILLATION = "oscillation"
REGULATION = modes.REGULATION
OPEN = modes.FULLY_OPEN
CLOSED = modes.CLOSED
MODES = (OSCILLATION, REGULATION, OPEN, CLOSED)
#: the modes named by the final dome position (``steady_mode``)
STEADY_MODES = (REGULATION, OPEN, CLOSED)

#: Peak-to-peak Delta p (kPa) over the window above which a run counts as oscillating. The
#: relaxation cycles of the paper swing by tens of kPa; settling spirals end far below this.
OSCILLATION_THRESHOLD_KPA = 1.0
#: The mode of a window that holds switching of the dome but fewer than two cycles, or that ends
#: between the folds of Eq. 19 where every equilibrium is a saddle: neither a steady state nor a
#: measurable oscillation (a run too short for its window).
UNDETERMINED = "undetermined"


@dataclass(frozen=True)
class Metrics:
    """Summary of a window [t_from_s, t_to_s]: pressures in kPa, x in mm, times in s.

    ``period_s`` is the median interval between upward crossings of mid-level Delta p
    (NaN when not oscillating); ``t_open_cycles_s``/``t_closed_cycles_s`` are the times with x
    above / below x_open in each complete cycle of the window (the paper's Fig. 2F) and
    ``t_open_s``/``t_closed_s`` their medians, NaN when the valve never switches.
    """

    mode: str
    period_s: float
    n_cycles: int
    dp_max_kpa: float
    dp_min_kpa: float
    dp_final_kpa: float
    x_final_mm: float
    q_out_final_slpm: float
    t_open_s: float
    t_closed_s: float
    t_from_s: float
    t_to_s: float
    t_open_cycles_s: tuple[float, ...] = ()
    t_closed_cycles_s: tuple[float, ...] = ()
    note: str = ""

    def as_dict(self) -> dict:
        """Plain dict with JSON-safe values (``files.json_safe``: NaN -> None, tuples -> lists)."""
        return json_safe(asdict(self))


def crossings(t: np.ndarray, y: np.ndarray, level: float, direction: int) -> np.ndarray:
    """Interpolated times where y crosses ``level`` upward (+1) or downward (-1)."""
    s = y - level
    if direction > 0:
        idx = np.flatnonzero((s[:-1] <= 0) & (s[1:] > 0))
    else:
        idx = np.flatnonzero((s[:-1] > 0) & (s[1:] <= 0))
    frac = s[idx] / (s[idx] - s[idx + 1])
    return t[idx] + frac * (t[idx + 1] - t[idx])


def compute_metrics(result: "Run | ValveTrace", valve: ValveParams, t_from_s: float | None = None,
                    t_to_s: float | None = None,
                    threshold_kpa: float = OSCILLATION_THRESHOLD_KPA) -> Metrics:
    """Metrics of ``result`` over [t_from_s, t_to_s] (default: the last half of the run)."""
    if not result.ok or len(result.t_s) < 2:
        nan = float("nan")
        return Metrics("failed", nan, 0, nan, nan, nan, nan, nan, nan, nan, nan, nan)
    t = result.t_s
    t_to = float(t[-1]) if t_to_s is None else float(t_to_s)
    t_from = 0.5 * (float(t[0]) + t_to) if t_from_s is None else float(t_from_s)
    m = (t >= t_from) & (t <= t_to)
    if not m.any():  # one point is enough for a steady state that a solver crossed in one step
        raise ParameterError(f"window: [{t_from:g}, {t_to:g}] s holds no point of a run "
                             f"over [{float(t[0]):g}, {float(t[-1]):g}] s")
    tw, dp, x = t[m], result.dp_kpa[m], result.x_mm[m]
    dp_max, dp_min = float(dp.max()), float(dp.min())
    period, n_cycles, t_open, t_closed = float("nan"), 0, float("nan"), float("nan")
    t_open_list: list[float] = []
    t_closed_list: list[float] = []
    ups = crossings(tw, dp, 0.5 * (dp_max + dp_min), +1)
    oscillating = dp_max - dp_min > threshold_kpa and len(ups) >= 2
    if oscillating:
        mode = OSCILLATION
        periods = np.diff(ups)
        period, n_cycles = float(np.median(periods)), len(periods)
        opens = crossings(tw, x, valve.x_open_mm, +1)
        closes = crossings(tw, x, valve.x_open_mm, -1)
        t_open_list = [float(c - o) for o in opens for c in closes[closes > o][:1]]
        t_closed_list = [float(o - c) for c in closes for o in opens[opens > c][:1]]
        if t_open_list:
            t_open = float(np.median(t_open_list))
        if t_closed_list:
            t_closed = float(np.median(t_closed_list))
    else:
        switches = len(crossings(tw, x, valve.x_open_mm, +1)) + len(crossings(tw, x, valve.x_open_mm, -1))
        if switches:   # the dome opened or closed in the window: no steady state, too few cycles
            mode = UNDETERMINED
            note = (f"the dome crossed x_open {switches} time(s) in [{t_from:g}, {t_to:g}] s but the window "
                    "holds fewer than two cycles: run longer or move the window")
            return Metrics(mode, period, n_cycles, dp_max, dp_min, float(dp[-1]), float(x[-1]),
                           float(result.q_out_slpm[m][-1]), t_open, t_closed, t_from, t_to, note=note)
        mode = steady_mode(valve, float(x[-1]))
        if mode == UNDETERMINED:
            b = modes.mode_bounds(valve)
            note = (f"the run ends at x = {float(x[-1]):.4g} mm, between the folds of Eq. 19 (x+ = "
                    f"{b.regulation_end_mm:.4g}, x- = {b.open_start_mm:.4g} mm) where every equilibrium is a "
                    "saddle: not a steady state; run longer")
            return Metrics(mode, period, n_cycles, dp_max, dp_min, float(dp[-1]), float(x[-1]),
                           float(result.q_out_slpm[m][-1]), t_open, t_closed, t_from, t_to, note=note)
    return Metrics(mode, period, n_cycles, dp_max, dp_min, float(dp[-1]), float(x[-1]),
                   float(result.q_out_slpm[m][-1]), t_open, t_closed, t_from, t_to,
                   tuple(t_open_list), tuple(t_closed_list))


def steady_mode(valve: ValveParams, x_mm: float) -> str:
    """Mode of a steady state at dome position ``x_mm`` (mm), by ``model.modes``: closed at or
    below x_open, regulation up to the Q+ fold of Eq. 19, fully open from the Q- fold
    (Sec. 4.2); between the folds only saddles exist, so a run ending there is undetermined."""
    branch = modes.equilibrium_mode(valve, x_mm)
    return UNDETERMINED if branch == modes.SADDLE else branch
