"""The map of which modes exist in a plane of two parameters of the single valve, from compiled
batches: the map drawn beneath the traced bifurcation curves of ``analyze bifurcation
--param2``.

At every cell of a ``len(values2) x len(values)`` grid:

- **oscillation** exists when the valve started closed (Delta p = 0, x = -h0) settles on a
  cycle: the compiled basin kernel (``backends.compiled.batch.run_basins``) runs each cell until
  three successive upward x_open crossings agree (a cycle of its own, swinging by more than
  ``results.metrics``'s threshold) or the state sits at one of the cell's stable equilibria,
  checking every ``CHECK_EVERY_S``; a cell that has done neither after ``duration_s`` is
  *unsettled* (counted, drawn without the cycle). A fixed window would not do: at high damping
  a decaying oscillation still swings after 30 s beside a stable equilibrium. The cells that
  share their stable equilibria (a row of damping values: b does not move an equilibrium) run
  in one compiled call, on all cores;
- **regulation** and **open** exist when a stable steady state of that mode exists
  (``analysis.equilibria``: the roots of Eq. 17 and their eigenvalues, no integration).

The map is sampled (its cells say what exists at their centres); the curves drawn over it are
traced by continuation and are not limited by its resolution. Where the two disagree (a cell
beside a curve), the curve is the located one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from analog.model.params import ParameterError, ValveSystem, InitialState
from analog.model.vocabulary import canonical, with_values

#: Longest simulated time of a cell (s): most settle in seconds and stop there; a cell still
#: settling after this (beside a Hopf curve, where the decay rate goes to zero) is unsettled.
DURATION_S = 300.0
#: How often a cell is checked against its stable equilibria (s).
CHECK_EVERY_S = 0.1
#: Most cells in one map (the CLI's --n x --n2): a guard against a typo's hour-long map.
MAX_CELLS = 250_000


@dataclass(frozen=True)
class ModeExistence:
    """Which modes exist per cell: rows follow ``values2`` (the second parameter), columns
    ``values``. ``cycle``: a stable cycle reached from the closed start; ``equilibrium``: the
    modes of the stable steady states joined by ``+`` ("" if none). ``failed``: cells whose run
    failed, ``unsettled``: cells that settled neither on a cycle nor on an equilibrium within
    ``duration_s`` (the cycle flag of both is False and says nothing)."""

    param: str
    param2: str
    values: tuple[float, ...]
    values2: tuple[float, ...]
    cycle: tuple[tuple[bool, ...], ...]
    equilibrium: tuple[tuple[str, ...], ...]
    failed: int
    unsettled: int
    duration_s: float
    wall_s: float

    def method(self) -> str:
        """How the map was obtained, in one sentence."""
        return (
            f"mode map on {len(self.values)} x {len(self.values2)} cells ({self.param} x {self.param2}): "
            f"oscillation where the closed start settles on a cycle (compiled runs until settled, at most "
            f"{self.duration_s:g} s), steady modes from the stable equilibria"
        )

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return {
            "values": list(self.values),
            "values2": list(self.values2),
            "method": self.method(),
            "stable_cycle": [list(r) for r in self.cycle],
            "stable_equilibrium": [list(r) for r in self.equilibrium],
            "failed_cells": self.failed,
            "unsettled_cells": self.unsettled,
            "wall_s": self.wall_s,
        }


def stable_modes(system: ValveSystem) -> str:
    """The modes of ``system``'s stable steady states other than closed, sorted and joined by
    ``+`` (``"open+regulation"``; ``""`` when there is none)."""
    from analog.analysis.equilibria import equilibria

    return "+".join(sorted({e.branch for e in equilibria(system) if e.stable and e.branch != "closed"}))


def mode_existence_map(
    system: ValveSystem, param: str, values, param2: str, values2, duration_s: float = DURATION_S, settings=None
) -> ModeExistence:
    """The mode-existence map of ``system`` over ``values`` of ``param`` (columns) and
    ``values2`` of ``param2`` (rows), in the parameters' own units (damping N s/mm, Q_in SLPM,
    rho 1, ...). ``settings``: the compiled back end's ``CompiledSettings`` (default: its
    defaults). ParameterError on an unknown name, equal names or an empty grid; Ctrl-C stops
    the batch and raises KeyboardInterrupt."""
    key, key2 = canonical(param), canonical(param2, "param2")
    if key == key2:
        raise ParameterError(f"param2: must differ from param, both are {key}")
    values = tuple(sorted(float(v) for v in values))
    values2 = tuple(sorted(float(v) for v in values2))
    check_grid(values, values2)
    t0 = time.perf_counter()
    systems = [with_values(system, {key: v, key2: v2}) for v2 in values2 for v in values]
    kinds = settled_kinds(systems, duration_s, settings)
    cycle = [k == "cycle" for k in kinds]
    steady = [stable_modes(s) for s in systems]
    n = len(values)
    return ModeExistence(
        key,
        key2,
        values,
        values2,
        tuple(tuple(cycle[i : i + n]) for i in range(0, len(cycle), n)),
        tuple(tuple(steady[i : i + n]) for i in range(0, len(steady), n)),
        kinds.count("failed"),
        kinds.count("unsettled"),
        float(duration_s),
        time.perf_counter() - t0,
    )


def check_grid(values, values2) -> None:
    """ParameterError when a map of ``values`` x ``values2`` is empty or above ``MAX_CELLS``:
    said before any work (the traced diagram calls it before its curves)."""
    if not len(values) or not len(values2):
        raise ParameterError("grid: the mode map needs at least one value of each parameter")
    if len(values) * len(values2) > MAX_CELLS:
        raise ParameterError(f"grid: {len(values)} x {len(values2)} cells is more than {MAX_CELLS}")


def settled_kinds(systems, duration_s: float, settings=None) -> list[str]:
    """Per system: where its single valve started closed settles (``cycle``, ``steady``), or
    ``unsettled`` after ``duration_s`` (s), or ``failed``; see the module docstring."""
    import numpy as np

    from analog.analysis.circuit_settling import AT_KPA, AT_MM
    from analog.analysis.equilibria import equilibria
    from analog.backends.compiled import kernel as kn
    from analog.backends.compiled.backend import prepare
    from analog.backends.compiled.batch import frozen_inputs, run_basins
    from analog.backends.compiled.records import KernelStatus
    from analog.backends.ode.assemble import assemble
    from analog.backends.settings import CompiledSettings
    from analog.circuit.single_valve import CHAMBER_NODE, VALVE, single_valve_circuit
    from analog.model import physics as ph
    from analog.results.metrics import OSCILLATION_THRESHOLD_KPA

    settings = settings or CompiledSettings()
    # the basin kernel runs one method without switching; Dormand-Prince, unless one is given:
    # the initial model's (b, Q_in) map up to b = 1e4 settles in 2.3 s with it
    method = "dopri5" if settings.method == "auto" else settings.method
    circuits = [single_valve_circuit(s, closed_start(s)) for s in systems]
    odes = [assemble(c) for c in circuits]
    groups: dict[tuple, list[int]] = {}
    targets = []
    for i, (s, ode) in enumerate(zip(systems, odes)):
        stable = tuple((e.dp_kpa, e.x_mm) for e in equilibria(s) if e.stable)
        targets.append(stable)
        groups.setdefault((ode.structure_key(), tuple((round(a, 9), round(b, 9)) for a, b in stable)), []).append(i)
    kinds = [""] * len(systems)
    for members in groups.values():
        first = odes[members[0]]
        names = tuple(first.state_names)
        prep = frozen_inputs(prepare(circuits[members[0]]), 0.0)
        i_dp, i_x = names.index(f"p({CHAMBER_NODE})"), names.index(f"x({VALVE})")
        steady = np.zeros((len(targets[members[0]]), len(names)))
        for r, (dp, x) in enumerate(targets[members[0]]):
            steady[r, i_dp], steady[r, i_x] = dp, x
        tol = np.array([AT_KPA if n.startswith("p(") else AT_MM for n in names])
        Y0 = np.array([odes[i].y0 for i in members], float)
        K = np.array([odes[i].constants for i in members], float)
        SW = np.array([odes[i].x_open_mm for i in members], float)
        codes = np.array(
            [sum(1 << j for j, b in enumerate(odes[i].initial_branches()) if b == ph.OPEN) for i in members], np.int64
        )
        rows = run_basins(
            prep,
            Y0,
            codes,
            K,
            SW,
            CHECK_EVERY_S,
            duration_s,
            settings,
            method,
            steady,
            np.zeros(0, np.int64),
            np.zeros((0, len(names))),
            tol,
            OSCILLATION_THRESHOLD_KPA,
        )
        for j, i in enumerate(members):
            if rows.status[j] != KernelStatus.OK:
                kinds[i] = "failed"
            elif rows.kind[j] == kn.SETTLE_NEW_CYCLE:
                kinds[i] = "cycle"
            elif rows.kind[j] == kn.SETTLE_STEADY:
                kinds[i] = "steady"
            else:
                kinds[i] = "unsettled"
    return kinds


def closed_start(system: ValveSystem) -> InitialState:
    """The closed start of a cell's run: Delta p = 0 kPa, the dome at rest, x = -h0 (mm)."""
    return InitialState.closed(system.valve)
