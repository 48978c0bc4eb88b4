"""``analysis.inflow`` and ``analog analyze inflow``: the modified model against Q_in at b = 20
(Figs. 2F, 15B): period and partial cycle times, pressures, and the end of the oscillation just
past the Q- fold, each checked against compiled transients."""

import json
import math

import pytest

from analog.model.spring import spring_extrema

from analog.analysis.inflow import inflow_curves, oscillation_end, partial_times, stable_cycle
from analog.backends.simulate import simulate_valve
from analog.cli.main import main
from analog.model.modes import folds
from analog.model.params import MODIFIED, InitialState, ValveSystem
from analog.results.metrics import compute_metrics


def _transient(q: float, duration_s: float = 30.0):
    system = ValveSystem(MODIFIED, q)
    r = simulate_valve(system, InitialState.closed(MODIFIED), duration_s, "compiled").raise_for_status()
    return compute_metrics(r, MODIFIED)


@pytest.mark.compiled
@pytest.mark.parametrize("q", [4.0, 15.0, 20.0])
def test_period_and_partial_times_match_a_transient(q):
    c = stable_cycle(ValveSystem(MODIFIED, q))
    t_open, t_closed = partial_times(c, MODIFIED.x_open_mm)
    assert t_open + t_closed == pytest.approx(c.period_s, rel=1e-12)
    m = _transient(q)
    assert m.mode == "oscillation"
    assert m.period_s == pytest.approx(c.period_s, rel=1e-5)
    assert m.t_open_s == pytest.approx(t_open, rel=1e-4) and m.t_closed_s == pytest.approx(t_closed, rel=1e-4)


def test_frequency_rises_then_falls_and_the_partial_times_cross():
    # Fig. 2F: T_closed falls with Q_in while T_open grows; the period has a minimum (16.57 SLPM)
    res = inflow_curves(ValveSystem(MODIFIED, 1.0), [14.0, 17.0, 20.0], refine=False)
    periods = [r.period_s for r in res.rows]
    assert periods[1] < periods[0] and periods[1] < periods[2]
    assert [r.t_closed_s for r in res.rows] == sorted((r.t_closed_s for r in res.rows), reverse=True)
    assert [r.t_open_s for r in res.rows] == sorted(r.t_open_s for r in res.rows)
    # the regulation pressure grows with Q_in and stays stable at b = 20 (31.85 SLPM is its end)
    dps = [r.dp_regulation_kpa for r in res.rows]
    assert dps == sorted(dps) and all(r.regulation_stable for r in res.rows)
    assert res.regulation_stable_slpm[0][1] == pytest.approx(31.85, abs=0.01)


@pytest.mark.compiled
def test_oscillation_ends_just_past_the_q_minus_fold_on_a_saddle_loop():
    fo = folds(MODIFIED)
    end = oscillation_end(ValveSystem(MODIFIED, 1.0), 20.4, 20.5, approach=(1e-4, 1e-5, 1e-6))
    # a stable state appears at Q- (before the pressure minimum); the cycle outlives it by 8.2e-4 SLPM
    assert 0 < end.q_end_slpm - fo.q_minus_slpm < 1e-3
    # the period stays finite at the fold and diverges like ln(1/distance)/lambda_u at the end
    assert end.period_at_q_minus_s == pytest.approx(1.591, abs=2e-3)
    assert end.approach_period_s[-1] > 2.5 * end.period_at_q_minus_s
    assert end.log_slope_s == pytest.approx(1 / end.saddle_lambda_u, rel=0.1)
    # transients on both sides of the end (the stable state born at Q- exists on both); it lies
    # before the pressure minimum, where the fully open state starts (Sec. 4.1): regulation
    below, above = _transient(end.q_end_slpm - 1e-4, 40.0), _transient(end.q_end_slpm + 1e-4, 40.0)
    assert below.mode == "oscillation" and below.period_s == pytest.approx(end.approach_period_s[0], rel=1e-3)
    assert above.mode == "regulation" and above.x_final_mm < spring_extrema(MODIFIED).x_min_mm


def test_cli_inflow_json_and_figure(tmp_path, capsys):
    argv = [
        "analyze",
        "inflow",
        "--model",
        "modified",
        "--qmin",
        "15",
        "--qmax",
        "25",
        "--n",
        "3",
        "--no-refine",
        "--json",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["oscillation"] for r in out["rows"]] == [True, True, False]
    assert out["rows"][0]["period_s"] == pytest.approx(0.49460, rel=1e-4)
    assert out["rows"][2]["period_s"] is None and out["rows"][2]["dp_open_kpa"] == pytest.approx(9.7195, abs=1e-3)
    assert out["end"] is None and math.isclose(out["folds"]["q_minus_slpm"], folds(MODIFIED).q_minus_slpm)
    assert (tmp_path / "inflow.png").stat().st_size > 10_000 and (tmp_path / "inflow.json").exists()
