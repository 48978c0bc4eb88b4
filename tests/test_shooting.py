"""Periodic orbits of any circuit by shooting (analysis/shooting, periodic_orbit, cycle_timing;
``analog analyze cycle``): periods against long transients and the single valve's return map,
multipliers against that map's, timing against the transient's x_open events and a known signal,
failure as a result, bad input as one line."""

import json

import numpy as np
import pytest

from analog.analysis.cycle_timing import cycle_timing
from analog.analysis.cycles import principal_cycles
from analog.analysis.periodic_orbit import Guess, periodic_orbit
from analog.analysis.shooting import ShootingProblem
from analog.backends.compiled.backend import simulate_compiled
from analog.backends.settings import CompiledSettings
from analog.circuit import Chamber, Circuit, FlowSource, Profile, Tube
from analog.circuit.single_valve import single_valve_circuit
from analog.cli.main import main
from analog.model.params import InitialState, ParameterError, ValveSystem, preset
from analog.scenes.scene import load_scene
from analog.scenes.single_valve import start_state

#: the long transients that the shooting is checked against: tight, explicit
REFERENCE = CompiledSettings(rtol=1e-12, atol=1e-13, method="dopri5")


def _openings(run, valve: str, x_open: float) -> np.ndarray:
    """Times (s) where the valve's dome passes x_open upward: the kernel's events, on which it
    lands exactly (the event sample has x = x_open)."""
    x = run.traces[f"x({valve})"]
    idx = np.flatnonzero((x[:-1] <= x_open) & (x[1:] > x_open))
    return run.t_s[idx]


def _transient_period(circuit, valve: str, duration_s: float, per_cycle: int = 1) -> tuple[float, np.ndarray]:
    """The period of a long transient (s): the mean interval between every ``per_cycle``-th
    opening of ``valve`` over the second half of the run, and the openings there."""
    run = simulate_compiled(circuit, duration_s, REFERENCE, [f"x({v.name})" for v in circuit.valves])
    assert run.status == "ok", run.message
    x_open = next(v.valve.x_open_mm for v in circuit.valves if v.name == valve)
    t = _openings(run, valve, x_open)
    t = t[t > duration_s / 2]
    n = (len(t) - 1) // per_cycle
    return (t[n * per_cycle] - t[0]) / n, run


@pytest.fixture(scope="module")
def sequencer():
    scene = load_scene("sequencer")
    return scene, periodic_orbit(scene.circuit, transient_s=scene.duration_s)


@pytest.mark.compiled
def test_sequencer_period_is_the_long_transients(sequencer):
    """The period found by shooting is the mean period of 100 s of a tight transient (v2 opens
    once per period) to 1e-6, relative; the cycle attracts, with four nontrivial multipliers
    and the trivial one at 1 within the finite differences' error."""
    scene, orbit = sequencer
    assert orbit.status == "ok", orbit.message
    period, _ = _transient_period(scene.circuit, "v2", 200.0)
    assert orbit.period_s == pytest.approx(period, rel=1e-6)
    assert len(orbit.multipliers) == 4 and orbit.stable
    assert abs(orbit.trivial_multiplier - 1) < 1e-5 and orbit.multiplier_error < 1e-5
    assert orbit.residual < 1e-8
    assert orbit.kernel_runs <= 60  # guess, 3-4 Newton steps of n + 2 runs, 4 n for the multipliers


@pytest.mark.compiled
def test_sequencer_timing_is_the_transients(sequencer):
    """v1 opens twice per period and v2 once, right after v1's second opening: the lag and
    v1's open time are those of the long transient's x_open events (to 1e-6 s)."""
    scene, orbit = sequencer
    v1, v2 = orbit.timing.valves
    assert (v1.valve, v1.openings, v2.valve, v2.openings) == ("v1", 2, "v2", 1)
    assert v2.opens_at_s == (0.0,) and orbit.timing.reference == "v2"
    _, run = _transient_period(scene.circuit, "v2", 60.0)
    t1, t2 = _openings(run, "v1", 1.0), _openings(run, "v2", 1.0)
    last = t2[-1]
    lag = last - t1[t1 < last][-1]
    assert orbit.timing.lags_s["v1->v2"] == pytest.approx(lag, abs=1e-6)
    x1 = run.traces["x(v1)"]
    closes = run.t_s[np.flatnonzero((x1[:-1] > 1.0) & (x1[1:] <= 1.0)) + 1]
    open_for = sorted(closes[closes > t][0] - t for t in t1[-3:-1])  # v1's last two whole openings
    assert sorted(v1.open_for_s) == pytest.approx(open_for, abs=1e-6)
    assert sum(v1.opens_at_fraction) < 2 and all(0 <= f < 1 for f in v1.opens_at_fraction)


