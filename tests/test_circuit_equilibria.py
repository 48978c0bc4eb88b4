"""Steady states of any circuit (analysis/circuit_equilibria, circuit_settling): on the single
valve they are the equilibria of Eq. 19; on two valves in series and on the sequencer they are
checked against long transients."""

from pathlib import Path

import numpy as np
import pytest

from analog.analysis.circuit_equilibria import steady_states
from analog.analysis.circuit_settling import analyse_circuit
from analog.analysis.equilibria import equilibria
from analog.backends.ode.assemble import assemble
from analog.circuit import Chamber, Circuit, FlowSource, Profile, Valve
from analog.circuit.single_valve import single_valve_circuit
from analog.cli.main import main
from analog.model.params import InitialState, ValveSystem, preset
from analog.scenes.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent
#: Newton polishes to the rounding of the rates; brentq of equilibria.py to 1e-13 mm.
SAME = 1e-8


@pytest.mark.parametrize("model, q_in", [("initial", 20.0), ("initial", 4.0), ("modified", 10.0)])
def test_single_valve_steady_states_are_the_equilibria_of_eq_19(model, q_in):
    """Regulation, saddle and fully open at 20 SLPM (between the folds), one each otherwise:
    same positions, pressures, eigenvalues, kind and mode as the single-valve analysis."""
    system = ValveSystem(preset(model), q_in)
    ode = assemble(single_valve_circuit(system, InitialState.closed(system.valve)))
    found, _ = steady_states(ode, 0.0)
    ref = equilibria(system)
    assert len(found) == len(ref)
    for s, e in zip(sorted(found, key=lambda s: s.y[1]), ref):
        assert s.y == pytest.approx((e.dp_kpa, e.x_mm), rel=SAME, abs=SAME)
        assert np.allclose(s.eigenvalues, e.eigenvalues, rtol=SAME, atol=SAME)
        assert (s.kind, s.modes, s.stable) == (e.kind, (e.branch,), e.stable)


def _series(model: str, q_in: float) -> Circuit:
    """Flow source -> chamber c1 -> valve v1 -> chamber c2 -> valve v2 -> atm, both at rest."""
    v = preset(model)
    return Circuit(
        (
            FlowSource("qin", "c1", Profile.constant(q_in)),
            Chamber("c1", "c1", 0.06),
            Valve("v1", "c1", "c2", v),
            Chamber("c2", "c2", 0.06),
            Valve("v2", "c2", "atm", v),
        )
    )


def _single_x(model: str, q_in: float, mode: str) -> float:
    return next(e.x_mm for e in equilibria(ValveSystem(preset(model), q_in)) if e.branch == mode)


def test_two_valves_in_series_settle_fully_open_where_the_analysis_says():
    """30 SLPM, above Q+_fold: one steady state, both domes fully open where the single valve's
    would be (the same flow through each, each dp = p_S(x)); the transient from rest ends there."""
    res = analyse_circuit(_series("initial", 30.0), 30.0)
    assert len(res.states) == 1
    s = res.states[0]
    assert s.stable and s.branches == ("open", "open") and s.modes == ("open", "open")
    x = dict(zip(res.state_names, s.y))
    assert x["x(v1)"] == pytest.approx(_single_x("initial", 30.0, "open"), abs=1e-9)
    assert x["x(v2)"] == pytest.approx(x["x(v1)"], abs=1e-9)
    tr = res.transient
    assert tr.verdict == "at" and tr.nearest == 0 and tr.modes == ("open", "open")
    assert tr.distance_kpa < 1e-6 and tr.distance_mm < 1e-6


def test_two_modified_valves_in_series_regulate_stably_yet_oscillate_from_rest():
    """10 SLPM, modified model: the one steady state (both regulating) is stable and a transient
    from beside it stays there; from rest the transient ends on a cycle instead (a stable state
    and a stable oscillation coexist), and the analysis says so rather than claiming it settles."""
    res = analyse_circuit(_series("modified", 10.0), 30.0, confirm=True)
    assert len(res.states) == 1
    s = res.states[0]
    assert s.stable and s.modes == ("regulation", "regulation")
    assert dict(zip(res.state_names, s.y))["x(v1)"] == pytest.approx(
        _single_x("modified", 10.0, "regulation"), abs=1e-9
    )
    (beside,) = res.beside
    assert beside.verdict == "at" and beside.modes == ("regulation", "regulation")
    assert beside.distance_kpa < 1e-6 and beside.distance_mm < 1e-6
    assert res.transient.verdict == "oscillation" and res.transient.modes == ("oscillation", "oscillation")


def test_two_initial_valves_in_series_at_4_slpm_have_no_stable_state_and_oscillate():
    res = analyse_circuit(_series("initial", 4.0), 30.0)
    assert res.states and not any(s.stable for s in res.states)
    assert all(m in ("saddle", "unstable") for s in res.states for m in s.modes)
    assert res.transient.verdict == "oscillation"


def test_the_sequencer_has_only_an_unstable_steady_state_and_oscillates():
    """Both valves open, 4 SLPM through each and 8 kPa over the 2 kPa/SLPM vent: a saddle; no
    stable steady state on any combination, and the scene's transient ends on a cycle."""
    scene = load_scene("sequencer")
    res = analyse_circuit(scene.circuit, scene.duration_s, scipy=scene.settings_of("scipy"))
    assert [s.branches for s in res.states] == [("open", "open")]
    s = dict(zip(res.state_names, res.states[0].y))
    assert s["p(act2)"] == pytest.approx(8.0, rel=1e-9)
    assert not res.states[0].stable
    # a state that a transient leaves is no mode of its valves: saddle, not regulation
    assert res.states[0].modes == ("saddle", "saddle")
    assert res.transient.verdict == "oscillation" and res.transient.modes == ("oscillation", "oscillation")


@pytest.mark.compiled
def test_the_cli_reports_a_netlist_circuit_in_json(capsys):
    import json

    assert (
        main(["analyze", "stability", str(ROOT / "netlists/scenes/pinch-tube.cir"), "--backend", "compiled", "--json"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    (s,) = out["steady_states"]
    assert s["stable"] and s["modes"] == {"valve": "regulation"}
    assert out["transient"]["verdict"] == "at" and "cannot prove" in out["note"]


@pytest.mark.parametrize(
    "argv, names",
    [
        (["analyze", "equilibria", "no-such-scene"], "no-such-scene"),
        (["analyze", "equilibria", "sequencer", "--qin", "5"], "--qin"),
        (["analyze", "stability", "sequencer", "--psi", "3"], "--psi"),
        (["analyze", "stability", "--backend", "compiled"], "--backend"),
        (["analyze", "equilibria", "--confirm"], "--confirm"),
        (["analyze", "equilibria", "sequencer", "--at", "-1"], "--at"),
        (["analyze", "equilibria", "missing.cir"], "missing.cir"),
    ],
)
def test_bad_circuit_input_exits_2_with_one_line(argv, names, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == 2 and out == "" and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0] and names in lines[0], err
