"""Netlist text: golden strings, the generated files in netlists/ kept current, and ngspice's
evaluation of the rendered physics equal to numpy's evaluation of the same expressions."""

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from analog.backends.spice import library as nl
from analog.backends.spice.netlist import system_netlist
from analog.backends.spice.render import fmt
from analog.scenes.examples import example_netlists
from analog.model import physics as ph
from analog.model.numeric import ValveFunctions
from analog.model.params import InitialState, ValveSystem, preset
from analog.backends.settings import SpiceSettings
from analog.backends.spice.render import UnsupportedExpression, render, valve_sources
from analog.backends.spice.runner import NgspiceSession

GOLDEN = Path(__file__).parent / "golden"


def test_single_valve_netlist_matches_golden_text():
    s = ValveSystem(preset("initial", damping=20), 4.0)
    text = system_netlist(s, InitialState.closed(s.valve), 30, SpiceSettings())
    assert text == (GOLDEN / "initial_q4_b20.cir").read_text()
    s = ValveSystem(preset("modified", damping=20, rho=0.5), 15.0)
    text = system_netlist(s, InitialState(1.0, -4.0), 10, SpiceSettings(reltol=1e-4, method="trap", tmax_s=None))
    assert text == (GOLDEN / "modified_rho05_q15_b20.cir").read_text()


def test_netlists_folder_is_current():
    # valve.lib and the example netlists are generated; regenerate with
    # `analog netlist --write-examples` when physics or netlist code changes.
    expected = {"valve.lib": nl.valve_library(), **example_netlists()}
    for name, text in expected.items():
        assert (nl.NETLIST_DIR / name).read_text() == text, f"netlists/{name} is stale"
        assert text.startswith(nl.GENERATED_HEADER) or name == "valve.lib" and nl.GENERATED_HEADER in text


def test_initial_model_needs_no_ternary_for_its_smooth_spring():
    # only the effects the model has: the initial spring does not jump, so no branch switch
    assert "?" not in valve_sources(False).dome_velocity
    assert "?" in valve_sources(True).dome_velocity
    assert "?" in valve_sources(False).flow


def test_printer_refuses_what_ngspice_cannot_evaluate_safely():
    import sympy as sp

    # x is a state (a node voltage to ngspice): its cube root has an infinite derivative at 0
    states = {ph.x: "v(dome)"}
    with pytest.raises(UnsupportedExpression):
        render(ph.x ** sp.Rational(1, 3), states)
    with pytest.raises(UnsupportedExpression):
        render(sp.sin(ph.x), states)
    # a constant's root is fine (no derivative in the node voltages)
    assert "pow(" in render(ph.x ** sp.Rational(1, 3), {})


@pytest.mark.spice
@pytest.mark.parametrize(
    "valve", [preset("initial"), preset("modified", rho=0.3, damping=50)], ids=["initial", "modified-rho"]
)
def test_ngspice_evaluates_the_rendered_physics_like_numpy(valve):
    # Fix dp and x with voltage sources and read each behavioural current through 1 ohm in an
    # operating point: ngspice's arithmetic on the rendered text against numpy's on the same
    # sympy expressions, on both sides of x_open and for backflow.
    points = [
        (-5.0, valve.x_open_mm + 2.0),
        (0.0, valve.x_open_mm + 0.5),
        (30.0, valve.x_open_mm + 1e-3),
        (30.0, valve.x_open_mm - 1e-3),
        (60.0, -valve.h0_mm + 1.0),
        (5.0, 9.0),
    ]
    params = nl.spice_params(valve)
    lines = [
        "* rendered physics check",
        ".param " + " ".join(f"{k}={fmt(v)}" for k, v in params.items()),
        *valve_sources(valve.piecewise).constants,
    ]  # the named constants, from the parameters
    for i, (dp, x) in enumerate(points):
        src = valve_sources(valve.piecewise, dome=f"V(x{i})", dp=f"V(p{i})")
        lines += [
            f"Vp{i} p{i} 0 DC {fmt(dp)}",
            f"Vx{i} x{i} 0 DC {fmt(x)}",
            f"Bq{i} 0 q{i} I = {src.flow}",
            f"Rq{i} q{i} 0 1",
            f"Bv{i} 0 v{i} I = {src.dome_velocity}",
            f"Rv{i} v{i} 0 1",
        ]
    lines += [".op", ".end"]
    names = [f"v(q{i})" for i in range(len(points))] + [f"v(v{i})" for i in range(len(points))]
    data, _ = NgspiceSession.get().run("\n".join(lines) + "\n", names)
    f = ValveFunctions(valve)
    dp, x = np.array(points).T
    np.testing.assert_allclose(
        [data[f"v(q{i})"][0] for i in range(len(points))], f.flow_slpm(dp, x), rtol=1e-9, atol=1e-12
    )
    np.testing.assert_allclose(
        [data[f"v(v{i})"][0] for i in range(len(points))], f.dome_velocity_mm_s(dp, x), rtol=1e-9, atol=1e-9
    )


@pytest.mark.spice
def test_example_netlist_runs_in_plain_ngspice_batch_mode():
    out = subprocess.run(
        ["ngspice", "-b", str(nl.NETLIST_DIR / "coexistence-equilibrium.cir")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    found = dict(re.findall(r"^(\w+)\s*=\s*(\S+)", out.stdout, re.M))
    # regulation: the Q_in = 15 equilibrium of the modified model (Eq. 19), held for the run
    from analog.analysis.equilibria import stable_open_equilibrium

    eq = stable_open_equilibrium(ValveSystem(preset("modified", damping=20.0), 15.0))
    assert float(found["dp_max_kpa"]) == pytest.approx(eq.dp_kpa, abs=1e-3)
    assert float(found["dp_min_kpa"]) == pytest.approx(eq.dp_kpa, abs=1e-3)
    assert float(found["x_final_mm"]) == pytest.approx(eq.x_mm, abs=1e-3)
