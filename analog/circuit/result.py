"""The result of a circuit run, the same for both back ends.

``traces`` maps trace names to arrays on the back end's own time points: ``p(node)`` (kPa),
``x(valve)`` (mm), ``q(element)`` (SLPM through a valve, orifice, tube or pinch, inlet to
outlet), ``r(pinch)`` (the pinch's restriction). ``valve_view`` turns one valve's traces into
the single-valve ``Result`` so that ``metrics.compute_metrics`` applies unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..result import FAILED, OK, Result, _Status
from .names import ATMOSPHERE


@dataclass(frozen=True)
class CircuitResult(_Status):
    """A transient of a circuit: time (s), named traces, wall time (s), status and statistics."""

    backend: str
    t_s: np.ndarray
    traces: dict
    wall_s: float
    status: str = OK
    message: str = ""
    stats: dict = field(default_factory=dict)
    netlist: str | None = None

    def pressure(self, node: str) -> np.ndarray:
        """Pressure trace of a node, kPa (zeros for the atmosphere)."""
        if node == ATMOSPHERE:
            return np.zeros_like(self.t_s)
        return self.traces[f"p({node})"]

    def valve_view(self, valve) -> Result:
        """The single-valve Result of one ``elements.Valve``: Delta p = p(inlet) - p(outlet)."""
        if not self.ok:
            empty = np.empty(0)
            return Result(self.backend, empty, empty, empty, empty, self.wall_s, FAILED, self.message)
        dp = self.pressure(valve.inlet) - self.pressure(valve.outlet)
        return Result(self.backend, self.t_s, dp, self.traces[f"x({valve.name})"],
                      self.traces[f"q({valve.name})"], self.wall_s, self.status, self.message, self.stats)


def failed_circuit(backend: str, message: str, wall_s: float, netlist: str | None = None, **stats) -> CircuitResult:
    """An empty CircuitResult with status ``failed``."""
    return CircuitResult(backend, np.empty(0), {}, wall_s, FAILED, message, dict(stats), netlist)
