"""One definition of the modes (``analog.model.modes``): the folds Q+/Q- of Eq. 19 (Sec. 4.2)
bound the saddle stretch and the pressure minimum (Sec. 4.1) starts the fully open state, in the
analysis, the metrics of a transient and the compiled sweeps alike; tests just below and above
each boundary."""

import numpy as np
import pytest

from analog.analysis.design import classify_equilibria
from analog.analysis.equilibria import equilibria
from analog.backends.result import ValveTrace
from analog.model import modes
from analog.model.params import MODIFIED, InitialState, ValveSystem, preset
from analog.model.spring import spring_extrema
from analog.results.metrics import compute_metrics, steady_mode

#: a step across a boundary, mm (the folds are located to 1e-13 mm)
STEP = 1e-6


def _steady(x_mm: float, dp_kpa: float = 10.0) -> ValveTrace:
    t = np.linspace(0.0, 10.0, 1001)
    return ValveTrace("test", t, np.full_like(t, dp_kpa), np.full_like(t, x_mm), np.zeros_like(t), 0.0)


def test_the_bounds_are_the_folds_of_eq19():
    fo = modes.folds(MODIFIED)
    b = modes.mode_bounds(MODIFIED)
    assert b.by_folds and (b.saddle_start_mm, b.saddle_end_mm) == (fo.x_plus_mm, fo.x_minus_mm)
    assert b.open_start_mm == spring_extrema(MODIFIED).x_min_mm  # Sec. 4.1: from the pressure minimum
    assert b.x_open_mm < b.saddle_start_mm < b.saddle_end_mm < b.open_start_mm
    # the Q- fold lies before the open curve's pressure minimum: x = 8.31 mm is between
    assert fo.x_minus_mm < 8.31 < spring_extrema(MODIFIED).x_min_mm
    assert fo.q_plus_slpm == pytest.approx(33.657, abs=1e-3) and fo.q_minus_slpm == pytest.approx(20.433, abs=1e-3)


@pytest.mark.parametrize("model", ["initial", "modified"])
def test_each_boundary_just_below_and_above(model):
    v = preset(model)
    b = modes.mode_bounds(v)
    expect = [
        (b.x_open_mm - STEP, "closed"),
        (b.x_open_mm, "closed"),
        (b.x_open_mm + STEP, "regulation"),
        (b.saddle_start_mm - STEP, "regulation"),
        (b.saddle_start_mm + STEP, "saddle"),
        (b.saddle_end_mm - STEP, "saddle"),
        (b.saddle_end_mm, "regulation"),
        (b.open_start_mm - STEP, "regulation"),
        (b.open_start_mm, "open"),
        (b.open_start_mm + STEP, "open"),
    ]
    assert [modes.branch_at(v, x) for x, _ in expect] == [m for _, m in expect]
    # a transient's steady state: the saddle branch is no mode (undetermined, with the reason)
    for x, branch in expect:
        m = compute_metrics(_steady(x), v)
        assert m.mode == ("undetermined" if branch == "saddle" else branch)
        assert steady_mode(v, x) == m.mode
        if branch == "saddle":
            assert "saddle" in m.note


def test_without_folds_the_pressure_minimum_splits_regulation_and_open():
    v = preset("initial", psi_per_mm=0.3)  # below psi_cusp with Table 1's c_i, s_inf (0.517 /mm)
    b = modes.mode_bounds(v)
    x_snap = spring_extrema(v).x_min_mm
    assert not b.by_folds and b.saddle_start_mm == b.saddle_end_mm == b.open_start_mm == x_snap
    assert modes.branch_at(v, x_snap - STEP) == "regulation"
    assert modes.branch_at(v, x_snap) == "open"


