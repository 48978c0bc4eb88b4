"""Both back ends on small circuits with closed-form solutions, and on the single valve against
the foundation's single-valve back ends."""

import math

import numpy as np
import pytest

from analog.backends.simulate import simulate
from analog.circuit import Bellows, Chamber, Circuit, FlowSource, Orifice, Pinch, PressureSource, Profile, Tube, Valve
from analog.results.metrics import compute_metrics, crossings
from analog.model.params import InitialState, ValveSystem, preset
from analog.backends.simulate import simulate_valve

BACKENDS = ("spice", "scipy")
#: Smooth linear/orifice circuits: ngspice reltol 1e-6 at TMAX 1 ms and LSODA rtol 1e-8 both
#: land within 1e-3 kPa of the closed form on pressures of 2-50 kPa.
CLOSED_FORM_KPA = 1e-3
#: Same equations, same valve: periods of the circuit and of the foundation back end agree to
#: 0.1% (the scipy circuit ODE uses a finite-difference Jacobian, the foundation an analytic one).
SAME_MODEL_PERIOD_REL = 1e-3
#: The bellows' pressure-dependent part is a ddt() current in ngspice, outside its truncation-
#: error control: at TMAX 1 ms it lags the closed form by 6e-4 relative here (9e-5 at 0.1 ms,
#: measured); the exact nonlinear C='expr' capacitor failed with "timestep too small" instead.
BELLOWS_SPICE_REL = 1e-3


def _at(result, name, t):
    """Linear interpolation on the back end's own points (coarse for scipy's long steps)."""
    return float(np.interp(t, result.t_s, result.traces[name]))


def _end(circuit, backend, name, t, saves=None):
    """The trace's value at time t, as the last point of a run that ends there (both back ends
    put a point exactly on the end time, so no interpolation error enters)."""
    r = simulate(circuit, t, backend, saves=saves).raise_for_status()
    assert r.t_s[-1] == pytest.approx(t)
    return float(r.traces[name][-1])


@pytest.mark.parametrize("backend", BACKENDS)
def test_chamber_empties_through_a_tube_exponentially(backend):
    c = Circuit((Chamber("c1", "n1", 0.1), Tube("t1", "n1", "atm", 2.0)), {"n1": 50.0})
    for t in (0.1, 0.3, 0.8):
        assert _end(c, backend, "p(n1)", t) == pytest.approx(50.0 * math.exp(-t / 0.2), abs=CLOSED_FORM_KPA)


@pytest.mark.parametrize("backend", BACKENDS)
def test_pressure_source_charges_a_chamber_through_a_tube(backend):
    c = Circuit(
        (PressureSource("s", "src", Profile.constant(10.0)), Tube("t1", "src", "n1", 1.0), Chamber("c1", "n1", 0.1))
    )
    for t in (0.05, 0.2):
        assert _end(c, backend, "p(n1)", t) == pytest.approx(10.0 * (1 - math.exp(-t / 0.1)), abs=CLOSED_FORM_KPA)


@pytest.mark.parametrize("backend", BACKENDS)
def test_orifice_settles_at_r_q_squared(backend):
    c = Circuit(
        (FlowSource("q", "n1", Profile.constant(3.0)), Chamber("c1", "n1", 0.05), Orifice("o1", "n1", "atm", 2.0))
    )
    r = simulate(c, 12.0, backend, saves=["p(n1)", "q(o1)"]).raise_for_status()
    assert r.traces["p(n1)"][-1] == pytest.approx(2.0 * 3.0**2, abs=CLOSED_FORM_KPA)
    assert r.traces["q(o1)"][-1] == pytest.approx(3.0, abs=1e-4)


@pytest.mark.parametrize("backend", BACKENDS)
def test_orifice_backflow_follows_the_signed_root(backend):
    """Flow against the orifice's a -> b direction: c dp/dt = sqrt((10 - p)/r), so
    sqrt(10 - p) = sqrt(10) - t / (2 c sqrt(r))."""
    c = Circuit(
        (Chamber("c1", "n1", 0.1), Orifice("o1", "n1", "src", 1.0), PressureSource("s", "src", Profile.constant(10.0)))
    )
    u = math.sqrt(10.0) - 0.3 / (2 * 0.1)
    assert _end(c, backend, "p(n1)", 0.3) == pytest.approx(10.0 - u * u, abs=CLOSED_FORM_KPA)
    assert _end(c, backend, "q(o1)", 0.3, saves=["p(n1)", "q(o1)"]) < 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_bellows_capacitance_rises_with_pressure(backend):
    """Constant inflow into C(p) = c0 + c1 p: c0 p + c1 p^2 / 2 = q t."""
    c = Circuit((FlowSource("q", "n1", Profile.constant(1.0)), Bellows("b1", "n1", 0.06, 0.01)))
    r = simulate(c, 1.0, backend).raise_for_status()
    expected = (-0.06 + math.sqrt(0.06**2 + 2 * 0.01 * 1.0)) / 0.01
    tol = {"abs": CLOSED_FORM_KPA} if backend == "scipy" else {"rel": BELLOWS_SPICE_REL}
    assert r.traces["p(n1)"][-1] == pytest.approx(expected, **tol)


