"""One result type for both back ends, so every comparison and plot is back-end blind."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

OK = "ok"
FAILED = "failed"


class SimulationError(RuntimeError):
    """A back end did not finish the requested transient."""


class _Status:
    """``ok`` and ``raise_for_status`` for any result with ``backend``, ``status``, ``message``."""

    @property
    def ok(self) -> bool:
        """True when the back end finished the requested interval."""
        return self.status == OK

    def raise_for_status(self):
        """Return self when ok, else raise SimulationError with the back end's message."""
        if not self.ok:
            raise SimulationError(f"{self.backend} back end failed: {self.message}")
        return self


@dataclass(frozen=True)
class Result(_Status):
    """A transient of the single-valve circuit.

    ``t_s`` (s), ``dp_kpa`` (kPa, pressure difference over the valve), ``x_mm`` (mm, dome
    position) and ``q_out_slpm`` (SLPM, orifice flow) are equally long arrays on the back end's
    own time points (no interpolation; ngspice with UIC records no t = 0 row, so a SPICE
    result starts at its first step). ``stats`` holds solver statistics (steps, rejected
    steps, function and Jacobian evaluations, ngspice's own analysis time); ``wall_s`` is the
    wall time of the whole call, from netlist or ODE set-up to arrays in hand.
    """

    backend: str
    t_s: np.ndarray
    dp_kpa: np.ndarray
    x_mm: np.ndarray
    q_out_slpm: np.ndarray
    wall_s: float
    status: str = OK
    message: str = ""
    stats: dict = field(default_factory=dict)
    netlist: str | None = None

    def __post_init__(self) -> None:
        n = len(self.t_s)
        for name in ("dp_kpa", "x_mm", "q_out_slpm"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name}: length {len(getattr(self, name))} != len(t_s) = {n}")


def failed(backend: str, message: str, wall_s: float, netlist: str | None = None, **stats) -> Result:
    """An empty Result with status ``failed`` and the back end's message."""
    empty = np.empty(0)
    return Result(backend, empty, empty, empty, empty, wall_s, FAILED, message, dict(stats), netlist)