def test_a_saddle_at_25_and_a_stable_state_before_the_pressure_minimum_at_20_45():
    eqs = equilibria(ValveSystem(MODIFIED, 25.0))
    assert [(e.branch, e.kind) for e in eqs] == [
        ("regulation", "stable node"),
        ("saddle", "saddle"),
        ("open", "stable node"),
    ]
    assert eqs[1].x_mm == pytest.approx(6.115, abs=1e-3)
    system = ValveSystem(MODIFIED, 20.45)
    eqs = equilibria(system)
    # x = 8.305 mm lies past the Q- fold but before the pressure minimum (8.447 mm), where the
    # fully open state starts (Sec. 4.1): stable at b = 20, so a second regulation state
    assert [e.branch for e in eqs] == ["regulation", "saddle", "regulation"]
    assert eqs[2].x_mm == pytest.approx(8.305, abs=1e-3) and eqs[2].stable
    reg, opn = classify_equilibria(system)
    assert (reg, opn) == (eqs[0], None)


@pytest.mark.parametrize("model, damping", [("initial", 20.0), ("initial", 1e4), ("modified", 20.0), ("modified", 1e3)])
def test_saddle_branch_is_exactly_where_det_j_is_negative(model, damping):
    # Eqs. 31-32: det J has the sign of dQ_eq/dx, negative exactly between the folds
    v = preset(model, damping=damping)
    fo = modes.folds(v)
    for q in np.linspace(0.5, 1.2 * fo.q_plus_slpm, 37):
        for e in equilibria(ValveSystem(v, float(q))):
            assert (e.branch == "saddle") == (e.det < 0) == (e.kind == "saddle"), (q, e)


@pytest.mark.parametrize("model", ["initial", "modified"])
def test_equilibria_just_below_and_above_each_fold_in_q(model):
    v = preset(model)
    fo = modes.folds(v)

    def branches(q):  # the stretch each equilibrium lies on (its mode also needs its stability)
        return [modes.branch_at(v, e.x_mm) for e in equilibria(ValveSystem(v, q))]

    assert branches(fo.q_minus_slpm * (1 - 1e-6)) == ["regulation"]
    # just above Q-, the third state sits at the Q- fold, before the pressure minimum
    assert branches(fo.q_minus_slpm * (1 + 1e-6)) == ["regulation", "saddle", "regulation"]
    assert branches(fo.q_plus_slpm * (1 - 1e-6)) == ["regulation", "saddle", "open"]
    assert branches(fo.q_plus_slpm * (1 + 1e-6)) == ["open"]


@pytest.mark.parametrize("backend", ["scipy", "compiled"])
def test_transients_at_20_45_name_the_state_before_the_pressure_minimum_and_never_the_saddle(backend):
    from analog.backends.simulate import simulate_valve

    system = ValveSystem(MODIFIED, 20.45)
    _, saddle, opn = equilibria(system)
    r = simulate_valve(system, InitialState(opn.dp_kpa * 1.001, opn.x_mm), 10.0, backend).raise_for_status()
    m = compute_metrics(r, system.valve)
    assert m.mode == "regulation" and m.x_final_mm == pytest.approx(opn.x_mm, abs=1e-4)
    # started on the saddle, a 1 s run has not left it yet (unstable eigenvalue ~9/s): undetermined
    r = simulate_valve(system, InitialState(saddle.dp_kpa, saddle.x_mm), 1.0, backend).raise_for_status()
    m = compute_metrics(r, system.valve)
    assert m.mode == "undetermined" and "saddle" in m.note


@pytest.mark.compiled
def test_compiled_batch_rows_use_the_same_definition():
    from analog.backends.settings import CompiledSettings
    from analog.studies.sweep import SingleValveCase

    system = ValveSystem(MODIFIED, 20.45)
    _, saddle, opn = equilibria(system)
    rows = []
    for start, duration in (((opn.dp_kpa * 1.001, opn.x_mm), 10.0), ((saddle.dp_kpa, saddle.x_mm), 1.0)):
        case = SingleValveCase(
            model="modified",
            q_in_slpm=20.45,
            dp0_kpa=start[0],
            x0_mm=start[1],
            duration_s=duration,
            backend="compiled",
            settings={"compiled": CompiledSettings(rtol=1e-8, atol=1e-10)},
        )
        batch = case.evaluate_batch([{"damping": 20.0}])
        assert batch[0]["mode"] == case.with_values({"damping": 20.0}).evaluate()["mode"]
        rows.append(batch[0]["mode"])
    assert rows == ["regulation", "undetermined"]
