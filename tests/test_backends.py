"""Both back ends on the paper's cases: scipy against a tight Radau reference (errors in units
of the requested tolerance), and ngspice against scipy with named tolerances."""

import numpy as np
import pytest

from analog.results.metrics import compute_metrics
from analog.model.params import ValveSystem, preset
from analog.backends.settings import ScipySettings, SpiceSettings
from analog.backends.simulate import simulate_valve
from analog.scenes.single_valve import start_state

CASES = {
    "initial-q4": (ValveSystem(preset("initial", damping=20), 4.0), "closed"),
    "modified-q15": (ValveSystem(preset("modified", damping=20), 15.0), "closed"),
}
REF_DURATION, REF_WINDOW = 6.0, (3.0, 6.0)


@pytest.fixture(scope="module")
def radau_reference():
    """Radau at rtol = atol = 1e-10 (the studied tolerances are 1e-5 and 1e-7)."""
    out = {}
    for name, (system, start) in CASES.items():
        r = simulate_valve(
            system,
            start_state(system, start),
            REF_DURATION,
            "scipy",
            settings={"scipy": ScipySettings("Radau", rtol=1e-10, atol=1e-10)},
        ).raise_for_status()
        out[name] = compute_metrics(r, system.valve, *REF_WINDOW)
    return out


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("method", ["LSODA", "BDF", "Radau", "RK45", "DOP853"])
@pytest.mark.parametrize("rtol", [1e-5, 1e-7])
def test_scipy_period_error_in_units_of_rtol(radau_reference, case, method, rtol):
    system, start = CASES[case]
    r = simulate_valve(
        system,
        start_state(system, start),
        REF_DURATION,
        "scipy",
        settings={"scipy": ScipySettings(method, rtol=rtol, atol=rtol * 1e-2)},
    ).raise_for_status()
    m, ref = compute_metrics(r, system.valve, *REF_WINDOW), radau_reference[case]
    assert m.mode == ref.mode == "oscillation"
    # Period: a clean invariant of the cycle. Global error stays within 10 rtol (measured <= 5).
    assert abs(m.period_s - ref.period_s) / ref.period_s <= 10 * rtol
    # Peaks are sample extremes: a solver with long steps samples the sharp opening peak
    # coarsely (measured up to 6e-4 for DOP853), so they get a sampling tolerance, not rtol.
    assert abs(m.dp_max_kpa - ref.dp_max_kpa) / ref.dp_max_kpa <= 1e-3
    assert abs(m.dp_min_kpa - ref.dp_min_kpa) <= 0.05


# ngspice vs scipy. Tolerances, and why:
PERIOD_REL = 2e-3  # gear order 2 at TMAX = 1 ms against a 1e-8 scipy run; measured 1e-4 to 7e-4
PEAK_REL = 2e-3  # same source of error; measured 6e-5 to 7e-4
TROUGH_ABS = 0.05  # kPa; the trough (1.7 or 4.7 kPa) is shallow, measured 3e-3 kPa
EQUILIBRIUM_ABS = 1e-4  # kPa and mm; a settled node is integrated exactly, measured 1e-10


def _both(system, start, duration=30.0):
    x0 = start_state(system, start)
    spice = simulate_valve(system, x0, duration, "spice", {"spice": SpiceSettings()}).raise_for_status()
    scipy = simulate_valve(
        system, x0, duration, "scipy", {"scipy": ScipySettings("LSODA", 1e-8, 1e-10)}
    ).raise_for_status()
    return [compute_metrics(r, system.valve) for r in (spice, scipy)]


@pytest.mark.spice
@pytest.mark.parametrize("model, q_in", [("initial", 4.0), ("modified", 15.0)])
def test_ngspice_and_scipy_oscillate_alike_from_the_closed_start(model, q_in):
    system = ValveSystem(preset(model, damping=20), q_in)
    sp_, sc = _both(system, "closed")
    assert sp_.mode == sc.mode == "oscillation"
    assert sp_.n_cycles >= 10
    assert abs(sp_.period_s - sc.period_s) / sc.period_s <= PERIOD_REL
    assert abs(sp_.dp_max_kpa - sc.dp_max_kpa) / sc.dp_max_kpa <= PEAK_REL
    assert abs(sp_.dp_min_kpa - sc.dp_min_kpa) <= TROUGH_ABS
    assert abs(sp_.t_open_s - sc.t_open_s) / sc.period_s <= PERIOD_REL * 5


@pytest.mark.spice
def test_modified_model_regulates_from_the_equilibrium_start_in_both_back_ends():
    # The coexistence of the paper: same valve, same Q_in = 15, b = 20; only the start differs.
    system = ValveSystem(preset("modified", damping=20), 15.0)
    from analog.analysis.equilibria import stable_open_equilibrium

    eq = stable_open_equilibrium(system)
    sp_, sc = _both(system, "equilibrium")
    for m in (sp_, sc):
        assert m.mode == "regulation"
        assert m.dp_max_kpa - m.dp_min_kpa < 1e-3  # settled: no oscillation left
        assert abs(m.dp_final_kpa - eq.dp_kpa) <= EQUILIBRIUM_ABS
        assert abs(m.x_final_mm - eq.x_mm) <= EQUILIBRIUM_ABS
        assert abs(m.q_out_final_slpm - 15.0) <= 1e-4


@pytest.mark.spice
def test_results_share_one_shape_and_flows_agree_with_the_physics():
    from analog.model.numeric import ValveFunctions

    system = ValveSystem(preset("initial", damping=20), 4.0)
    x0 = start_state(system, "closed")
    for backend in ("spice", "scipy"):
        r = simulate_valve(system, x0, 3.0, backend).raise_for_status()
        # ngspice (39) with UIC records no t = 0 row: its first row is the first step
        assert r.backend == backend and 0.0 <= r.t_s[0] <= 1e-4 and r.t_s[-1] == pytest.approx(3.0)
        assert np.all(np.diff(r.t_s) >= 0)
        if backend == "spice":
            # ngspice's own B-source current must follow the one orifice law (scipy computes
            # Q_out with that law after the fact, so for scipy this would prove nothing)
            q = ValveFunctions(system.valve).flow_slpm(r.dp_kpa, r.x_mm)
            np.testing.assert_allclose(r.q_out_slpm, q, rtol=1e-6, atol=1e-6)
        # mass balance over the run: integral of (Q_in - Q_out) = C0 * (dp_end - dp_start)
        stored = system.c0 * (r.dp_kpa[-1] - r.dp_kpa[0])
        passed = np.trapezoid(system.q_in_slpm - r.q_out_slpm, r.t_s)
        assert passed == pytest.approx(stored, abs=2e-3 * system.q_in_slpm * 3.0)