@pytest.mark.compiled
@pytest.mark.parametrize("model, q_in", [("initial", 4.0), ("modified", 15.0)])
def test_single_valve_period_is_the_long_transients(model, q_in):
    """The paper's single valve at b = 20 N s/mm: the shooting period is the long tight
    transient's to 1e-7; a 2-D system has one nontrivial multiplier."""
    system = ValveSystem(preset(model, damping=20.0), q_in)
    circuit = single_valve_circuit(system, InitialState.closed(system.valve))
    orbit = periodic_orbit(circuit)
    assert orbit.status == "ok", orbit.message
    period, _ = _transient_period(circuit, "valve", 60.0)
    assert orbit.period_s == pytest.approx(period, rel=1e-7)
    assert len(orbit.multipliers) == 1 and orbit.stable
    assert abs(orbit.trivial_multiplier - 1) < 1e-5


@pytest.mark.compiled
def test_multiplier_is_the_return_maps():
    """Initial model, Q_in 15 SLPM, b = 1000 N s/mm, where the cycle contracts slowly enough to
    have a multiplier well away from 0: shooting's multiplier and period are those of the
    phase-plane return map (analysis/cycles.py: scipy, rtol 1e-9, its own central difference),
    the multiplier to 1e-6 (the two differences' errors, each about 1e-7)."""
    system = ValveSystem(preset("initial", damping=1000.0), 15.0)
    orbit = periodic_orbit(single_valve_circuit(system, InitialState.closed(system.valve)))
    ref = principal_cycles(system)[-1]
    assert orbit.status == "ok", orbit.message
    (mu,) = orbit.multipliers
    assert 0.1 < ref.multiplier < 0.9
    assert mu.real == pytest.approx(ref.multiplier, abs=1e-6) and mu.imag == 0
    assert orbit.period_s == pytest.approx(ref.period_s, rel=1e-7)


@pytest.mark.compiled
def test_residual_and_jacobian_agree_with_differences_of_the_residual():
    """On the orbit the residual vanishes; the Jacobian's T column is f(y(T)), the derivative
    of G in T, and a y column the derivative of G in that state (central differences of G)."""
    system = ValveSystem(preset("initial", damping=20.0), 4.0)
    circuit = single_valve_circuit(system, InitialState.closed(system.valve))
    orbit = periodic_orbit(circuit)
    problem = ShootingProblem(circuit)
    y0, T, sec = orbit.y0, orbit.period_s, orbit.section
    g, jac = problem.residual_jacobian(y0, T, sec)
    assert np.max(np.abs(g)) < 1e-8
    d = 1e-6
    dT = (problem.residual(y0, T + d, sec) - problem.residual(y0, T - d, sec)) / (2 * d)
    assert jac[:, -1] == pytest.approx(dT, rel=1e-4, abs=1e-4 * np.max(np.abs(dT)))
    e = np.array([d * 100, 0.0])  # the pressure, kPa
    dp = (problem.residual(y0 + e, T, sec) - problem.residual(y0 - e, T, sec)) / (2 * e[0])
    assert jac[:, 0] == pytest.approx(dp, abs=1e-4)
    assert jac[-1].tolist() == [0.0, 1.0, 0.0]  # the phase row: the dome on the section


@pytest.mark.compiled
def test_a_circuit_that_settles_has_no_cycle():
    """The modified valve at 15 SLPM started beside its stable regulation equilibrium settles
    there: a clean status and message, no exception, no multipliers."""
    system = ValveSystem(preset("modified", damping=20.0), 15.0)
    orbit = periodic_orbit(single_valve_circuit(system, start_state(system, "equilibrium")))
    assert orbit.status == "no-cycle"
    assert "settles" in orbit.message and "valve open" in orbit.message
    assert orbit.multipliers == () and orbit.stable is None and orbit.timing is None
    assert json.loads(json.dumps(orbit.as_dict()).replace("NaN", "null"))["status"] == "no-cycle"


@pytest.mark.compiled
def test_newton_that_does_not_converge_is_a_result():
    """A guess far from the cycle with one Newton step allowed: status not-converged."""
    system = ValveSystem(preset("initial", damping=20.0), 4.0)
    circuit = single_valve_circuit(system, InitialState.closed(system.valve))
    orbit = periodic_orbit(circuit)
    bad = Guess(orbit.y0 * [0.7, 1.0], 0.6 * orbit.period_s, orbit.section)
    res = periodic_orbit(circuit, bad, max_iter=1)
    assert res.status == "not-converged" and res.message.startswith("Newton")


