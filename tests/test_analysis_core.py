"""Building blocks of the analysis: Jacobian, nullclines, folds, stability ranges, fitting,
mode map (with its confirmation by transients)."""

import numpy as np
import pytest

from analog.analysis.design import classify_equilibria, mode_map, simulated_modes
from analog.analysis.equilibria import equilibria, jacobian
from analog.analysis.fitting import EXAMPLE_CSV, PressureFlowData, branch_curves, fit, fit_open_conductance, load_csv
from analog.analysis.nullclines import equilibrium_flow_slope, folds, nullclines
from analog.analysis.stability import min_damping_at, stable_inflow_ranges
from analog.model.numeric import branch_rhs
from analog.model.params import ParameterError, ValveSystem, preset

#: central differences with h = 1e-6 (kPa, mm) on functions of size ~1e2-1e4: ~1e-7 relative
FD_REL = 1e-5


@pytest.mark.parametrize(
    "model, q, overrides", [("initial", 20.0, {}), ("modified", 30.0, {}), ("modified", 25.0, {"rho": 0.5})]
)
def test_jacobian_matches_finite_differences(model, q, overrides):
    system = ValveSystem(preset(model, **overrides), q)
    rhs, _ = branch_rhs(system, "open")
    for e in equilibria(system):
        y = np.array([e.dp_kpa, e.x_mm])
        jac = jacobian(system, *y)
        h = 1e-6
        fd = np.column_stack([(np.array(rhs(0, y + h * d)) - np.array(rhs(0, y - h * d))) / (2 * h) for d in np.eye(2)])
        assert np.allclose(jac, fd, rtol=FD_REL, atol=FD_REL * np.abs(jac).max())


def test_nullclines_cross_at_the_equilibria():
    system = ValveSystem(preset("initial"), 20.0)
    eqs = equilibria(system)
    assert len(eqs) == 3
    n = nullclines(system, np.array([e.x_mm for e in eqs]))
    # the equilibria solve the regularised root (relative error eps^2 / 4 dp^2 ~ 5e-9 at
    # eps = 1e-3 kPa), the nullclines use the plain root of Eqs. 19-20: 1e-7 relative
    assert np.allclose(n.dp_x_kpa, n.dp_q_kpa, rtol=1e-7)  # Eqs. 17 and 20 meet
    assert np.allclose(n.q_x_slpm, system.q_in_slpm, rtol=1e-7)  # Eq. 19


def test_folds_bound_the_three_equilibria_range():
    valve = preset("initial")
    fo = folds(valve)
    assert fo.coexistence and fo.q_minus_slpm < fo.q_plus_slpm
    for x in (fo.x_plus_mm, fo.x_minus_mm):
        assert abs(equilibrium_flow_slope(valve, x)) < 1e-6
    mid = 0.5 * (fo.q_minus_slpm + fo.q_plus_slpm)
    assert len(equilibria(ValveSystem(valve, mid))) == 3
    assert len(equilibria(ValveSystem(valve, 0.98 * fo.q_minus_slpm))) == 1
    assert len(equilibria(ValveSystem(valve, 1.02 * fo.q_plus_slpm))) == 1


def test_stable_regulation_inflows_follow_eq35_and_eq30():
    # Fig. 7/8: no stable regulation at b = 1 or 100 for psi = 10; at b = 1e4 a range whose
    # lower end is where Eq. 35 gives b_min = 1e4 and whose upper end is the Q+ fold (det = 0)
    for b in (1.0, 100.0):
        assert stable_inflow_ranges(ValveSystem(preset("initial", damping=b), 1.0)) == []
    system = ValveSystem(preset("initial", damping=1e4), 1.0)
    (r,) = stable_inflow_ranges(system)
    assert r.q_lo_slpm < 15.0 < r.q_hi_slpm
    assert min_damping_at(system, r.x_lo_mm) == pytest.approx(1e4, rel=1e-6)
    assert r.q_hi_slpm == pytest.approx(folds(system.valve).q_plus_slpm, rel=1e-6)


def test_fit_recovers_the_initial_conductance_from_its_own_curve():
    valve = preset("initial")
    q, p = branch_curves(valve, 80.0)["open"]
    qs = np.linspace(25.0, 75.0, 12)
    data = PressureFlowData(qs, np.interp(qs, q, p), tuple("open" for _ in qs))
    start = valve.with_overrides(c_i=6.0, s_inf=0.3)
    res = fit_open_conductance(start, data)
    # the curve is interpolated on a 3000-point grid: 1e-4 relative
    assert res.values["c_i"] == pytest.approx(4.5, rel=1e-4)
    assert res.values["s_inf"] == pytest.approx(0.7, rel=1e-4)


