"""ngspice back end of a circuit: its netlist run through ``spice_runner.NgspiceSession``."""

from __future__ import annotations

import time

from ..settings import SpiceSettings
from ..spice_runner import NgspiceSession, SpiceError
from .circuit import Circuit
from .result import CircuitResult, failed_circuit


def simulate_circuit_spice(circuit: Circuit, duration_s: float, settings: SpiceSettings = SpiceSettings(),
                           saves=None, *, lean: bool = True) -> CircuitResult:
    """Run the circuit's netlist in ngspice and return the requested traces.

    ``lean=False`` runs the "everything on" netlist (all vectors saved) and still returns the
    requested traces, so the two can be compared for cost.
    """
    t0 = time.perf_counter()
    saves = circuit.check_saves(circuit.default_saves() if saves is None else saves)
    netlist = circuit.netlist(duration_s, settings, saves, lean=lean)
    probes = circuit.probes()
    vectors = [probes[s] for s in saves]
    try:
        data, stats = NgspiceSession.get().run(netlist, vectors)
    except SpiceError as exc:
        return failed_circuit("spice", str(exc), time.perf_counter() - t0, netlist)
    wall = time.perf_counter() - t0
    info = {"steps": stats.accepted_steps, "rejected": stats.rejected_steps, "iterations": stats.iterations,
            "analysis_s": stats.analysis_s, "load_s": stats.load_s, "run_s": stats.run_s,
            "fetch_s": stats.fetch_s}
    traces = {s: data[probes[s]] for s in saves}
    return CircuitResult("spice", data["time"], traces, wall, stats=info, netlist=netlist)


def simulate_circuit(circuit: Circuit, duration_s: float, backend: str, spice: SpiceSettings = SpiceSettings(),
                     scipy=None, saves=None, *, lean: bool = True) -> CircuitResult:
    """Run one back end (``spice`` or ``scipy``) on the circuit."""
    if backend == "spice":
        return simulate_circuit_spice(circuit, duration_s, spice, saves, lean=lean)
    if backend == "scipy":
        from ..settings import ScipySettings
        from .ode import simulate_circuit_scipy
        return simulate_circuit_scipy(circuit, duration_s, scipy or ScipySettings(), saves, lean=lean)
    from ..params import ParameterError
    raise ParameterError(f"backend: expected 'spice' or 'scipy', got {backend!r}")
