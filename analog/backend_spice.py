"""ngspice back end: the single-valve circuit as a netlist, run in ngspice's shared library."""

from __future__ import annotations

import time

from .netlist import CHAMBER_NODE, dome_probe, flow_probe, system_netlist
from .params import InitialState, ValveSystem
from .result import Result, failed
from .settings import SpiceSettings
from .spice_runner import NgspiceSession, SpiceError


def simulate_spice(system: ValveSystem, start: InitialState, duration_s: float,
                   settings: SpiceSettings = SpiceSettings()) -> Result:
    """Run the circuit in ngspice; an ngspice failure comes back as a ``failed`` Result whose
    message is ngspice's own (``Result.raise_for_status()`` turns it into an exception)."""
    t0 = time.perf_counter()
    netlist = system_netlist(system, start, duration_s, settings, measures=True)  # runnable in ngspice -b too
    probes = [f"v({CHAMBER_NODE})", dome_probe(), flow_probe()]
    try:
        data, stats = NgspiceSession.get().run(netlist, probes)
    except SpiceError as exc:
        return failed("spice", str(exc), time.perf_counter() - t0, netlist)
    wall = time.perf_counter() - t0
    info = {"steps": stats.accepted_steps, "rejected": stats.rejected_steps,
            "iterations": stats.iterations, "analysis_s": stats.analysis_s,
            "load_s": stats.load_s, "run_s": stats.run_s, "fetch_s": stats.fetch_s}
    return Result("spice", data["time"], data[probes[0]], data[probes[1]], data[probes[2]],
                  wall, stats=info, netlist=netlist)
