"""A mode label agrees with the valve's own motion and with stability, in every back end and in
the analysis (``analog.model.modes``, ``analog.results.metrics``; docs/model.md, "Modes").

- a valve whose dome never rises above x_open is closed, however its Delta p swings;
- a saddle or an unstable steady state is never regulation or fully open; the fully open state
  starts at the open curve's pressure minimum (Sec. 4.1), where every state is stable for any b;
- the Q+ fold sits at the jump of c_v at x_open when Q_eq falls from there (rho near 1);
- labels do not jump across psi_cusp;
- compute_metrics takes the valve's parameters from the run's circuit.
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from scipy.optimize import brentq

from analog.analysis.design import psi_cusp
from analog.analysis.equilibria import equilibria, jacobian
from analog.model import modes
from analog.model.params import ParameterError, ValveSystem, preset
from analog.model.spring import spring_extrema
from analog.results.metrics import OSCILLATION_THRESHOLD_KPA, compute_metrics, crossings

RING_TOML = """
name = "ring"
title = "Three valves in a ring: a -> b -> c -> a, 8 SLPM into a, c vents through an orifice"
duration_s = 12.0
effects = []

[[elements]]
kind = "flow_source"
name = "qin"
node = "a"
q_slpm = 8.0

[[elements]]
kind = "chamber"
name = "ca"
node = "a"
c = 0.06

[[elements]]
kind = "chamber"
name = "cb"
node = "b"
c = 0.06

[[elements]]
kind = "chamber"
name = "cc"
node = "c"
c = 0.06

[[elements]]
kind = "valve"
name = "v1"
inlet = "a"
outlet = "b"
model = "initial"

[[elements]]
kind = "valve"
name = "v2"
inlet = "b"
outlet = "c"
model = "initial"

[[elements]]
kind = "valve"
name = "v3"
inlet = "c"
outlet = "a"
model = "initial"

[[elements]]
kind = "orifice"
name = "vent"
a = "c"
b = "atm"
r = 0.05
"""


@pytest.fixture(scope="module")
def ring(tmp_path_factory):
    from analog.scenes.scene import load_scene

    path = tmp_path_factory.mktemp("ring") / "ring.toml"
    path.write_text(RING_TOML)
    return load_scene(path)


def _kernel_mode(run, valve_name: str, t_from: float, t_to: float) -> str:
    """The compiled batch's window_metrics on the same trace (the mode of a batch row)."""
    from analog.backends.compiled import kernel
    from analog.backends.compiled.batch import MODES

    el = run.circuit.element(valve_name)
    y = np.column_stack([run.pressure(el.inlet), run.pressure(el.outlet), run.traces[f"x({valve_name})"]])
    out = np.full(11, np.nan)
    kernel.window_metrics(
        run.t_s,
        y,
        0,
        1,
        2,
        el.valve.x_open_mm,
        modes.mode_bounds(el.valve).open_start_mm,
        t_from,
        t_to,
        OSCILLATION_THRESHOLD_KPA,
        out,
    )
    return MODES[int(out[kernel.B_MODE])]


@pytest.mark.parametrize("backend", ["scipy", "spice", "compiled"])
def test_a_valve_that_never_opens_is_closed_in_every_back_end(ring, backend):
    from analog.backends.simulate import simulate

    run = simulate(ring.circuit, ring.duration_s, backend).raise_for_status()
    t_from, t_to = 0.5 * ring.duration_s, ring.duration_s
    view = run.valve("v3")
    w = (view.t_s >= t_from) & (view.t_s <= t_to)
    x_open = view.params.x_open_mm
    # what the valve does: its dome stays well below x_open, no flow passes, yet its dp swings
    assert view.x_mm[w].max() < x_open - 5.0
    assert np.abs(view.q_out_slpm[w]).max() < 1e-6
    assert view.dp_kpa[w].max() - view.dp_kpa[w].min() > 10 * OSCILLATION_THRESHOLD_KPA
    m = compute_metrics(view, t_from_s=t_from, t_to_s=t_to)
    assert m.mode == "closed" and math.isnan(m.period_s) and "no flow passes" in m.note
    assert _kernel_mode(run, "v3", t_from, t_to) == "closed"
    # the valves that do open still oscillate
    assert compute_metrics(run.valve("v1"), t_from_s=t_from, t_to_s=t_to).mode == "oscillation"


def test_the_circuit_analysis_calls_the_never_opening_valve_closed(ring):
    from analog.analysis.circuit_settling import analyse_circuit

    res = analyse_circuit(ring.circuit, ring.duration_s)
    modes_by_valve = dict(zip(res.valve_names, res.transient.modes))
    assert modes_by_valve["v3"] == "closed" and modes_by_valve["v1"] == "oscillation"


