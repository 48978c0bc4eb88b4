"""Many circuits of one structure in one compiled call, their modes named as every back end
names them: the rows of compiled sweeps (``studies.sweep``).

The kernel's own mode codes know oscillation, steady and failed; a steady row is named here by
``results.metrics.steady_mode`` (regulation, open, closed, or the saddle between Eq. 19's
folds), the one rule every back end and path shares.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from analog.backends.settings import CompiledSettings
from analog.model.params import ParameterError


def circuit_batch_rows(circuits: Sequence, duration_s: float, settings: CompiledSettings, valve: str) -> list[dict]:
    """Rows (as ``SingleValveCase.evaluate_batch``) of many circuits of one structure in one
    compiled call: each circuit's constants, start and x_open go in as numbers, the metrics of
    ``valve`` over the second half come out of compiled code, steady modes named by the metrics'
    ``steady_mode``. ParameterError when the circuits differ in structure or in their inputs'
    schedules (the caller then runs them one by one)."""
    from analog.backends.compiled.backend import prepare
    from analog.backends.ode.assemble import CircuitOde, assemble
    from analog.model import physics as ph

    prep = prepare(circuits[0])
    assert isinstance(prep.ode, CircuitOde)  # prepare() without kept assembles it
    odes = [prep.ode] + [assemble(c) for c in circuits[1:]]
    key = prep.ode.structure_key()
    schedules = [prof.points for prof in prep.ode.inputs]
    for ode in odes[1:]:
        if ode.structure_key() != key or [prof.points for prof in ode.inputs] != schedules:
            raise ParameterError(
                "batch: the points of one compiled call need one circuit structure and the same input schedules"
            )
    valves = [c.element(valve).valve for c in circuits]
    K = np.array([ode.constants for ode in odes], float)
    Y0 = np.array([ode.y0 for ode in odes], float)
    codes = np.array(
        [sum(1 << j for j, b in enumerate(ode.initial_branches()) if b == ph.OPEN) for ode in odes], np.int64
    )
    sw_xo = np.array([ode.x_open_mm for ode in odes], float)
    return batch_rows(prep, K, Y0, codes, sw_xo, valves, duration_s, settings, valve)


def batch_rows(
    prep, K, Y0, codes, sw_xo, valves, duration_s: float, settings: CompiledSettings, valve: str
) -> list[dict]:
    """The compiled batch of prepared points, metrics of ``valve`` (its ValveParams per point in
    ``valves``), steady modes named by the metrics' ``steady_mode``."""
    from analog.backends.compiled.batch import BatchPoints, run_batch
    from analog.analysis.kept_bounds import kept_mode_bounds
    from analog.model.mode_names import ModeBounds
    from analog.results.metrics import OSCILLATION_THRESHOLD_KPA, STEADY_MODES, steady_mode

    xo = np.array([v.x_open_mm for v in valves], float)
    # the points of a map share few valves (a Q_in axis shares one): their bounds found once
    # each, by object (the list holds them, so no id is reused meanwhile), and kept on disk
    # (a new process then imports neither sympy nor scipy for them)
    found: dict[int, ModeBounds] = {}
    bounds = [found[id(v)] if id(v) in found else found.setdefault(id(v), kept_mode_bounds(v)) for v in valves]
    # the kernel's one boundary (its x_min_open) is where the fully open state starts; steady
    # rows are then named by steady_mode, which also knows the saddles between Eq. 19's folds,
    # so every back end and path names a mode alike
    x_open_start = np.array([b.open_start_mm for b in bounds], float)
    rows = run_batch(
        prep, BatchPoints(K, Y0, codes, sw_xo, xo, x_open_start), duration_s, settings, valve, OSCILLATION_THRESHOLD_KPA
    )
    for row, v, b in zip(rows, valves, bounds):
        row.pop("method")
        if row["mode"] in STEADY_MODES:
            row["mode"] = steady_mode(v, row["x_final_mm"], b)
    return rows
