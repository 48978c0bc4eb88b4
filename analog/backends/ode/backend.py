"""scipy back end of any circuit: the assembled ODE (analytic Jacobian) through the one loop."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from analog.backends.ode.assemble import assemble
from analog.backends.ode.integrate import integrate
from analog.backends.result import Run, failed
from analog.backends.settings import ScipySettings
from analog.circuit.circuit import Circuit


def simulate_ode(
    circuit: Circuit,
    duration_s: float,
    settings: ScipySettings = ScipySettings(),
    saves: Sequence[str] | None = None,
    progress=None,
) -> Run:
    """Integrate the circuit for ``duration_s`` seconds; returns the requested traces
    (None: ``circuit.default_saves()``). A run that stops early returns what it reached, with
    status ``failed`` and the reason. ``progress``: called with the fraction of ``duration_s``
    done (0 to 1) as the run goes on."""
    t_wall = time.perf_counter()
    saves = circuit.check_saves(saves)
    valves = {v.name: (v.inlet, v.outlet) for v in circuit.valves}
    ode = assemble(circuit)
    run = integrate(ode, duration_s, settings, progress=progress)
    counts: dict[str, Any] = dict(run.counts, steps=len(run.t) - 1)
    if not np.all(np.isfinite(run.y)):
        return failed(
            "scipy",
            run.message or "non-finite state in the scipy solution",
            time.perf_counter() - t_wall,
            valves=valves,
            **counts,
        )
    traces = {name: ode.trace(name, run.t, run.y) for name in saves}
    return Run("scipy", run.t, traces, time.perf_counter() - t_wall, run.status, run.message, counts, valves=valves)
