"""One run path: every circuit gets the single valve's care (analytic Jacobian, retry ladder,
isolation with a time limit, presets), and flags that do not apply are refused."""

import json

import numpy as np
import pytest

from analog.backends.ode.assemble import assemble
from analog.backends.simulate import simulate
from analog.circuit import Chamber, Circuit, FlowSource, Orifice, Profile, Valve
from analog.cli.main import main
from analog.model import physics as ph
from analog.model.params import preset
from analog.scenes.scene import load_scene


def _rho_valve_into_vented_chamber() -> Circuit:
    """A hand-written case that a user reported: a rho = 0.5 valve venting into a chamber with an
    orifice to atmosphere; ngspice's first attempt stops with "timestep too small". Whether a
    given case trips ngspice's step control depends on last-digit rounding: the reported r = 0.01
    runs at the first attempt with the netlists of the constants named once (spice_speed), so
    the orifice is r = 0.005, which trips both those and the earlier netlists."""
    v = preset("modified", rho=0.5)
    return Circuit(
        (
            FlowSource("qin", "c1", Profile.constant(15.0)),
            Chamber("c1", "c1", 0.06),
            Valve("valve", "c1", "c2", v),
            Chamber("c2", "c2", 0.06),
            Orifice("o", "c2", "atm", 0.005),
        )
    )


@pytest.mark.spice
def test_a_circuit_gets_the_retry_ladder():
    r = simulate(_rho_valve_into_vented_chamber(), 3.0, "spice")
    assert r.ok, r.message
    assert r.stats["retries"] and "imestep too small" in r.stats["retries"][0]  # the first attempt failed...
    assert r.stats["settings_used"] != "requested settings"  # ...a later rung ran it
    s = simulate(_rho_valve_into_vented_chamber(), 3.0, "scipy").raise_for_status()
    assert abs(r.traces["p(c1)"][-1] - s.traces["p(c1)"][-1]) < 0.05 * abs(s.traces["p(c1)"][-1])


@pytest.mark.parametrize("scene", ["sequencer", "pinch-tube", "rho-valve"])
def test_every_circuit_gets_an_analytic_jacobian_equal_to_finite_differences(scene):
    ode = assemble(load_scene(scene).circuit)
    rng = np.random.default_rng(1)
    for branches in ([ph.CLOSED] * len(ode.valve_names), [ph.OPEN] * len(ode.valve_names)):
        rhs, jac = ode.functions(branches)
        y = ode.y0 + rng.uniform(1.0, 5.0, ode.y0.shape)
        j = np.array(jac(3.0, y))
        fd = np.empty_like(j)
        for k in range(len(y)):
            h = 1e-6 * max(1.0, abs(y[k]))
            e = np.zeros_like(y)
            e[k] = h
            fd[:, k] = (np.array(rhs(3.0, y + e)) - np.array(rhs(3.0, y - e))) / (2 * h)
        assert np.allclose(j, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_a_scene_run_uses_the_jacobian():
    r = simulate(load_scene("sequencer").circuit, 2.0, "scipy").raise_for_status()
    assert r.stats["njev"] > 0 and r.stats["nlu"] > 0


@pytest.mark.spice
def test_a_scene_honours_timeout(capsys):
    code = main(["simulate", "pinch-damping", "--backend", "scipy", "--timeout", "0.05", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["runs"][0]["status"] == "timeout"


@pytest.mark.spice
def test_a_scene_honours_preset(tmp_path):
    assert main(["simulate", "rho-valve", "--backend", "spice", "--preset", "fast", "--out", str(tmp_path / "r")]) in (
        0,
        1,
    )
    netlist = (tmp_path / "r" / "netlist.cir").read_text()
    assert "reltol=1e-05" in netlist and "method=trap" in netlist  # the fast preset, not the scene's


@pytest.mark.parametrize(
    "flags",
    [
        ["--qin", "5"],
        ["--damping=50"],
        ["--duration", "3"],
        ["--reltol", "1e-3"],
        ["--set", "rho=0.5"],
        ["--start", "equilibrium"],
    ],
)
def test_a_scene_refuses_flags_that_do_not_apply(flags, capsys):
    assert main(["simulate", "pinch-damping", *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not applicable to a scene" in err[0]


def test_preset_and_explicit_solver_flags_are_refused_together(capsys):
    assert main(["simulate", "--preset", "balanced", "--reltol", "1e-3", "--duration", "1"]) == 2
    assert "--reltol: not applicable with --preset" in capsys.readouterr().err


def test_a_scene_sweep_takes_the_preset_and_refuses_model_flags(tmp_path, capsys):
    from analog.cli.sweep import case_from_args
    from analog.cli.main import build_parser

    argv = ["sweep", "--scene", "rho-valve", "--grid", "valve__damping=20,30", "--preset", "fast", "--backend", "spice"]
    args = build_parser().parse_args(argv)
    args.given = {"scene", "grid", "preset", "backend"}
    case = case_from_args(args)
    assert case.settings["spice"].reltol == 1e-5 and case.settings["spice"].method == "trap"
    assert main(["sweep", "--scene", "rho-valve", "--grid", "valve__damping=20,30", "--qin", "5"]) == 2
    assert "--qin: not applicable with --scene" in capsys.readouterr().err
