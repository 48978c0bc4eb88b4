"""Two-parameter bifurcation curves: the Hopf curve of the initial model and
the fold of limit cycles of the modified model in damping x Q_in, each checked against
transients in two back ends on either side of the curve."""

from __future__ import annotations

import json

import pytest

from analog.analysis.bifurcation import with_parameter
from analog.analysis.stability import regulation_damping
from analog.analysis.two_parameter import two_parameter_map
from analog.backends.simulate import simulate_valve
from analog.cli.main import main
from analog.model.params import InitialState, ParameterError, ValveSystem, preset
from analog.results.metrics import compute_metrics


@pytest.fixture(scope="module")
def initial_map():
    system = ValveSystem(preset("initial", damping=20.0), 15.0)
    return system, two_parameter_map(system, "damping", [300.0, 1000.0, 3000.0, 10000.0], "qin", [10.0, 15.0])


@pytest.fixture(scope="module")
def modified_map():
    system = ValveSystem(preset("modified", damping=20.0), 15.0)
    return system, two_parameter_map(system, "damping", [50.0, 150.0, 400.0], "qin", [12.0, 15.0])


def test_the_hopf_curve_of_the_initial_model_is_eq35s_b_min(initial_map):
    system, res = initial_map
    assert [p.value2 for p in res.hopf] == [10.0, 15.0]
    for p in res.hopf:  # Eq. 35: tr J = 0 at b_min(Q_in); supercritical, as the paper finds
        b_min = regulation_damping(ValveSystem(system.valve, p.value2, system.c0)).b_min
        assert p.value == pytest.approx(b_min, rel=1e-7) and p.kind == "supercritical" and p.l1 < 0
    assert res.lpc == () and res.bautin == ()
    # the map: below the Hopf point the cycle (no stable equilibrium), above it regulation only
    assert res.cycle[1] == (True, True, False, False) and res.equilibrium[1] == ("", "", "regulation", "regulation")


def test_the_fold_of_cycles_of_the_modified_model_is_found_at_each_inflow(modified_map):
    _, res = modified_map
    by_q = {p.value2: p.value for p in res.lpc}
    assert set(by_q) == {12.0, 15.0}
    assert by_q[15.0] == pytest.approx(218.6, rel=2e-3)  # the one-parameter sweep's LPC (Fig. 14)
    assert by_q[12.0] > by_q[15.0]  # the oscillation survives more damping at lower inflow
    assert "dense bracketing" in res.method() and "0.0001" in res.method()


@pytest.mark.parametrize("backend", ["compiled", "scipy"])
def test_transients_on_either_side_of_the_curves(initial_map, modified_map, backend):
    # LPC: below it the closed start oscillates, above it the valve regulates
    system, res = modified_map
    b_fold = next(p.value for p in res.lpc if p.value2 == 15.0)
    for b, mode in ((0.9 * b_fold, "oscillation"), (1.1 * b_fold, "regulation")):
        s = with_parameter(system, "damping", b)
        r = simulate_valve(s, InitialState.closed(s.valve), 40.0, backend)
        assert compute_metrics(r, s.valve).mode == mode, (backend, b)
    # Hopf (supercritical): above b_H a start beside the equilibrium stays, below it oscillates
    system, res = initial_map
    b_h = next(p.value for p in res.hopf if p.value2 == 15.0)
    for b, mode in ((1.2 * b_h, "regulation"), (0.8 * b_h, "oscillation")):
        s = with_parameter(system, "damping", b)
        from analog.analysis.bifurcation import tracked_equilibrium

        e = tracked_equilibrium(s)
        r = simulate_valve(s, InitialState(e.dp_kpa * 1.001, e.x_mm), 40.0, backend)
        assert compute_metrics(r, s.valve).mode == mode, (backend, b)


