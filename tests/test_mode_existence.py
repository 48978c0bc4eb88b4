"""The mode-existence map beneath the traced two-parameter curves: from compiled batches, it
must say what the phase-plane analysis says at every cell (the Poincare section's forward orbit
for the stable cycle, the stable equilibria for the steady modes)."""

from __future__ import annotations

import pytest

from analog.analysis.bifurcation import stable_cycle_exists
from analog.analysis.mode_existence import MAX_CELLS, mode_existence_map, stable_modes
from analog.model.params import ParameterError, ValveSystem, preset
from analog.model.vocabulary import with_values

DAMPING = [50.0, 400.0, 800.0, 1000.0]
INFLOW = [8.0, 14.0, 19.0, 21.0]


@pytest.mark.compiled
@pytest.mark.parametrize("model", ["modified", "initial"])
def test_the_map_agrees_with_the_phase_plane_at_every_cell(model):
    system = ValveSystem(preset(model), 15.0)
    m = mode_existence_map(system, "b", DAMPING, "qin", INFLOW)
    assert (m.param, m.param2, m.failed) == ("damping", "q_in_slpm", 0)
    cycle = [[stable_cycle_exists(with_values(system, {"damping": b, "qin": q})) for b in DAMPING] for q in INFLOW]
    steady = [[stable_modes(with_values(system, {"damping": b, "qin": q})) for b in DAMPING] for q in INFLOW]
    assert [list(r) for r in m.cycle] == cycle
    assert [list(r) for r in m.equilibrium] == steady
    # the map is not trivially uniform: each model has cells with and without the cycle
    flat = [c for r in cycle for c in r]
    assert any(flat) and not all(flat)


def test_bad_grids_are_refused_before_any_run():
    system = ValveSystem(preset("modified"), 15.0)
    with pytest.raises(ParameterError, match="param2: must differ"):
        mode_existence_map(system, "damping", [1.0], "b", [2.0])
    with pytest.raises(ParameterError, match="param2: unknown parameter"):
        mode_existence_map(system, "damping", [1.0], "nonsense", [2.0])
    with pytest.raises(ParameterError, match="at least one value"):
        mode_existence_map(system, "damping", [], "qin", [2.0])
    with pytest.raises(ParameterError, match=f"more than {MAX_CELLS}"):
        mode_existence_map(system, "damping", range(1, 1001), "qin", range(1, 1001))
