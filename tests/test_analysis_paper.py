"""The paper's statements on the dynamics (Secs. 4-6), as assertions with named tolerances."""

import math

import numpy as np
import pytest

from analog.analysis.bifurcation import cycle_fold, hopf_points, stable_cycle_exists
from analog.analysis.cycles import principal_cycles
from analog.analysis.design import psi_cusp, q_reg_line, q_reg_minus_closed_form
from analog.analysis.equilibria import equilibria
from analog.analysis.fitting import EXAMPLE_CSV, load_csv, refit_for
from analog.analysis.nullclines import folds
from analog.analysis.stability import regulation_damping
from analog.model.numeric import ValveFunctions
from analog.model.params import ValveSystem, preset

#: The paper prints b_min = 1230 N s/mm (Sec. 4.3) from Table 1, whose spring constants carry
#: two significant figures (k_s = 2.9e7, k_r = 3.6e8); Eq. 35 on those values gives 1240.
#: A 1.5 % band covers the rounding of the table, not a different formula.
B_MIN_PAPER = 1230.0
B_MIN_REL_TOL = 0.015
#: "at b ~ 220 N s/mm they disappear in a fold of limit cycles" (Sec. 5.2): two significant
#: figures read from Fig. 14, so 5 %.
B_FOLD_PAPER = 220.0
B_FOLD_REL_TOL = 0.05
#: psi_cusp ~ 0.22 /mm (Sec. 4.2) comes from c_i, s_inf refitted per psi to the measured open
#: state (Fig. 23), which we do not have; refitted to the power law of Fig. 3 instead the cusp
#: moves. A factor 1.5 is what we can claim (see docs/analysis.md).
PSI_CUSP_PAPER = 0.22
PSI_CUSP_FACTOR = 1.5


def initial(**kw):
    return preset("initial", **kw)


def test_b_min_eq35_matches_paper_and_separates_stability():
    system = ValveSystem(initial(psi_per_mm=10.0), 15.0)
    rep = regulation_damping(system)
    assert rep.b_min == pytest.approx(B_MIN_PAPER, rel=B_MIN_REL_TOL)
    # Eq. 35 as printed, evaluated with the rendered physics at the same equilibrium
    fns = ValveFunctions(system.valve)
    x = rep.equilibrium.x_mm
    printed = (
        -(2 * system.valve.area_mm2 * system.c0 / fns.conductance(x))
        * fns.spring_pressure_slope(x)
        * math.sqrt(fns.spring_pressure_kpa(x))
    )
    assert rep.b_min == pytest.approx(float(printed), rel=1e-6)  # regularised root: eps^2/dp^2
    # the damping of Eq. 35 is where the equilibrium turns stable (Fig. 8: b2 unstable, b3 stable)
    below = equilibria(ValveSystem(initial(damping=rep.b_min * 0.99), 15.0))[0]
    above = equilibria(ValveSystem(initial(damping=rep.b_min * 1.01), 15.0))[0]
    assert not below.stable and above.stable


def test_initial_model_supercritical_hopf_where_the_cycle_vanishes():
    base = ValveSystem(initial(), 15.0)
    hopf = hopf_points(base, "damping", [100.0, 1000.0, 2000.0, 1e4])
    assert len(hopf) == 1
    h = hopf[0]
    b_min = regulation_damping(base).b_min
    assert h.value == pytest.approx(b_min, rel=1e-8)  # Eq. 35 is tr J = 0
    assert h.kind == "supercritical" and h.l1 < 0  # Sec. 4.3: supercritical
    # a supercritical Hopf cycle has amplitude^2 proportional to b_H - b: the cycle shrinks to
    # nothing at the Hopf point. Fit amplitude^2 at two dampings below and extrapolate to zero.
    amps = {}
    for b in (h.value - 40.0, h.value - 10.0):
        cycles = principal_cycles(ValveSystem(initial(damping=b), 15.0))
        assert len(cycles) == 1 and cycles[0].stable
        amps[b] = 0.5 * (cycles[0].dp_max_kpa - cycles[0].dp_min_kpa)
    (b1, a1), (b2, a2) = sorted(amps.items())
    b_zero = b2 + a2**2 * (b2 - b1) / (a1**2 - a2**2)
    # 1 N s/mm: the square-root law holds to second order in the amplitude (a few kPa here)
    assert b_zero == pytest.approx(h.value, abs=1.0)
    # above the Hopf point: no cycle, stable equilibrium (Fig. 9A, green)
    above = ValveSystem(initial(damping=1.05 * h.value), 15.0)
    assert principal_cycles(above) == []
    assert equilibria(above)[0].stable


