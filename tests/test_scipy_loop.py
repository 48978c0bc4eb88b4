"""The hand-driven segment of the scipy loop (``integrate._segment``) against a plain
``solve_ivp`` call with the same terminal x_open event: the same points, bit for bit, the same
event, counts and dense output."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from analog.backends.ode.assemble import assemble
from analog.backends.ode.integrate import USES_JACOBIAN, _segment
from analog.backends.settings import ScipySettings
from analog.circuit.single_valve import single_valve_circuit
from analog.model import physics as ph
from analog.model.params import ValveSystem, preset
from analog.scenes.single_valve import start_state

SYSTEM = ValveSystem(preset("initial", damping=20.0), 4.0)


def _reference(rhs, jac, t0, t_stop, y0, settings, events, max_step=np.inf):
    """The same segment through ``solve_ivp`` itself (events as (k, x_open, direction))."""
    fns = []
    for k, xo, d in events:

        def event(t, y, k=k, xo=xo):
            return y[k] - xo

        event.terminal, event.direction = True, d
        fns.append(event)
    kwargs = {"jac": jac} if settings.method in USES_JACOBIAN else {}
    return solve_ivp(
        rhs,
        (t0, t_stop),
        y0,
        method=settings.method,
        rtol=settings.rtol,
        atol=settings.atol,
        events=fns,
        dense_output=True,
        max_step=max_step,
        **kwargs,
    )


def _assert_same(seg, sol, t0):
    np.testing.assert_array_equal(np.array(seg.t), sol.t[1:])
    np.testing.assert_array_equal(np.array(seg.y).T, sol.y[:, 1:])
    fired = [j for j, te in enumerate(sol.t_events) if len(te)]
    assert fired == ([] if seg.fired is None else [seg.fired])
    assert (seg.nfev, seg.njev, seg.nlu) == (sol.nfev, sol.njev, sol.nlu)
    tt = np.linspace(t0, sol.t[-1], 257)
    np.testing.assert_array_equal(seg.sol(tt), sol.sol(tt))


@pytest.mark.parametrize("method,rtol", [("LSODA", 1e-8), ("RK45", 1e-6)])
def test_segments_of_the_oscillator_match_solve_ivp(method, rtol):
    """From the closed start to the first opening (terminal event, direction +1), then from
    exactly on x_open on the open branch to the closing (direction -1)."""
    ode = assemble(single_valve_circuit(SYSTEM, start_state(SYSTEM, "closed")))
    settings = ScipySettings(method=method, rtol=rtol)
    k, xo = ode.switch_index[0], ode.x_open_mm[0]
    t, y = 0.0, ode.y0.copy()
    for branch, direction in ((ph.CLOSED, 1.0), (ph.OPEN, -1.0)):
        rhs, jac = ode.functions([branch])
        events = [(k, xo, direction)]
        seg = _segment(rhs, jac, t, 10.0, y, settings, events, True, np.inf)
        sol = _reference(rhs, jac, t, 10.0, y, settings, events)
        assert sol.status == 1 and seg.fired == 0 and seg.failed is None
        _assert_same(seg, sol, t)
        t, y = seg.t[-1], np.array(seg.y[-1])
        y[k] = xo


@pytest.mark.parametrize("method", ["LSODA", "RK45"])
def test_a_segment_without_crossing_and_with_a_capped_step_matches_solve_ivp(method):
    ode = assemble(single_valve_circuit(SYSTEM, start_state(SYSTEM, "closed")))
    settings = ScipySettings(method=method, rtol=1e-7)
    rhs, jac = ode.functions([ph.CLOSED])
    events = [(ode.switch_index[0], ode.x_open_mm[0], 1.0)]
    seg = _segment(rhs, jac, 0.0, 0.05, ode.y0, settings, events, True, 1e-3)
    sol = _reference(rhs, jac, 0.0, 0.05, ode.y0, settings, events, max_step=1e-3)
    assert sol.status == 0 and seg.fired is None and seg.t[-1] == 0.05
    _assert_same(seg, sol, 0.0)


@pytest.mark.parametrize("method", ["LSODA", "DOP853"])
def test_the_earliest_of_two_crossings_in_one_step_ends_the_segment(method):
    """Two terminal events in one step: solve_ivp keeps only the earliest root; so does the loop."""

    def rhs(t, y):
        return [1.0, 2.0]

    def jac(t, y):
        return [[0.0, 0.0], [0.0, 0.0]]

    settings = ScipySettings(method=method, rtol=1e-6)
    events = [(0, 0.5, 1.0), (1, 0.5, 1.0)]
    y0 = np.zeros(2)
    seg = _segment(rhs, jac, 0.0, 1.0, y0, settings, events, True, np.inf)
    sol = _reference(rhs, jac, 0.0, 1.0, y0, settings, events)
    assert seg.fired == 1 and seg.t[-1] == pytest.approx(0.25)
    assert seg.y[-2][1] < 0.5  # the last step began before both crossings
    _assert_same(seg, sol, 0.0)
