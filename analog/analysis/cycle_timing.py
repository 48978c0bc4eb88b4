"""The timing of a circuit's periodic orbit: when each valve opens, for how long, how often per
period, the lags between valves, and each node's pressure swing.

Phase zero is the reference valve's opening (its dome crossing x_open upward, where its laws
switch to the open branch) that precedes the shooting section; every time is given in s after
it and as a fraction of the period. The openings and closings are the kernel's x_open events,
which it lands on exactly (the event sample has x = x_open), so their times are those events'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ValveTiming:
    """One valve over one period: its openings' phases (s after phase zero, and as fractions of
    the period), how long each stays open (s), and ``state``: ``switching`` (it opens and
    closes), ``never opens`` or ``open throughout``."""

    valve: str
    state: str
    opens_at_s: tuple
    opens_at_fraction: tuple
    open_for_s: tuple

    @property
    def openings(self) -> int:
        """Openings per period."""
        return len(self.opens_at_s)

    def as_dict(self) -> dict:
        """Plain floats for JSON."""
        return {
            "valve": self.valve,
            "state": self.state,
            "openings_per_period": self.openings,
            "opens_at_s": [float(v) for v in self.opens_at_s],
            "opens_at_fraction": [float(v) for v in self.opens_at_fraction],
            "open_for_s": [float(v) for v in self.open_for_s],
        }


@dataclass(frozen=True)
class NodeSwing:
    """One node's pressure over the period: minimum and maximum (kPa), and when the maximum
    falls (s after phase zero)."""

    node: str
    p_min_kpa: float
    p_max_kpa: float
    max_at_s: float

    def as_dict(self) -> dict:
        """Plain floats for JSON."""
        return {
            "node": self.node,
            "p_min_kpa": float(self.p_min_kpa),
            "p_max_kpa": float(self.p_max_kpa),
            "max_at_s": float(self.max_at_s),
        }


@dataclass(frozen=True)
class CycleTiming:
    """Per valve and per node timing of a period, with phase zero the opening of
    ``reference`` (``t_zero_s`` s after the section); ``lags_s`` maps ``a->b`` to how long before
    valve b's first opening valve a last opened (s, in [0, period)): in the sequencer, v2 opens
    0.12 s after v1's second opening of the period."""

    reference: str
    period_s: float
    t_zero_s: float
    valves: tuple
    nodes: tuple
    lags_s: dict

    def as_dict(self) -> dict:
        """Plain floats for JSON."""
        return {
            "reference": self.reference,
            "period_s": float(self.period_s),
            "t_zero_s": float(self.t_zero_s),
            "valves": [v.as_dict() for v in self.valves],
            "nodes": [n.as_dict() for n in self.nodes],
            "lags_s": {k: float(v) for k, v in self.lags_s.items()},
        }


def _crossings(t: np.ndarray, x: np.ndarray, x_open: float):
    """Times (s) where x goes above x_open (openings) and back to it (closings)."""
    is_open = x > x_open
    up = np.flatnonzero(~is_open[:-1] & is_open[1:])
    down = np.flatnonzero(is_open[:-1] & ~is_open[1:])

    def at(idx):
        a, b = x[idx] - x_open, x[idx + 1] - x_open
        w = np.where(b != a, -a / np.where(b != a, b - a, 1.0), 0.0)
        return t[idx] + w * (t[idx + 1] - t[idx])

    return at(up), at(down)


def cycle_timing(
    t: np.ndarray,
    y: np.ndarray,
    state_names: list,
    valve_names: list,
    switch_index: list,
    x_open_mm: list,
    reference: str,
) -> CycleTiming:
    """The timing of one period sampled at t (s, from the section at 0 to the period at t[-1])
    with states y (states x samples); ``reference``'s opening before the section is phase zero."""
    period = float(t[-1] - t[0])
    events = {v: _crossings(t, y[i], xo) for v, i, xo in zip(valve_names, switch_index, x_open_mm)}
    ref_up = events[reference][0]
    # the reference's last opening in the period is the one just before the section (at T)
    t_zero = float(ref_up[-1]) if len(ref_up) else 0.0

    def phase(tt):
        return np.mod(np.asarray(tt) - t_zero, period)

    valves = []
    first = {}
    for v, i, xo in zip(valve_names, switch_index, x_open_mm):
        ups, downs = events[v]
        if len(ups) == 0:
            state = "open throughout" if np.all(y[i] > xo) else "never opens"
            valves.append(ValveTiming(v, state, (), (), ()))
            continue
        ph = np.sort(phase(ups))
        closes = np.sort(phase(downs))
        durations = []
        for a in ph:
            later = closes[closes > a]
            durations.append(float((later[0] if len(later) else closes[0] + period) - a))
        first[v] = float(ph[0])
        valves.append(
            ValveTiming(
                v, "switching", tuple(float(a) for a in ph), tuple(float(a / period) for a in ph), tuple(durations)
            )
        )
    nodes = []
    for i, name in enumerate(state_names):
        if name.startswith("p("):
            k = int(np.argmax(y[i]))
            nodes.append(NodeSwing(name[2:-1], float(y[i].min()), float(y[i].max()), float(phase(t[k]))))
    opens = {v.valve: np.array(v.opens_at_s) for v in valves if v.opens_at_s}
    lags = {f"{a}->{b}": float(np.min(np.mod(first[b] - opens[a], period))) for a in opens for b in opens if a != b}
    return CycleTiming(reference, period, t_zero, tuple(valves), tuple(nodes), lags)