def test_the_cli_traces_the_curves_and_refuses_a_second_parameter_equal_to_the_first(capsys, tmp_path):
    assert (
        main(
            [
                "analyze",
                "bifurcation",
                "--model",
                "initial",
                "--qin",
                "15",
                "--param",
                "damping",
                "--values",
                "300,3000",
                "--param2",
                "qin",
                "--values2",
                "15",
                "--method",
                "grid",
                "--json",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["param2"] == "q_in_slpm" and len(out["hopf"]) == 1 and "dense bracketing" in out["method"]
    assert (tmp_path / "bifurcation2.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["analyze", "bifurcation", "--param", "damping", "--param2", "b"]) == 2
    assert "must differ" in capsys.readouterr().err
    assert main(["analyze", "bifurcation", "--param2", "nonsense", "--from2", "1", "--to2", "2"]) == 2
    assert "param2: unknown parameter 'nonsense'" in capsys.readouterr().err
    assert main(["analyze", "bifurcation", "--values2", "1,2"]) == 2
    assert "need --param2" in capsys.readouterr().err
    with pytest.raises(ParameterError):
        two_parameter_map(ValveSystem(preset("initial"), 15.0), "damping", [100.0], "qin", [15.0])


@pytest.mark.compiled
def test_the_default_traces_the_fold_of_cycles_over_the_mode_map(capsys, tmp_path):
    # the curves by continuation (not at sampled values): the fold of cycles of the modified
    # model from Q_in = 15 down to 12, where dense bracketing put it at b = 252.7
    assert (
        main(
            [
                "analyze",
                "bifurcation",
                "--model",
                "modified",
                "--qin",
                "15",
                "--param",
                "damping",
                "--from",
                "100",
                "--to",
                "1000",
                "--param2",
                "qin",
                "--from2",
                "12",
                "--to2",
                "18",
                "--n",
                "8",
                "--n2",
                "4",
                "--json",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["method"].startswith("continuation")
    lpc = [p for b in out["branches"] if b["kind"] == "lpc" for p in b["points"]]
    graze = [p for b in out["branches"] if b["kind"] == "grazing" for p in b["points"]]
    assert lpc and graze
    qs = [p["q_in_slpm"] for p in lpc]
    assert min(qs) == pytest.approx(12.0) and max(qs) == pytest.approx(18.0)
    at_12 = min(lpc, key=lambda p: p["q_in_slpm"])
    assert at_12["damping"] == pytest.approx(252.7, rel=1e-3)
    at_15 = min(lpc, key=lambda p: abs(p["q_in_slpm"] - 15.0))
    assert at_15["damping"] == pytest.approx(218.6533, rel=1e-6)
    # the map beneath: the closed start oscillates below the fold at every inflow, not above it
    m = out["mode_map"]
    assert len(m["values"]) == 8 and len(m["values2"]) == 4
    for q, row in zip(m["values2"], m["stable_cycle"]):
        b_fold = min(lpc, key=lambda p: abs(p["q_in_slpm"] - q))["damping"]
        for b, cycle in zip(m["values"], row):
            if abs(b - b_fold) > 0.05 * b_fold:
                assert cycle == (b < b_fold), (q, b, b_fold)
    assert (tmp_path / "bifurcation2.png").read_bytes()[:4] == b"\x89PNG"


def test_the_traced_curves_need_a_range_and_method_needs_param2(capsys):
    assert main(["analyze", "bifurcation", "--param", "damping", "--param2", "qin", "--values2", "15"]) == 2
    assert "need a range" in capsys.readouterr().err
    assert main(["analyze", "bifurcation", "--method", "grid"]) == 2
    assert "it needs --param2" in capsys.readouterr().err


def test_an_interrupted_trace_keeps_its_curves_and_draws_no_map(monkeypatch):
    # Ctrl-C during the curves: what was traced is kept, the map (seconds of compiled runs) is
    # not started, and the figure draws the curves alone
    import analog.analysis.continuation.run as run_module
    import analog.analysis.mode_existence as mode_module
    from analog.analysis.continuation.plane import bifurcation_plane
    from analog.analysis.continuation.record import Branch, Continuation
    from analog.studies.two_parameter_plot import plane_figure

    def interrupted(*args, **kwargs):
        run = Continuation("single valve", "damping", (100.0, 1000.0), "q_in_slpm", (12.0, 18.0), status="interrupted")
        run.branches.append(
            Branch(
                "lpc",
                "damping",
                "q_in_slpm",
                points=[{"damping": 218.65, "q_in_slpm": 15.0}, {"damping": 216.2, "q_in_slpm": 15.1}],
                status="interrupted",
            )
        )
        return run

    def no_map(*args, **kwargs):
        raise AssertionError("the map must not run after an interrupt")

    monkeypatch.setattr(run_module, "continue_single_valve", interrupted)
    monkeypatch.setattr(mode_module, "mode_existence_map", no_map)
    plane = bifurcation_plane(
        ValveSystem(preset("modified"), 15.0),
        "damping",
        100.0,
        1000.0,
        "qin",
        12.0,
        18.0,
        [100.0, 1000.0],
        [12.0, 18.0],
    )
    assert plane.modes is None and plane.as_dict()["mode_map"] is None and "interrupted" in plane.method()
    assert len(plane.curves("lpc")) == 1
    fig = plane_figure(plane, "interrupted")
    assert fig.axes[0].get_yscale() == "log" and len(fig.axes[0].lines) == 1
