"""Grazing x_open crossings: a dome that crosses x_open and comes back inside one step.

(a) A start of the modified valve (b = 200 N s/mm, Q_in = 15 SLPM) is tuned so that the open
dome's next minimum lies 1e-6 mm below x_open (it crosses, for about 0.1 ms) or 1e-6 mm above
it (it misses). The tuning and the crossing time come from an independent integration of the
open branch (DOP853 at rtol 1e-13, the first minimum located as an event on dx/dt). Every
integrator that locates x_open events must close the valve there when the dome crosses, and
only then; their steps there are 0.3-3 ms, far longer than the excursion.

(b) The fold of limit cycles in damping (``cycle_fold``): its bisection decides, near the fold,
whether orbits that pass just beside x_open cross it; the bracketed fold must not move when
the analysis tolerances are tightened 100x.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from analog.analysis.bifurcation import cycle_fold
from analog.analysis.equilibria import equilibria
from analog.analysis.trajectory import FlowSettings, Line, integrate
from analog.backends.settings import CompiledSettings, ScipySettings
from analog.backends.simulate import simulate_valve
from analog.model.numeric import branch_rhs
from analog.model.params import InitialState, ValveSystem, preset

GRAZE_MM = 1e-6
DAMPING = 200.0
Q_IN = 15.0
#: tolerances of the runs under test: their error at the minimum is far below GRAZE_MM
RTOL, ATOL = 1e-10, 1e-12
DURATION_S = 0.6


class Graze:
    """The tuned starts: dp0 (kPa) on x0 = x of the regulation equilibrium (mm), the time of
    the dome's minimum (s) and, for the crossing start, the time it reaches x_open (s)."""

    def __init__(self):
        self.system = ValveSystem(preset("modified", damping=DAMPING), Q_IN)
        self.x_open = self.system.valve.x_open_mm
        eq = equilibria(self.system)[0]
        self.x0 = eq.x_mm
        rhs, _ = branch_rhs(self.system, "open")
        self.rhs = rhs

        def first_minimum(dp0):
            turn = lambda t, y: rhs(t, y)[1]  # noqa: E731 -- dx/dt from - to +: a minimum
            turn.terminal, turn.direction = True, 1.0
            sol = solve_ivp(
                rhs, (0.0, 5.0), [dp0, self.x0], method="DOP853", rtol=1e-13, atol=1e-13, events=turn, dense_output=True
            )
            return sol, float(sol.t_events[0][0]), float(sol.y_events[0][0][1])

        # the minimum falls through x_open as dp0 rises above the equilibrium's: bracket it on a
        # coarse scan
        dps = eq.dp_kpa + np.linspace(1.0, 80.0, 40)
        mins = [first_minimum(d)[2] - self.x_open for d in dps]
        i = next(k for k in range(len(dps) - 1) if mins[k] > 0 >= mins[k + 1])
        lo, hi = dps[i], dps[i + 1]
        self.dp0 = {}
        self.t_min = {}
        for name, offset in (("cross", -GRAZE_MM), ("miss", GRAZE_MM)):
            d = brentq(
                lambda d, offset=offset: first_minimum(d)[2] - (self.x_open + offset), lo, hi, xtol=1e-13, rtol=1e-15
            )
            sol, t_m, x_m = first_minimum(d)
            assert x_m - self.x_open == pytest.approx(offset, rel=1e-3)
            self.dp0[name], self.t_min[name] = d, t_m
            if name == "cross":
                self.t_cross = brentq(lambda t, sol=sol: sol.sol(t)[1] - self.x_open, t_m - 0.05, t_m, xtol=1e-15)
                self.t_below = 2 * (t_m - self.t_cross)  # how long the dome stays below x_open

    def start(self, name: str) -> InitialState:
        return InitialState(self.dp0[name], self.x0)


@pytest.fixture(scope="module")
def graze() -> Graze:
    return Graze()