def test_the_saddle_at_rho_1_is_a_saddle_and_the_fold_sits_at_the_jump():
    v = preset("initial", rho=1.0)
    eqs = equilibria(ValveSystem(v, 20.0))
    saddle = [e for e in eqs if e.det < 0]
    assert saddle and all(e.branch == "saddle" for e in saddle)
    # Q_eq falls right above x_open: its maximum is the jump, the Q- fold is the slope's one root
    assert modes.equilibrium_flow_slope(v, v.x_open_mm + 1e-6) < 0
    x_snap = spring_extrema(v).x_min_mm
    x_minus = brentq(lambda x: modes.equilibrium_flow_slope(v, x), v.x_open_mm + 1e-6, x_snap)
    fo = modes.folds(v)
    assert fo.plus_at_jump and fo.x_plus_mm == v.x_open_mm
    assert fo.x_minus_mm == pytest.approx(x_minus, abs=1e-9)
    b = modes.mode_bounds(v)
    assert (b.saddle_start_mm, b.saddle_end_mm, b.open_start_mm) == (v.x_open_mm, fo.x_minus_mm, x_snap)
    # a transient resting on that stretch is not called a steady mode
    assert modes.branch_at(v, saddle[0].x_mm) == "saddle"


def test_labels_do_not_jump_across_psi_cusp():
    base = preset("initial")
    cusp = psi_cusp(base)
    below, above = base.with_overrides(psi_per_mm=0.999 * cusp), base.with_overrides(psi_per_mm=1.001 * cusp)
    assert not modes.folds(below).coexistence and modes.folds(above).coexistence
    x_snap = spring_extrema(base).x_min_mm
    assert modes.mode_bounds(below).open_start_mm == modes.mode_bounds(above).open_start_mm == x_snap
    # the same inflows give the same modes on both sides (b high enough for stable regulation)
    for q in np.linspace(2.0, 30.0, 15):
        lab = [
            [e.branch for e in equilibria(ValveSystem(v.with_overrides(damping=1e4), float(q)))] for v in (below, above)
        ]
        assert lab[0] == lab[1], (q, lab)


def test_between_the_q_minus_fold_and_the_pressure_minimum_low_damping_is_unstable_not_open():
    v = preset("modified")
    fo, x_snap = modes.folds(v), spring_extrema(v).x_min_mm
    q = 0.5 * (fo.q_minus_slpm + modes.equilibrium_flow(v, x_snap))  # its third state lies in (x-, x_snap)
    labels = {}
    for b in (0.5, 1.0, 2.0, 5.0, 20.0):
        e = equilibria(ValveSystem(v.with_overrides(damping=b), q))[-1]
        assert fo.x_minus_mm < e.x_mm < x_snap
        labels[b] = (e.branch, e.stable)
    assert ("unstable", False) in labels.values() and ("regulation", True) in labels.values(), labels
    assert all(lab != "open" for lab, _ in labels.values())


# -- property: the mode of each single-valve equilibrium against its eigenvalues ------------


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    model=st.sampled_from(["initial", "modified"]),
    q_in=st.floats(0.5, 45.0),
    log_b=st.floats(0.0, 5.0),
    rho=st.floats(0.0, 1.0),
    psi=st.floats(0.1, 10.0),
)
def test_every_equilibrium_mode_agrees_with_its_eigenvalues(model, q_in, log_b, rho, psi):
    v = preset(model, damping=10.0**log_b, rho=rho, psi_per_mm=psi)
    system = ValveSystem(v, q_in)
    x_snap = spring_extrema(v).x_min_mm
    for e in equilibria(system):
        j = jacobian(system, e.dp_kpa, e.x_mm)
        det, tr = float(np.linalg.det(j)), float(np.trace(j))
        scale = max(abs(j).max() ** 2, 1e-300)
        if abs(det) < 1e-9 * scale or abs(tr) < 1e-9 * abs(j).max():
            continue  # on a fold or a Hopf point: no sign to compare
        if e.x_mm <= v.x_open_mm:
            assert e.branch == "closed"
        elif det < 0:
            assert e.branch == "saddle", e
        elif tr > 0:
            assert e.branch == "unstable", e
        else:  # stable: fully open from the pressure minimum of the open spring curve (Sec. 4.1)
            assert e.branch == ("open" if e.x_mm >= x_snap else "regulation"), (e, x_snap)
        if e.branch in ("regulation", "open"):
            assert e.stable
        if e.branch == "open":  # past the pressure minimum: stable for any damping
            for b in (1e-2, 1e6):
                jb = jacobian(ValveSystem(v.with_overrides(damping=b), q_in), e.dp_kpa, e.x_mm)
                assert all(ev.real < 0 for ev in np.linalg.eigvals(jb)), (b, e)


# -- property: random circuits of one to three valves, transients and steady states ---------


