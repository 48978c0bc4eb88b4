"""The map of which modes exist in a plane of two parameters of the single valve, from compiled
batches: the map drawn beneath the traced bifurcation curves of ``analyze bifurcation
--param2``.

At every cell of a ``len(values2) x len(values)`` grid:

- **oscillation** exists when the valve started closed (Delta p = 0, x = -h0) oscillates over
  the second half of a ``duration_s`` run (``results.metrics``'s threshold): the same test by
  which the folds of limit cycles were once bracketed, here as numbers only; every cell of the
  plane is one point of one compiled call (``backends.compiled.batch``), on all cores;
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

#: Simulated time of each cell's run (s): the slowest cycles met in the paper's ranges have
#: periods of a few seconds (3.3 s beside the homoclinic orbit at the Q- fold), so the second
#: half holds several of them.
DURATION_S = 30.0
#: Most cells in one map (the CLI's --n x --n2): a guard against a typo's hour-long map.
MAX_CELLS = 250_000


@dataclass(frozen=True)
class ModeExistence:
    """Which modes exist per cell: rows follow ``values2`` (the second parameter), columns
    ``values``. ``cycle``: a stable cycle reached from the closed start; ``equilibrium``: the
    modes of the stable steady states joined by ``+`` ("" if none). ``failed``: cells whose run
    failed (their cycle flag is False and says nothing)."""

    param: str
    param2: str
    values: tuple[float, ...]
    values2: tuple[float, ...]
    cycle: tuple[tuple[bool, ...], ...]
    equilibrium: tuple[tuple[str, ...], ...]
    failed: int
    duration_s: float
    wall_s: float

    def method(self) -> str:
        """How the map was obtained, in one sentence."""
        return (f"mode map on {len(self.values)} x {len(self.values2)} cells ({self.param} x {self.param2}): "
                f"oscillation from the closed start "
                f"({self.duration_s:g} s compiled runs in one batch), steady modes from the stable equilibria")

    def as_dict(self) -> dict:
        """Plain dict for JSON."""
        return {"values": list(self.values), "values2": list(self.values2), "method": self.method(),
                "stable_cycle": [list(r) for r in self.cycle],
                "stable_equilibrium": [list(r) for r in self.equilibrium], "failed_cells": self.failed,
                "wall_s": self.wall_s}


def stable_modes(system: ValveSystem) -> str:
    """The modes of ``system``'s stable steady states other than closed, sorted and joined by
    ``+`` (``"open+regulation"``; ``""`` when there is none)."""
    from analog.analysis.equilibria import equilibria
    return "+".join(sorted({e.branch for e in equilibria(system) if e.stable and e.branch != "closed"}))


def mode_existence_map(system: ValveSystem, param: str, values, param2: str, values2,
                       duration_s: float = DURATION_S, settings=None) -> ModeExistence:
    """The mode-existence map of ``system`` over ``values`` of ``param`` (columns) and
    ``values2`` of ``param2`` (rows), in the parameters' own units (damping N s/mm, Q_in SLPM,
    rho 1, ...). ``settings``: the compiled back end's ``CompiledSettings`` (default: its
    defaults). ParameterError on an unknown name, equal names or an empty grid; Ctrl-C stops
    the batch and raises KeyboardInterrupt."""
    from analog.analysis.batch_modes import closed_start_modes
    key, key2 = canonical(param), canonical(param2, "param2")
    if key == key2:
        raise ParameterError(f"param2: must differ from param, both are {key}")
    values = tuple(sorted(float(v) for v in values))
    values2 = tuple(sorted(float(v) for v in values2))
    if not values or not values2:
        raise ParameterError("grid: the mode map needs at least one value of each parameter")
    if len(values) * len(values2) > MAX_CELLS:
        raise ParameterError(f"grid: {len(values)} x {len(values2)} cells is more than {MAX_CELLS}")
    t0 = time.perf_counter()
    systems = [with_values(system, {key: v, key2: v2}) for v2 in values2 for v in values]
    rows = closed_start_modes(systems, duration_s, settings)
    cycle = [row["mode"] == "oscillation" for row in rows]
    steady = [stable_modes(s) for s in systems]
    n = len(values)
    return ModeExistence(key, key2, values, values2,
                         tuple(tuple(cycle[i:i + n]) for i in range(0, len(cycle), n)),
                         tuple(tuple(steady[i:i + n]) for i in range(0, len(steady), n)),
                         sum(row["status"] != "ok" for row in rows), float(duration_s),
                         time.perf_counter() - t0)


def closed_start(system: ValveSystem) -> InitialState:
    """The closed start of a cell's run: Delta p = 0 kPa, the dome at rest, x = -h0 (mm)."""
    return InitialState.closed(system.valve)
