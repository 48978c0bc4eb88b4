"""ngspice back end of any circuit: the writer's netlist run through ``runner.NgspiceSession``."""

from __future__ import annotations

import time
from collections.abc import Sequence

from analog.backends.result import Run, failed
from analog.backends.settings import SpiceSettings
from analog.backends.spice.netlist import netlist_body, probes, with_measures
from analog.backends.spice.runner import NgspiceSession, SpiceError
from analog.circuit.circuit import Circuit


def simulate_spice(
    circuit: Circuit,
    duration_s: float,
    settings: SpiceSettings = SpiceSettings(),
    saves: Sequence[str] | None = None,
    *,
    lean: bool = True,
    measures: Sequence[str] = (),
    progress=None,
) -> Run:
    """Run the circuit's netlist in ngspice and return the requested traces (None: the
    circuit's default saves). An ngspice failure comes back as a ``failed`` Run whose message
    is ngspice's own. ``lean=False`` runs the "everything on" netlist (all vectors saved) and
    still returns the requested traces, so the two can be compared for cost; ``measures`` are
    ``.meas``/``.print`` lines for a plain ``ngspice -b`` of the netlist that ran (the Run's
    ``netlist`` carries them; the run itself does without); ``progress`` is called
    with the fraction of the run done (0 to 1) while it goes on."""
    t0 = time.perf_counter()
    saves = circuit.check_saves(saves)
    valves = {v.name: (v.inlet, v.outlet) for v in circuit.valves}
    body = netlist_body(circuit, duration_s, settings, saves, lean=lean)
    # the run's netlist as a file for a plain ngspice -b: with the measures, which the run here
    # does without (they change nothing in it, and ngspice's shared library, unlike its batch
    # mode, does not save the vector a par() measure makes, "no such vector as 'v(pa_00)'")
    netlist = with_measures(body, measures)
    vectors = probes(circuit, lean)
    try:
        data, stats = NgspiceSession.get().run(with_measures(body), [vectors[s] for s in saves], progress)
    except SpiceError as exc:
        return failed("spice", str(exc), time.perf_counter() - t0, netlist, valves=valves)
    info = {
        "steps": stats.accepted_steps,
        "rejected": stats.rejected_steps,
        "iterations": stats.iterations,
        "analysis_s": stats.analysis_s,
        "load_s": stats.load_s,
        "run_s": stats.run_s,
        "fetch_s": stats.fetch_s,
    }
    traces = {s: data[vectors[s]] for s in saves}
    return Run("spice", data["time"], traces, time.perf_counter() - t0, stats=info, netlist=netlist, valves=valves)