def _random_valve_circuit(draw_seed: int, n_valves: int, ring: bool):
    import random
    from analog.circuit.circuit import Circuit
    from analog.circuit.elements import Chamber, FlowSource, Orifice, Valve
    from analog.circuit.profiles import Profile

    rng = random.Random(draw_seed)
    nodes = [f"n{i}" for i in range(n_valves + 1)]
    els = [FlowSource("src", nodes[0], Profile.constant(rng.uniform(2.0, 30.0)))]
    els += [Chamber(f"c{i}", n, rng.uniform(0.03, 0.3)) for i, n in enumerate(nodes)]
    for i in range(n_valves):
        model = rng.choice(["initial", "modified"])
        b = rng.choice([20.0, 200.0, 2000.0])
        outlet = nodes[0] if (ring and i == n_valves - 1 and n_valves > 1) else nodes[i + 1]
        els.append(Valve(f"v{i}", nodes[i], outlet, preset(model, damping=b, rho=rng.choice([0.0, 0.5]))))
    vent_at = nodes[n_valves - 1] if (ring and n_valves > 1) else nodes[n_valves]
    els.append(Orifice("vent", vent_at, "atm", rng.uniform(0.01, 0.2)))
    if ring and n_valves > 1:  # the last node feeds the ring back; give the spare node a vent too
        els.append(Orifice("vent2", nodes[n_valves], "atm", rng.uniform(0.01, 0.2)))
    return Circuit(tuple(els), title=f"random valves {draw_seed}")


def _check_mode_against_motion(view, m, t_from, t_to):
    w = (view.t_s >= t_from) & (view.t_s <= t_to)
    x, dp = view.x_mm[w], view.dp_kpa[w]
    x_open = view.params.x_open_mm
    ever_open = bool(np.any(x > x_open))
    opens = len(crossings(view.t_s[w], x, x_open, +1))
    closes = len(crossings(view.t_s[w], x, x_open, -1))
    assert (m.mode == "closed") == (not ever_open), (m, ever_open)
    if m.mode == "oscillation":
        assert dp.max() - dp.min() > OSCILLATION_THRESHOLD_KPA
        assert opens >= 2 or (opens == closes == 0 and bool(np.all(x > x_open)))
    if m.mode in ("regulation", "open"):
        assert bool(np.all(x > x_open)) and opens == closes == 0
        x_snap = modes.mode_bounds(view.params).open_start_mm
        assert (m.mode == "open") == (m.x_final_mm >= x_snap)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), n_valves=st.integers(1, 3), ring=st.booleans())
def test_random_circuits_modes_agree_with_motion_kernel_and_stability(seed, n_valves, ring):
    from analog.analysis.circuit_equilibria import steady_states
    from analog.backends.ode.assemble import assemble
    from analog.backends.simulate import simulate

    circuit = _random_valve_circuit(seed, n_valves, ring)
    duration = 8.0
    run = simulate(circuit, duration, "scipy")
    if not run.ok:
        return
    t_from, t_to = 0.5 * duration, duration
    for v in circuit.valves:
        view = run.valve(v.name)
        m = compute_metrics(view, t_from_s=t_from, t_to_s=t_to)
        _check_mode_against_motion(view, m, t_from, t_to)
        km = _kernel_mode(run, v.name, t_from, t_to)
        if km in ("regulation", "open", "closed"):  # steady rows are renamed by steady_mode, as the sweeps do
            from analog.results.metrics import steady_mode

            km = steady_mode(v.valve, m.x_final_mm)
        assert km == m.mode, (v.name, km, m)
    if n_valves > 2:
        return  # the steady-state search of 2^3 combinations is too slow for a property test
    ode = assemble(circuit)
    states, _ = steady_states(ode, duration)
    for s in states:
        growing, _ = modes.growing_and_decaying(s.eigenvalues)
        for name, valve_mode, k in zip(ode.valve_names, s.modes, ode.switch_index):
            valve = circuit.element(name).valve
            assert (valve_mode == "closed") == (s.y[k] <= valve.x_open_mm), s
            if growing:  # a state that a transient leaves is no mode of its open valves
                assert valve_mode in ("closed", "saddle", "unstable"), s
            else:
                assert valve_mode in ("closed", "regulation", "open"), s


# -- compute_metrics: the valve's parameters from the run -----------------------------------


def test_compute_metrics_takes_the_valve_from_the_run_and_refuses_other_parameters():
    from analog.backends.simulate import simulate_valve
    from analog.model.params import InitialState

    system = ValveSystem(preset("initial", damping=20.0), 4.0)
    run = simulate_valve(system, InitialState.closed(system.valve), 6.0, "scipy").raise_for_status()
    own = compute_metrics(run.valve("valve")).as_dict()
    assert own == compute_metrics(run.valve("valve"), system.valve).as_dict() == compute_metrics(run).as_dict()
    assert own["mode"] == "oscillation"
    with pytest.raises(ParameterError, match="x_open_mm"):
        compute_metrics(run.valve("valve"), system.valve.with_overrides(x_open_mm=3.0))
