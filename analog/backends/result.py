"""One result type for every run, whatever the circuit and the back end.

``Run`` holds named traces on the back end's own time points: ``p(node)`` (kPa), ``x(valve)``
(mm), ``q(element)`` (SLPM through a valve, orifice, tube or pinch, inlet to outlet),
``r(pinch)``. ``Run.valve(name)`` is one valve's view (``ValveTrace``: Delta p over it, its
dome position and flow, and the valve's parameters when the run knows its circuit), which the
metrics read; for a circuit with one valve (the paper's single valve) ``run.dp_kpa``,
``run.x_mm`` and ``run.q_out_slpm`` are that view's arrays.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

import numpy as np

if TYPE_CHECKING:  # the types only: a Run is built by the back ends, which know the circuit
    from analog.circuit.circuit import Circuit
    from analog.circuit.elements.valve import Valve
    from analog.model.params import ValveParams

OK = "ok"
FAILED = "failed"
#: statuses of isolated runs that never came back
TIMEOUT = "timeout"
CRASHED = "crashed"


class SimulationError(RuntimeError):
    """A back end did not finish the requested transient."""


class MissingTraceError(KeyError):
    """A view needs traces the run did not save; its message is one plain line (KeyError's own
    str() would quote it)."""

    def __str__(self) -> str:
        return str(self.args[0])


class _Status:
    """``ok`` and ``raise_for_status`` for any result with ``backend``, ``status``, ``message``."""

    # declared for the type checker only: the subclasses' dataclass fields
    backend: str
    status: str
    message: str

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
class ValveTrace(_Status):
    """One valve of a run: ``t_s`` (s), ``dp_kpa`` (kPa, inlet minus outlet), ``x_mm`` (mm, dome
    position) and ``q_out_slpm`` (SLPM, orifice flow), equally long, with the run's status and
    the valve's parameters ``params`` (None for a trace made by hand: the metrics then need them)."""

    backend: str
    t_s: np.ndarray
    dp_kpa: np.ndarray
    x_mm: np.ndarray
    q_out_slpm: np.ndarray
    wall_s: float
    status: str = OK
    message: str = ""
    stats: dict = field(default_factory=dict)
    params: ValveParams | None = None

    def __post_init__(self) -> None:
        n = len(self.t_s)
        for name in ("dp_kpa", "x_mm", "q_out_slpm"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name}: length {len(getattr(self, name))} != len(t_s) = {n}")


@dataclass(frozen=True)
class Run(_Status):
    """A transient of a circuit: time (s), named traces, wall time (s) of the whole call (set-up
    to arrays in hand), status and message, solver statistics, the netlist ngspice ran, and the
    (inlet, outlet) nodes of each valve for its view. ngspice with UIC records no t = 0 row, so
    a SPICE run starts at its first step. ``circuit``: the circuit that ran (set by ``simulate``),
    so that a valve's view carries the valve's parameters."""

    backend: str
    t_s: np.ndarray
    traces: Mapping[str, np.ndarray]
    wall_s: float
    status: str = OK
    message: str = ""
    stats: dict = field(default_factory=dict)
    netlist: str | None = None
    valves: Mapping[str, tuple[str, str]] = field(default_factory=dict)
    circuit: Circuit | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.t_s)
        for name, arr in self.traces.items():
            if len(arr) != n:
                raise ValueError(f"trace {name}: length {len(arr)} != len(t_s) = {n}")

    def pressure(self, node: str) -> np.ndarray:
        """Pressure trace of a node, kPa (zeros for the atmosphere)."""
        if node == "atm":
            return np.zeros_like(self.t_s)
        return self.traces[f"p({node})"]

    def valve(self, name: str | None = None) -> ValveTrace:
        """The view of valve ``name`` (None: the only valve); empty arrays when the run failed."""
        if name is None:
            if len(self.valves) != 1:
                raise ValueError(f"this run has {len(self.valves)} valves {sorted(self.valves)}: name one")
            name = next(iter(self.valves))
        if name not in self.valves:
            raise KeyError(f"no valve {name!r} in this run (valves: {sorted(self.valves)})")
        # a name of self.valves is a valve's
        params = None if self.circuit is None else cast("Valve", self.circuit.element(name)).valve
        if not self.ok or not len(self.t_s):
            empty = np.empty(0)
            return ValveTrace(
                self.backend, empty, empty, empty, empty, self.wall_s, self.status, self.message, self.stats, params
            )
        inlet, outlet = self.valves[name]
        needed = [f"p({n})" for n in (inlet, outlet) if n != "atm"] + [f"x({name})", f"q({name})"]
        missing = [t for t in needed if t not in self.traces]
        if missing:
            # a run saves only what was asked (saves=...): say what the view needs, not a bare KeyError
            raise MissingTraceError(
                f"valve {name!r}: the run did not save {', '.join(missing)}; add them to saves= "
                f"(or [outputs] save in a scene), or leave saves out to save the defaults"
            )
        dp = self.pressure(inlet) - self.pressure(outlet)
        return ValveTrace(
            self.backend,
            self.t_s,
            dp,
            self.traces[f"x({name})"],
            self.traces[f"q({name})"],
            self.wall_s,
            self.status,
            self.message,
            self.stats,
            params,
        )

    # the single valve's arrays, for a circuit with one valve
    @property
    def dp_kpa(self) -> np.ndarray:
        """Delta p over the only valve, kPa."""
        return self.valve().dp_kpa

    @property
    def x_mm(self) -> np.ndarray:
        """Dome position of the only valve, mm."""
        return self.valve().x_mm

    @property
    def q_out_slpm(self) -> np.ndarray:
        """Orifice flow of the only valve, SLPM."""
        return self.valve().q_out_slpm


def failed(
    backend: str,
    message: str,
    wall_s: float,
    netlist: str | None = None,
    *,
    status: str = FAILED,
    valves: Mapping[str, tuple[str, str]] | None = None,
    **stats,
) -> Run:
    """An empty Run with status ``failed`` (or ``status``) and the back end's message."""
    return Run(backend, np.empty(0), {}, wall_s, status, message, dict(stats), netlist, dict(valves or {}))