@pytest.mark.parametrize("backend", BACKENDS)
def test_pinch_resistance_follows_its_schedule(backend):
    sched = Profile.pulse(1.0, 5.0, 1.0, 3.0, 1e-3)
    c = Circuit(
        (FlowSource("q", "n1", Profile.constant(2.0)), Chamber("c1", "n1", 0.02), Pinch("p1", "n1", "atm", sched))
    )
    assert _end(c, backend, "p(n1)", 0.9) == pytest.approx(2.0, abs=CLOSED_FORM_KPA)  # q r, RC = 0.02 s
    assert _end(c, backend, "p(n1)", 2.9) == pytest.approx(10.0, abs=CLOSED_FORM_KPA)  # RC = 0.1 s, 19 RC later
    assert _end(c, backend, "r(p1)", 2.0, saves=["p(n1)", "r(p1)"]) == pytest.approx(5.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_single_valve_circuit_matches_the_single_valve_back_end(backend):
    v = preset("initial", damping=20.0)
    c = Circuit(
        (
            FlowSource("qin", "chamber", Profile.constant(4.0)),
            Chamber("c0", "chamber", 0.06),
            Valve("valve", "chamber", "atm", v),
        )
    )
    r = simulate(c, 12.0, backend).raise_for_status()
    mine = compute_metrics(r.valve(c.valves[0].name), v, 4.0, 12.0)
    ref = compute_metrics(simulate_valve(ValveSystem(v, 4.0), InitialState.closed(v), 12.0, backend), v, 4.0, 12.0)
    assert mine.mode == ref.mode == "oscillation"
    assert mine.period_s == pytest.approx(ref.period_s, rel=SAME_MODEL_PERIOD_REL)


@pytest.mark.parametrize("backend", BACKENDS)
def test_push_holds_the_dome_near_its_target(backend):
    """A finger with gain 1000/s holds the dome within A_v/(b g) = 0.023 mm/kPa of its target:
    with the ~20-40 kPa imbalance of the closed dome it stays within 1 mm."""
    v = preset("initial", damping=20.0)
    valve = Valve(
        "valve",
        "chamber",
        "atm",
        v,
        push_gain=Profile.pulse(0.0, 1000.0, 0.5, 0.8, 1e-3),
        push_target=Profile.constant(-4.0),
    )
    c = Circuit((FlowSource("qin", "chamber", Profile.constant(4.0)), Chamber("c0", "chamber", 0.06), valve))
    r = simulate(c, 1.0, backend).raise_for_status()
    assert _at(r, "x(valve)", 0.75) == pytest.approx(-4.0, abs=1.0)
    assert abs(_at(r, "x(valve)", 0.45) + 4.0) > 3.0  # before the push: far from the target
    assert abs(_at(r, "x(valve)", 0.95) + 4.0) > 1.0  # let go: the dome law takes over again


@pytest.mark.spice
def test_two_valves_each_get_their_own_event():
    """A cascade: v2 only opens after v1 has pushed air into act1; both switch branches in the
    scipy run, and the first openings agree with ngspice within 10 ms."""
    v = preset("initial", damping=20.0)
    c = Circuit(
        (
            FlowSource("qin", "chamber", Profile.constant(4.0)),
            Chamber("c0", "chamber", 0.06),
            Valve("v1", "chamber", "act1", v),
            Bellows("act1", "act1", 0.3),
            Valve("v2", "act1", "act2", v),
            Bellows("act2", "act2", 0.1),
            Tube("vent", "act2", "atm", 2.0),
        )
    )
    res = {b: simulate(c, 8.0, b).raise_for_status() for b in BACKENDS}
    assert res["scipy"].stats["events"] >= 4
    for name in ("v1", "v2"):
        first = [crossings(r.t_s, r.traces[f"x({name})"], v.x_open_mm, +1)[0] for r in res.values()]
        assert abs(first[0] - first[1]) < 0.01
    assert (
        crossings(res["scipy"].t_s, res["scipy"].traces["x(v1)"], v.x_open_mm, +1)[0]
        < crossings(res["scipy"].t_s, res["scipy"].traces["x(v2)"], v.x_open_mm, +1)[0]
    )


@pytest.mark.spice
def test_everything_on_runs_the_same_circuit_as_lean():
    """The sequencer with every effect switched on (control ports on both valves, PWL sources,
    bellows subcircuits, .save all) runs and gives the lean run's switching times: the extra
    machinery is inert. (Without the .ic of the control nodes it stopped at t = 1e-14 s.)"""
    from analog.scenes.scene import load_scene

    scene = load_scene("sequencer")
    lean, full = (
        simulate(scene.circuit, 8.0, "spice", saves=scene.saves, lean=flag).raise_for_status() for flag in (True, False)
    )
    for name in ("v1", "v2"):
        x_open = scene.circuit.element(name).valve.x_open_mm
        a, b = (crossings(r.t_s, r.traces[f"x({name})"], x_open, +1) for r in (lean, full))
        assert len(a) == len(b) >= 1 and np.max(np.abs(a - b)) < 1e-3