def _check(graze: Graze, name: str, t, x, who: str) -> None:
    """The crossing start reaches x_open at the reference time and closes (x below x_open
    afterwards); the missing one stays open past its minimum."""
    t, x = np.asarray(t), np.asarray(x)
    t_m = graze.t_min[name]
    window = t < t_m + 0.05
    below = np.flatnonzero(window & (x <= graze.x_open))
    assert t[-1] > t_m + 0.05, f"{who}: the run ended at {t[-1]} s"
    if name == "cross":
        assert below.size, f"{who}: the dome crossed x_open by {GRAZE_MM} mm at t = {graze.t_cross:.6f} s, not seen"
        assert abs(t[below[0]] - graze.t_cross) < 1e-6, (who, t[below[0]], graze.t_cross)
        assert x[np.searchsorted(t, t_m + 0.05)] < graze.x_open - 0.1, f"{who}: the valve did not close"
    else:
        assert not below.size, f"{who}: the dome missed x_open by {GRAZE_MM} mm, but an event at t = {t[below[0]]}"


@pytest.mark.parametrize(
    "backend, settings",
    [
        ("compiled", {"compiled": CompiledSettings(rtol=RTOL, atol=ATOL, method="dopri5")}),
        ("scipy", {"scipy": ScipySettings(rtol=RTOL, atol=ATOL)}),
    ],
)
def test_the_constructed_crossing_lies_inside_one_step(graze, backend, settings):
    # the dome stays below x_open for about 0.1 ms; the steps there (seen on the run that misses,
    # which has no event to shorten them) are many times longer
    assert 0 < graze.t_below < 2e-4
    r = simulate_valve(graze.system, graze.start("miss"), DURATION_S, backend, settings)
    i = np.searchsorted(r.t_s, graze.t_min["miss"])
    assert r.t_s[i] - r.t_s[i - 1] > 5 * graze.t_below


@pytest.mark.compiled
@pytest.mark.parametrize("name", ["cross", "miss"])
@pytest.mark.parametrize("method", ["dopri5", "rodas4", "rosenbrock23"])
def test_compiled_sees_a_grazing_crossing_exactly_when_there_is_one(graze, name, method):
    r = simulate_valve(
        graze.system,
        graze.start(name),
        DURATION_S,
        "compiled",
        settings={"compiled": CompiledSettings(rtol=RTOL, atol=ATOL, method=method)},
    )
    assert r.ok, r.message
    _check(graze, name, r.t_s, r.x_mm, f"compiled {method}")


@pytest.mark.parametrize("name", ["cross", "miss"])
@pytest.mark.parametrize("method", ["LSODA", "RK45", "DOP853", "Radau", "BDF"])
def test_scipy_sees_a_grazing_crossing_exactly_when_there_is_one(graze, name, method):
    r = simulate_valve(
        graze.system,
        graze.start(name),
        DURATION_S,
        "scipy",
        settings={"scipy": ScipySettings(rtol=RTOL, atol=ATOL, method=method)},
    )
    assert r.ok, r.message
    _check(graze, name, r.t_s, r.x_mm, f"scipy {method}")


@pytest.mark.parametrize("name", ["cross", "miss"])
@pytest.mark.parametrize("method", ["LSODA", "DOP853"])
def test_analysis_sees_a_grazing_crossing_exactly_when_there_is_one(graze, name, method):
    # a line no orbit reaches: the path runs for t_max_s and keeps every branch switch
    path = integrate(
        graze.system,
        graze.dp0[name],
        graze.x0,
        [Line("x", -100.0, -1)],
        settings=FlowSettings(method=method, rtol=RTOL, atol=ATOL, t_max_s=DURATION_S),
    )
    _check(graze, name, path.t_s, path.x_mm, f"analysis {method}")


def _fold(q_in: float, lo: float, hi: float, settings: FlowSettings) -> float:
    return cycle_fold(ValveSystem(preset("modified"), q_in), "damping", lo, hi, settings, rel_tol=2e-6)


TIGHT = FlowSettings(rtol=FlowSettings().rtol / 100, atol=FlowSettings().atol / 100)


def test_the_fold_of_cycles_at_15_slpm_does_not_move_with_100x_tighter_tolerances():
    b_default = _fold(Q_IN, 200.0, 240.0, FlowSettings())
    b_tight = _fold(Q_IN, 200.0, 240.0, TIGHT)
    assert b_default == pytest.approx(b_tight, rel=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("q_in, lo, hi", [(12.0, 200.0, 300.0), (20.0, 60.0, 100.0)])
def test_the_fold_of_cycles_at_other_inflows_does_not_move_with_100x_tighter_tolerances(q_in, lo, hi):
    b_default = _fold(q_in, lo, hi, FlowSettings())
    b_tight = _fold(q_in, lo, hi, TIGHT)
    assert b_default == pytest.approx(b_tight, rel=1e-5)