def test_cycle_timing_of_a_known_signal():
    """Period 2 s: valve a (x = cos(pi t), x_open 0.5) opens at 5/3 s and stays open 2/3 s;
    b (its copy 0.5 s later) opens 0.5 s after it; c stays shut; node n peaks at 0.5 s."""
    t = np.linspace(0.0, 2.0, 200_001)
    y = np.vstack([np.sin(np.pi * t), np.cos(np.pi * t), np.cos(np.pi * (t - 0.5)), -np.ones_like(t)])
    tm = cycle_timing(t, y, ["p(n)", "x(a)", "x(b)", "x(c)"], ["a", "b", "c"], [1, 2, 3], [0.5, 0.5, 0.5], "a")
    a, b, c = tm.valves
    assert tm.t_zero_s == pytest.approx(5 / 3, abs=1e-8)
    assert a.opens_at_s == (0.0,) and a.open_for_s[0] == pytest.approx(2 / 3, abs=1e-8)
    assert b.opens_at_s[0] == pytest.approx(0.5, abs=1e-8) and b.opens_at_fraction[0] == pytest.approx(0.25)
    assert b.open_for_s[0] == pytest.approx(2 / 3, abs=1e-8)
    assert (c.state, c.openings) == ("never opens", 0)
    assert tm.lags_s == pytest.approx({"a->b": 0.5, "b->a": 1.5}, abs=1e-8)
    assert tm.nodes[0].max_at_s == pytest.approx(0.5 - 5 / 3 + 2, abs=1e-4)


@pytest.mark.compiled
def test_cli_cycle_prints_the_orbit_as_json(sequencer, capsys, tmp_path):
    """``analog analyze cycle sequencer --json --out DIR``: the API's orbit, also in DIR/cycle.json."""
    _, orbit = sequencer
    assert main(["analyze", "cycle", "sequencer", "--json", "--out", str(tmp_path)]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["status"] == "ok" and got["period_s"] == pytest.approx(orbit.period_s, rel=1e-12)
    assert [v["openings_per_period"] for v in got["timing"]["valves"]] == [2, 1]
    assert json.loads((tmp_path / "cycle.json").read_text())["period_s"] == got["period_s"]


@pytest.mark.compiled
def test_a_circuit_without_a_valve_is_refused(tmp_path, capsys):
    """No valve: ParameterError from the API, one line and exit 2 from the CLI; likewise an
    unknown circuit and an unknown --valve."""
    c = Circuit((FlowSource("qin", "c", Profile.constant(1.0)), Chamber("c", "c", 0.06), Tube("t", "c", "atm", 2.0)))
    with pytest.raises(ParameterError, match="no valve"):
        periodic_orbit(c)
    scene = tmp_path / "novalve.toml"
    scene.write_text(
        'name = "novalve"\nduration_s = 1.0\n[[elements]]\nkind = "flow_source"\nname = "qin"\n'
        'node = "c"\nq_slpm = 1.0\n[[elements]]\nkind = "chamber"\nname = "c"\nnode = "c"\nc = 0.06\n'
        '[[elements]]\nkind = "tube"\nname = "t"\na = "c"\nb = "atm"\nr = 2.0\n'
    )
    for argv, words in (
        (["analyze", "cycle", str(scene)], "no valve"),
        (["analyze", "cycle", "no-such-scene"], "no-such-scene"),
        (["analyze", "cycle", "sequencer", "--valve", "v9"], "v9"),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and words in err and "Traceback" not in err


@pytest.mark.compiled
def test_constants_of_a_nearby_circuit_move_the_orbit():
    """``constants_of`` gives the k of the same structure at Q_in 4.2 SLPM: Newton from the
    4 SLPM orbit with that k converges to the orbit periodic_orbit finds at 4.2 SLPM."""
    from analog.analysis.shooting import newton

    system, system2 = (ValveSystem(preset("initial", damping=20.0), q) for q in (4.0, 4.2))
    c1, c2 = (single_valve_circuit(s, InitialState.closed(s.valve)) for s in (system, system2))
    orbit, orbit2 = periodic_orbit(c1), periodic_orbit(c2)
    problem = ShootingProblem(c1)
    res = newton(problem, orbit.y0, orbit.period_s, orbit.section, k=problem.constants_of(c2))
    assert res.converged and orbit2.period_s != pytest.approx(orbit.period_s, rel=1e-3)
    assert res.period_s == pytest.approx(orbit2.period_s, rel=1e-8)
    with pytest.raises(ParameterError, match="structure"):
        problem.constants_of(load_scene("sequencer").circuit)
