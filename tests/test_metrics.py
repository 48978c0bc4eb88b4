"""Metrics on constructed traces with known answers."""

import numpy as np
import pytest

from analog.results.metrics import compute_metrics, crossings
from analog.model.params import INITIAL, MODIFIED
from analog.backends.result import ValveTrace, failed


def _result(t, dp, x):
    return ValveTrace("test", t, dp, x, np.zeros_like(t), 0.0)


def test_sawtooth_oscillation_gives_period_and_open_closed_times():
    # period 1.25 s; open (x above x_open = 1 mm) for the first 0.25 s of every cycle
    t = np.linspace(0.0, 20.0, 200001)
    phase = np.mod(t, 1.25)
    dp = 70.0 * phase / 1.25
    x = np.where(phase < 0.25, 5.0, -9.0)
    m = compute_metrics(_result(t, dp, x), INITIAL, 10.0, 20.0)
    assert m.mode == "oscillation"
    assert m.period_s == pytest.approx(1.25, rel=1e-6)
    assert m.n_cycles >= 7
    assert m.t_open_s == pytest.approx(0.25, abs=2e-4) and m.t_closed_s == pytest.approx(1.0, abs=2e-4)
    assert len(m.t_open_cycles_s) >= 7 and all(v == pytest.approx(0.25, abs=2e-4) for v in m.t_open_cycles_s)
    assert m.dp_max_kpa == pytest.approx(70.0, rel=1e-3) and m.dp_min_kpa == pytest.approx(0.0, abs=1e-2)


@pytest.mark.parametrize("x_final, mode", [(-9.2, "closed"), (-3.0, "regulation"), (9.0, "open")])
def test_steady_traces_are_classified_by_where_the_dome_rests(x_final, mode):
    # modified model: x_open = -3.9 mm, regulation up to the Q+ fold at x = 1.85 mm, fully open from
    # the Q- fold at x = 8.20 mm (analog.model.modes)
    t = np.linspace(0.0, 10.0, 1001)
    m = compute_metrics(_result(t, np.full_like(t, 28.0), np.full_like(t, x_final)), MODIFIED)
    assert m.mode == mode and np.isnan(m.period_s) and m.t_from_s == pytest.approx(5.0)


def test_small_ripple_is_not_an_oscillation():
    t = np.linspace(0.0, 10.0, 10001)
    dp = 28.0 + 0.2 * np.sin(2 * np.pi * t)  # 0.4 kPa peak to peak, below the 1 kPa threshold
    assert compute_metrics(_result(t, dp, np.full_like(t, -3.0)), MODIFIED).mode == "regulation"


def test_crossings_are_interpolated():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 2.0, 0.0, 2.0])
    np.testing.assert_allclose(crossings(t, y, 1.0, +1), [0.5, 2.5])
    np.testing.assert_allclose(crossings(t, y, 1.0, -1), [1.5])


def test_failed_result_gives_failed_metrics():
    m = compute_metrics(failed("spice", "boom", 0.0), INITIAL)
    assert m.mode == "failed" and m.as_dict()["period_s"] is None


def test_an_empty_window_is_a_clear_error():
    from analog.model.params import ParameterError

    t = np.linspace(0.0, 10.0, 101)
    with pytest.raises(ParameterError, match="window"):
        compute_metrics(_result(t, t, t), INITIAL, 20.0, 30.0)


def test_a_window_with_switching_but_too_few_cycles_is_undetermined():
    # the oscillator over 2 s: the dome opens and closes in the last second, one cycle at most
    from analog.backends.simulate import simulate_valve
    from analog.model.params import InitialState, ValveSystem, preset

    system = ValveSystem(preset("initial", damping=20.0), 4.0)
    r = simulate_valve(system, InitialState.closed(system.valve), 2.0, "scipy").raise_for_status()
    m = compute_metrics(r, system.valve)
    assert m.mode == "undetermined" and "fewer than two cycles" in m.note
    r = simulate_valve(system, InitialState.closed(system.valve), 1.0, "scipy").raise_for_status()
    assert compute_metrics(r, system.valve).mode == "closed"  # charging, never opened: closed is right