def test_modified_model_equilibrium_stable_for_every_b():
    for b in np.geomspace(1.0, 1e6, 25):
        eqs = equilibria(ValveSystem(preset("modified", damping=float(b)), 15.0))
        assert len(eqs) == 1 and eqs[0].stable, f"b = {b}"


def test_modified_model_fold_of_limit_cycles_near_220():
    base = ValveSystem(preset("modified"), 15.0)
    b_fold = cycle_fold(base, "damping", 150.0, 300.0, rel_tol=1e-3)
    assert b_fold == pytest.approx(B_FOLD_PAPER, rel=B_FOLD_REL_TOL)
    # just below the fold the stable cycle and the unstable one inside it both exist and have
    # nearly met; just above, neither does
    near = principal_cycles(ValveSystem(preset("modified", damping=0.99 * b_fold), 15.0))
    assert [c.stable for c in near] == [False, True]
    inner, outer = near
    far = principal_cycles(ValveSystem(preset("modified", damping=100.0), 15.0))
    gap_near = outer.dp_section_kpa - inner.dp_section_kpa
    gap_far = far[1].dp_section_kpa - far[0].dp_section_kpa
    assert 0 < gap_near < 0.2 * gap_far
    assert not stable_cycle_exists(ValveSystem(preset("modified", damping=1.01 * b_fold), 15.0))


def test_q_reg_minus_grows_linearly_with_rho():
    valve = preset("modified")
    rhos, q = q_reg_line(valve, np.linspace(0.0, 1.0, 6))
    slope, intercept = np.polyfit(rhos, q, 1)
    assert np.max(np.abs(np.polyval([slope, intercept], rhos) - q)) < 1e-9 * q.max()
    assert abs(intercept) < 1e-9 * q.max()
    # the slope is Eq. 38's c_i sqrt(p_S(x_open)), and Q-_reg is the lowest regulation inflow
    assert q[-1] == pytest.approx(q_reg_minus_closed_form(valve.with_overrides(rho=1.0)), rel=1e-9)
    half = valve.with_overrides(rho=0.5)
    q_half = q_reg_minus_closed_form(half)
    assert equilibria(ValveSystem(half, 0.99 * q_half)) == []
    assert equilibria(ValveSystem(half, 1.01 * q_half))[0].branch == "regulation"


def test_psi_cusp_separates_coexistence():
    data = load_csv(EXAMPLE_CSV)
    refit = refit_for(data)
    cusp = psi_cusp(initial(), refit=refit)
    assert PSI_CUSP_PAPER / PSI_CUSP_FACTOR < cusp < PSI_CUSP_PAPER * PSI_CUSP_FACTOR
    below = refit(initial(psi_per_mm=0.9 * cusp))
    above = refit(initial(psi_per_mm=1.1 * cusp))
    assert not folds(below).coexistence and folds(above).coexistence
    # "decreasing psi decreases the range of coexistence, i.e. Q+_fold decreases" (Sec. 4.2)
    f1, f10 = folds(refit(initial(psi_per_mm=1.0))), folds(refit(initial(psi_per_mm=10.0)))
    assert f1.q_plus_slpm < f10.q_plus_slpm