def test_fit_recovers_the_modified_shift_psi_and_conductance():
    valve = preset("modified")
    curves = branch_curves(valve, 60.0)
    qr, qo = np.linspace(3.0, 25.0, 8), np.linspace(25.0, 60.0, 8)
    data = PressureFlowData(
        np.r_[qr, qo],
        np.r_[np.interp(qr, *curves["regulation"]), np.interp(qo, *curves["open"])],
        tuple(["regulation"] * 8 + ["open"] * 8),
    )
    start = valve.with_overrides(x_shift_mm=3.0, psi_per_mm=1.5, c_i=3.5, s_inf=0.4)
    res = fit(start, data, ("x_shift_mm", "psi_per_mm", "c_i", "s_inf"))
    for name in ("x_shift_mm", "psi_per_mm", "c_i", "s_inf"):
        assert res.values[name] == pytest.approx(getattr(valve, name), rel=1e-4)


def test_example_data_is_labelled_and_fits_the_power_law():
    text = EXAMPLE_CSV.read_text()
    assert "GENERATED" in text and "0.032" in text and "1.68" in text
    data = load_csv(EXAMPLE_CSV)
    assert np.allclose(data.dp_kpa, 0.032 * data.q_slpm**1.68, atol=1e-4)
    res = fit_open_conductance(preset("initial"), data)
    # Eq. 13 cannot follow a power law exactly; within 1 kPa over 7..73 kPa is what Fig. 6 shows
    assert res.rms_kpa < 1.0 and res.n_skipped == 1  # the 20 SLPM point lies below p-_snap


def test_load_csv_rejects_missing_columns(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("flow,pressure\n1,2\n")
    with pytest.raises(ParameterError, match="q_out_slpm"):
        load_csv(bad)


def test_mode_map_of_both_designs_confirmed_by_transients():
    # Sec. 6: the original valve (rho = 0) has oscillation and regulation at Q_in = 10; the
    # non-closing valve (rho = 1) has no regulation there (Q-_reg = 17.4 SLPM) but oscillates
    original, nonclosing = preset("modified"), preset("modified", rho=1.0)
    (row0,) = mode_map(ValveSystem(original, 1.0), [10.0])
    (row1,) = mode_map(ValveSystem(nonclosing, 1.0), [10.0])
    assert (row0.oscillation, row0.regulation, row0.open) == (True, True, False)
    assert (row1.oscillation, row1.regulation, row1.open) == (True, False, False)
    sim0 = simulated_modes(ValveSystem(original, 10.0), "scipy", 10.0)
    sim1 = simulated_modes(ValveSystem(nonclosing, 10.0), "scipy", 10.0)
    assert sim0 == {"closed_start": "oscillation", "regulation_start": "regulation"}
    assert sim1 == {"closed_start": "oscillation", "regulation_start": None}
    # at 30 SLPM the original valve has regulation and fully open, and no oscillation
    (row30,) = mode_map(ValveSystem(original, 1.0), [30.0])
    assert (row30.oscillation, row30.regulation, row30.open) == (False, True, True)
    reg, opn = classify_equilibria(ValveSystem(original, 30.0))
    assert reg.x_mm < opn.x_mm
    assert simulated_modes(ValveSystem(original, 30.0), "scipy", 10.0)["closed_start"] == "open"


def test_hopf_in_q_in_is_where_the_equilibrium_changes_stability():
    from analog.analysis.bifurcation import hopf_points
    from analog.analysis.equilibria import equilibria as eqs_of

    system = ValveSystem(preset("initial"), 1.0)
    points = hopf_points(system, "qin", np.linspace(1.0, 40.0, 5))
    assert points
    for h in points:
        e = min(eqs_of(ValveSystem(system.valve, h.q_slpm)), key=lambda e: abs(e.x_mm - h.x_mm))
        assert abs(e.trace) < 1e-6 * abs(e.det) ** 0.5 and e.det > 0
        near = [
            min(eqs_of(ValveSystem(system.valve, h.q_slpm * f)), key=lambda e: abs(e.x_mm - h.x_mm))
            for f in (1 - 1e-4, 1 + 1e-4)
        ]
        assert near[0].stable != near[1].stable


@pytest.mark.slow
def test_full_mode_map_confirmed_by_transients():
    # the long form of the mode-map check: every inflow of a 1..40 SLPM grid, both designs
    for rho in (0.0, 1.0):
        valve = preset("modified", rho=rho)
        for row in mode_map(ValveSystem(valve, 1.0), np.linspace(1.0, 40.0, 10)):
            sim = simulated_modes(ValveSystem(valve, row.q_in_slpm), "scipy", 20.0)
            assert (sim["closed_start"] == "oscillation") == row.oscillation, row
            if sim["regulation_start"] is not None:
                assert (sim["regulation_start"] == "regulation") == row.regulation, row


def test_shipped_example_data_is_what_its_header_says():
    # the example CSV is labelled as generated from dp = 0.032 Q^1.68: regenerate and compare
    from analog.analysis.fitting import EXAMPLE_CSV, load_csv, power_law_data

    data = load_csv(EXAMPLE_CSV)
    again = power_law_data(data.q_slpm)
    np.testing.assert_allclose(data.dp_kpa, again.dp_kpa, rtol=0, atol=0.5e-4)  # rounded to 1e-4 kPa
    assert set(data.mode) == {"open"}
