"""Limit cycles from the Poincare section against transient simulations in both back ends."""

import numpy as np
import pytest

from analog.model import physics as ph
from analog.analysis.cycles import Section, limit_cycles, principal_cycles
from analog.analysis.equilibria import spring_extrema
from analog.analysis.trajectory import Line, integrate
from analog.results.metrics import compute_metrics
from analog.model.params import InitialState, ValveSystem, preset
from analog.backends.simulate import simulate_valve

#: Period: scipy runs at rtol 1e-8 and ngspice at RELTOL 1e-6 with steps <= 1 ms; the period
#: is a median of upward crossings over ~10-30 cycles, so 2e-3 relative is a loose bound.
PERIOD_REL = 2e-3
#: Peaks: ngspice reports points at most TMAX = 1 ms apart; near the peak dp moves by well
#: under 0.3 kPa in that time.
PEAK_ABS_KPA = 0.3

CASES = [("initial", 4.0, 20.0), ("modified", 15.0, 20.0), ("modified", 15.0, 100.0)]


@pytest.fixture(scope="module")
def cycles_by_case():
    out = {}
    for model, q, b in CASES:
        system = ValveSystem(preset(model, damping=b), q)
        out[(model, q, b)] = (system, [c for c in principal_cycles(system) if c.stable][-1])
    return out


@pytest.mark.parametrize("backend", ["spice", "scipy"])
@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-q{c[1]:g}-b{c[2]:g}")
def test_stable_cycle_matches_transient(cycles_by_case, case, backend):
    system, cycle = cycles_by_case[case]
    result = simulate_valve(system, InitialState.closed(system.valve), 20.0, backend).raise_for_status()
    m = compute_metrics(result, system.valve, t_from_s=8.0)
    assert m.mode == "oscillation"
    assert m.period_s == pytest.approx(cycle.period_s, rel=PERIOD_REL)
    assert m.dp_max_kpa == pytest.approx(cycle.dp_max_kpa, abs=PEAK_ABS_KPA)
    assert m.dp_min_kpa == pytest.approx(cycle.dp_min_kpa, abs=PEAK_ABS_KPA)


def test_initial_cycle_is_the_papers_relaxation_oscillation(cycles_by_case):
    # Sec. 4.3 / Fig. 8(i): at low damping the cycle is a relaxation oscillation whose maximum
    # lies close to the quasi-static opening pressure p+_snap, and which empties the chamber
    # below the closing pressure p-_snap before the dome snaps back.
    system, c = cycles_by_case[("initial", 4.0, 20.0)]
    snap = spring_extrema(system.valve, ph.CLOSED)
    assert snap.p_max_kpa < c.dp_max_kpa < 1.1 * snap.p_max_kpa
    assert c.dp_min_kpa < snap.p_min_kpa
    assert abs(c.multiplier) < 1e-3  # strongly attracting (noise-level P')


@pytest.mark.parametrize("backend", ["spice", "scipy"])
def test_unstable_cycle_separates_regulation_from_oscillation(backend):
    # modified model, Q_in = 15, b = 20: starts just inside the unstable cycle settle in the
    # regulation mode, starts just outside it oscillate (Sec. 5.2, Fig. 15A)
    system = ValveSystem(preset("modified"), 15.0)
    unstable = [c for c in principal_cycles(system) if not c.stable]
    assert len(unstable) == 1
    u = unstable[0]
    assert u.sliding and u.multiplier == float("inf")
    modes = {}
    for label, dp0 in (("inside", u.dp_section_kpa - 1.0), ("outside", u.dp_section_kpa + 1.0)):
        r = simulate_valve(system, InitialState(dp0, u.x_section_mm), 10.0, backend).raise_for_status()
        modes[label] = compute_metrics(r, system.valve, t_from_s=5.0).mode
    assert modes == {"inside": "regulation", "outside": "oscillation"}


def test_scan_and_iteration_find_the_same_cycles():
    system = ValveSystem(preset("modified", damping=100.0), 15.0)
    scanned = limit_cycles(system, n=24)
    iterated = principal_cycles(system)
    assert [c.stable for c in scanned] == [c.stable for c in iterated] == [False, True]
    for a, b in zip(scanned, iterated):
        assert a.dp_section_kpa == pytest.approx(b.dp_section_kpa, abs=1e-6)


def test_backward_integration_retraces_a_forward_orbit():
    # away from the sliding band the flow is reversible: forward then backward returns home
    # (near the Hopf point, where the flow neither contracts nor expands much per turn; on a
    # relaxation cycle the backward flow expands errors by 1e11 per turn)
    system = ValveSystem(preset("initial", damping=1200.0), 15.0)
    sec = Section(system)
    start = sec.dp_eq + 5.0
    fwd = integrate(system, start, sec.x_mm, [Line("x", sec.x_mm, -1)])
    assert fwd.stopped == "lines"
    dp1, x1 = fwd.end
    # backward the flow turns counter-clockwise: up through dp_eq on the right, then leftward
    # through the upper half-line where the forward orbit started
    back = integrate(system, dp1, x1, [Line("dp", sec.dp_eq, +1), Line("x", sec.x_mm, -1)], backward=True)
    assert back.stopped == "lines"
    assert back.end[0] == pytest.approx(start, abs=1e-5)


def test_cycles_without_equilibrium_when_rho_blocks_regulation():
    # rho = 1 and Q_in below Q-_reg: no equilibrium at all, yet the valve oscillates
    system = ValveSystem(preset("modified", rho=1.0), 10.0)
    cycles = principal_cycles(system)
    assert len(cycles) == 1 and cycles[0].stable
    r = simulate_valve(system, InitialState.closed(system.valve), 15.0, "scipy").raise_for_status()
    m = compute_metrics(r, system.valve, t_from_s=5.0)
    assert m.period_s == pytest.approx(cycles[0].period_s, rel=PERIOD_REL)
    assert np.isfinite(cycles[0].dp_max_kpa)
