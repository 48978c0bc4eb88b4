"""Metrics of a Run over a time window: mode, period, peaks, per-cycle open/closed times.

Oscillations are compared by invariants (period, peaks, equilibrium), not by raw traces that
drift in phase. Crossing times are linearly interpolated between the back end's own points.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from analog.model import mode_names
from analog.model.params import ParameterError, ValveParams
from analog.backends.result import Run, ValveTrace
from analog.results.files import json_safe

OSCILLATION = "oscillation"
REGULATION = mode_names.REGULATION
OPEN = mode_names.FULLY_OPEN
CLOSED = mode_names.CLOSED
MODES = (OSCILLATION, REGULATION, OPEN, CLOSED)
#: the modes named by the final dome position (``steady_mode``)
STEADY_MODES = (REGULATION, OPEN, CLOSED)

#: Peak-to-peak Delta p (kPa) over the window above which a run counts as oscillating. The
#: relaxation cycles of the paper swing by tens of kPa; settling spirals end far below this.
OSCILLATION_THRESHOLD_KPA = 1.0
#: The mode of a window that holds switching of the dome but fewer than two of its cycles, or that
#: ends on the saddle stretch of Eq. 19 (between the folds): neither a steady state nor a
#: measurable oscillation (a run too short for its window).
UNDETERMINED = "undetermined"


@dataclass(frozen=True, kw_only=True)
class Metrics:
    """Summary of a window [t_from_s, t_to_s]: pressures in kPa, x in mm, times in s.

    ``period_s`` is the median interval between upward crossings of mid-level Delta p
    (NaN when not oscillating); ``t_open_cycles_s``/``t_closed_cycles_s`` are the times with x
    above / below x_open in each complete cycle of the window (the paper's Fig. 2F) and
    ``t_open_s``/``t_closed_s`` their medians, NaN when the valve never switches. Built by
    keyword only (fifteen fields, most of them floats: a positional slip would go unseen).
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


def valve_params_of(view: ValveTrace, valve: ValveParams | None = None) -> ValveParams:
    """The valve parameters the metrics of ``view`` use: those of the run's circuit (a view from
    ``Run.valve``); ``valve`` is needed only for a trace made by hand, and when both are there
    they must agree (other parameters would silently give other numbers). ParameterError
    otherwise."""
    own = view.params
    if valve is None:
        if own is None:
            raise ParameterError(
                "valve: this trace carries no valve parameters (made by hand, not by a run): "
                "pass them, compute_metrics(trace, valve_params)"
            )
        return own
    if not isinstance(valve, ValveParams):
        raise ParameterError(f"valve: expected ValveParams, got {type(valve).__name__}")
    if own is not None and valve != own:
        differ = [
            f"{k} = {getattr(valve, k)!r} (the run's valve: {getattr(own, k)!r})"
            for k in own.__dataclass_fields__
            if getattr(valve, k) != getattr(own, k)
        ]
        raise ParameterError(
            "valve: the parameters given are not those of the run's valve: "
            + "; ".join(differ)
            + "; leave them out, compute_metrics(run.valve(name))"
        )
    return valve


def compute_metrics(
    result: Run | ValveTrace,
    valve: ValveParams | None = None,
    t_from_s: float | None = None,
    t_to_s: float | None = None,
    threshold_kpa: float = OSCILLATION_THRESHOLD_KPA,
) -> Metrics:
    """Metrics of ``result`` (a valve's view ``run.valve(name)``, or a Run of one valve) over
    [t_from_s, t_to_s] (s; default: the last half of the run). The valve's parameters come from
    the run's circuit (``valve_params_of``: ``valve`` only for a trace made by hand).

    The mode follows what the valve itself does in the window (docs/model.md, "Modes"):
    ``closed`` when its dome never rises above x_open (no flow passes, whatever Delta p does,
    e.g. driven by other valves); ``oscillation`` when Delta p swings by more than
    ``threshold_kpa`` (kPa) over two cycles or more and the dome opens at least twice (a
    relaxation cycle) or stays open throughout (a cycle on the open branch); ``undetermined``
    when the dome switches but fewer than two cycles of its own fit the window; otherwise the
    steady mode of where the dome rests (``steady_mode``)."""
    if not result.ok or len(result.t_s) < 2:
        nan = float("nan")
        return Metrics(
            mode="failed",
            period_s=nan,
            n_cycles=0,
            dp_max_kpa=nan,
            dp_min_kpa=nan,
            dp_final_kpa=nan,
            x_final_mm=nan,
            q_out_final_slpm=nan,
            t_open_s=nan,
            t_closed_s=nan,
            t_from_s=nan,
            t_to_s=nan,
        )
    view = result.valve() if isinstance(result, Run) else result
    params = valve_params_of(view, valve)
    t = view.t_s
    t_to = float(t[-1]) if t_to_s is None else float(t_to_s)
    t_from = 0.5 * (float(t[0]) + t_to) if t_from_s is None else float(t_from_s)
    m = (t >= t_from) & (t <= t_to)
    if not m.any():  # one point is enough for a steady state that a solver crossed in one step
        raise ParameterError(
            f"window: [{t_from:g}, {t_to:g}] s holds no point of a run over [{float(t[0]):g}, {float(t[-1]):g}] s"
        )
    tw, dp, x = t[m], view.dp_kpa[m], view.x_mm[m]
    xo = params.x_open_mm
    dp_max, dp_min = float(dp.max()), float(dp.min())
    period, n_cycles, t_open, t_closed = float("nan"), 0, float("nan"), float("nan")
    t_open_list: list[float] = []
    t_closed_list: list[float] = []
    ups = crossings(tw, dp, 0.5 * (dp_max + dp_min), +1)
    opens, closes = crossings(tw, x, xo, +1), crossings(tw, x, xo, -1)
    dp_cycles = dp_max - dp_min > threshold_kpa and len(ups) >= 2
    switching = len(opens) + len(closes) > 0

    def out(mode, note="", cycles=((), ())):
        return Metrics(
            mode=mode,
            period_s=period,
            n_cycles=n_cycles,
            dp_max_kpa=dp_max,
            dp_min_kpa=dp_min,
            dp_final_kpa=float(dp[-1]),
            x_final_mm=float(x[-1]),
            q_out_final_slpm=float(view.q_out_slpm[m][-1]),
            t_open_s=t_open,
            t_closed_s=t_closed,
            t_from_s=t_from,
            t_to_s=t_to,
            t_open_cycles_s=tuple(cycles[0]),
            t_closed_cycles_s=tuple(cycles[1]),
            note=note,
        )

    if not np.any(x > xo):  # the valve never opens: closed, even when Delta p swings
        note = ""
        if dp_max - dp_min > threshold_kpa:
            note = (
                f"Delta p swings by {dp_max - dp_min:.4g} kPa (driven by the rest of the circuit) but the dome "
                f"stays at or below x_open (max {float(x.max()):.4g} <= {xo:.4g} mm): no flow passes"
            )
        return out(CLOSED, note)
    if dp_cycles and (len(opens) >= 2 or not switching):
        periods = np.diff(ups)
        period, n_cycles = float(np.median(periods)), len(periods)
        t_open_list = [float(c - o) for o in opens for c in closes[closes > o][:1]]
        t_closed_list = [float(o - c) for c in closes for o in opens[opens > c][:1]]
        if t_open_list:
            t_open = float(np.median(t_open_list))
        if t_closed_list:
            t_closed = float(np.median(t_closed_list))
        return out(OSCILLATION, cycles=(t_open_list, t_closed_list))
    if switching:  # the dome opened or closed in the window: no steady state, too few cycles of its own
        note = (
            f"the dome crossed x_open {len(opens) + len(closes)} time(s) in [{t_from:g}, {t_to:g}] s "
            f"(opened {len(opens)} time(s)) but the window holds fewer than two cycles of the valve: run "
            "longer or move the window"
        )
        return out(UNDETERMINED, note)
    mode = steady_mode(params, float(x[-1]))
    if mode == UNDETERMINED:
        from analog.model import modes

        b = modes.mode_bounds(params)
        return out(
            mode,
            f"the run ends at x = {float(x[-1]):.4g} mm, on the saddle stretch of Eq. 19 (x+ = "
            f"{b.saddle_start_mm:.4g}, x- = {b.saddle_end_mm:.4g} mm) where dQ_eq/dx < 0 and a "
            "flow-fed valve's every equilibrium is a saddle: not a steady state; run longer",
        )
    return out(mode)


def steady_mode(valve: ValveParams, x_mm: float, bounds=None) -> str:
    """Mode of a transient that rests with the dome at ``x_mm`` (mm), by ``model.modes.branch_at``:
    closed at or below x_open, fully open from the open curve's pressure minimum (Sec. 4.1),
    regulation before it; on the saddle stretch of Eq. 19 (between the folds, dQ_eq/dx < 0)
    only saddles exist for a flow-fed valve, so a run resting there is undetermined.
    ``bounds``: the valve's ``modes.mode_bounds``, when the caller has them."""
    if bounds is None:
        from analog.model.modes import mode_bounds  # scipy and sympy: the equilibrium curve's folds

        bounds = mode_bounds(valve)
    branch = mode_names.branch_in(bounds, x_mm)
    return UNDETERMINED if branch == mode_names.SADDLE else branch
