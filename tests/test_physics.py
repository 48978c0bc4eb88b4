"""The physics against closed forms and the paper's numbers, and its derivatives against
finite differences."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from analog.model import physics as ph
from analog.analysis.equilibria import equilibria, jacobian, spring_extrema
from analog.model.numeric import ValveFunctions
from analog.model.params import INITIAL, MODIFIED, ValveSystem, preset


def test_spring_extremes_match_model_notes():
    # docs/model.md: max 70.0 kPa near -3.87 mm, min 6.85 kPa near 4.77 mm (Table 1);
    # the paper reports opening at 70-77 kPa and closing at about 5 kPa.
    e = spring_extrema(INITIAL, ph.CLOSED)
    assert e.p_max_kpa == pytest.approx(70.0, abs=0.05) and e.x_max_mm == pytest.approx(-3.87, abs=0.01)
    assert e.p_min_kpa == pytest.approx(6.85, abs=0.01) and e.x_min_mm == pytest.approx(4.77, abs=0.01)
    # Table 2 soft curve: the paper fits p+_snap,soft = 40 kPa; docs/model.md: 39.9 kPa.
    soft = spring_extrema(MODIFIED, ph.OPEN)
    assert soft.p_max_kpa == pytest.approx(39.9, abs=0.1)


@pytest.mark.parametrize("valve", [INITIAL, MODIFIED], ids=["initial", "modified"])
def test_spring_is_unloaded_at_rest(valve):
    assert float(ValveFunctions(valve).spring_pressure_kpa(-valve.h0_mm)) == pytest.approx(0.0, abs=1e-12)


def test_spring_slope_matches_eq_24_and_conductance_slope_matches_eq_23():
    v, f = INITIAL, ValveFunctions(INITIAL)
    x = np.linspace(-9.0, 12.0, 41)
    b0, h0, ks, kr = v.b0_mm, v.h0_mm, v.k_s, v.k_r
    l0, bar = math.sqrt(b0**2 + h0**2), np.sqrt(b0**2 + x**2)
    th = math.atan(h0 / b0) + np.arctan(x / b0)
    eq24 = (
        kr / (b0**2 * (x**2 / b0**2 + 1) ** 2)
        - ks * (l0 - bar) / bar
        + ks * x**2 / bar**2
        + ks * x**2 * (l0 - bar) / bar**3
        - 2 * kr * x * th / (b0**3 * (x**2 / b0**2 + 1) ** 2)
    )
    eq24 = eq24 / v.area_mm2 / 1000  # Pa -> kPa, as p_S (docs/model.md)
    np.testing.assert_allclose(f.spring_pressure_slope(x), eq24, rtol=1e-10, atol=1e-12)
    xo = np.linspace(1.01, 12.0, 30)
    eq23 = v.psi_per_mm * v.c_i * np.exp(v.psi_per_mm * (v.x_open_mm - xo)) + v.s_inf
    np.testing.assert_allclose(f.conductance_slope(xo), eq23, rtol=1e-12)


def test_minimum_stabilising_damping_matches_the_paper():
    # Sec. 4.3: psi = 10 /mm, Q_in = 15 SLPM -> b_min = 1230 N s/mm. We find it independently
    # of Eq. 35, as the damping where the analytic Jacobian's trace crosses zero.
    # Tolerance 1.5 %: the paper quotes three figures; docs/model.md computes 1.24e3.
    def trace(b):
        s = ValveSystem(preset("initial", damping=b), 15.0)
        (eq,) = equilibria(s)
        return np.trace(jacobian(s, eq.dp_kpa, eq.x_mm))

    b_min = brentq(trace, 100.0, 1e4, xtol=1e-6)
    assert b_min == pytest.approx(1230.0, rel=0.015)
    # Eq. 35 gives the same number from the closed form.
    s = ValveSystem(INITIAL, 15.0)
    (eq,) = equilibria(s)
    f = ValveFunctions(INITIAL)
    eq35 = (
        -(2 * INITIAL.area_mm2 * s.c0 / f.conductance(eq.x_mm))
        * f.spring_pressure_slope(eq.x_mm)
        * math.sqrt(eq.dp_kpa)
    )
    assert float(eq35) == pytest.approx(b_min, rel=1e-5)  # equal up to the sqrt regularisation


def test_conductance_is_continuous_at_x_open_without_rho_and_jumps_by_rho_ci_with_it():
    for rho in (0.0, 0.3, 1.0):
        v = preset("modified", rho=rho)
        f = ValveFunctions(v)
        closed = float(f.conductance(v.x_open_mm))
        just_open = float(f.conductance(v.x_open_mm + 1e-12))
        assert closed == 0.0
        assert just_open == pytest.approx(rho * v.c_i, abs=1e-9)  # Eq. 37 at x_open+


def test_modified_spring_jumps_down_at_x_open():
    v, f = MODIFIED, ValveFunctions(MODIFIED)
    below = float(f.spring_pressure_kpa(v.x_open_mm))
    above = float(f.spring_pressure_kpa(v.x_open_mm + 1e-12))
    assert below > 70.0 and above < below - 40.0  # stiff loading curve vs shifted soft curve


def test_signed_sqrt_is_odd_smooth_at_zero_and_close_to_sqrt():
    import sympy as sp

    eps = 1e-3
    f = sp.lambdify(ph.dp, ph.signed_sqrt(ph.dp, eps), "numpy")
    v = np.array([1e-2, 1.0, 5.0, 70.0])
    np.testing.assert_allclose(f(-v), -f(v), rtol=0, atol=0)
    assert f(0.0) == 0.0
    # documented bound: relative error eps^2 / (4 v^2)
    rel = np.abs(f(v) / np.sqrt(v) - 1)
    assert np.all(rel <= eps**2 / (4 * v**2) * 1.001)


QUANTITIES = ("spring_pressure", "conductance", "flow", "dome_velocity")


@pytest.mark.parametrize("valve", [INITIAL, preset("modified", rho=0.4)], ids=["initial", "modified-rho"])
@pytest.mark.parametrize("branch", ph.BRANCHES)
def test_analytic_derivatives_match_finite_differences(valve, branch):
    f, args = ValveFunctions(valve).scalar(branch), ValveFunctions(valve).args
    rng = np.random.default_rng(7)
    side = (-valve.h0_mm, valve.x_open_mm - 0.2) if branch == ph.CLOSED else (valve.x_open_mm + 0.2, 14.0)
    for _ in range(20):
        dp, x = rng.uniform(-10.0, 80.0), rng.uniform(*side)
        for q in QUANTITIES:
            for var, h in (("ddp", 1e-5), ("dx", 1e-6)):
                if var == "ddp":
                    fd = (f[q](dp + h, x, *args) - f[q](dp - h, x, *args)) / (2 * h)
                else:
                    fd = (f[q](dp, x + h, *args) - f[q](dp, x - h, *args)) / (2 * h)
                exact = f[f"{q}_{var}"](dp, x, *args)
                assert exact == pytest.approx(fd, rel=1e-6, abs=1e-6), (q, var, dp, x)
