"""Scenes: the TOML format's checks, the built-in paper scenes landing in the paper's modes in
both back ends, and the command line."""

import json
import tomllib

import pytest

from analog.circuit.elements import FlowSource, Valve
from analog.circuit.profiles import Profile
from analog.scenes.run import check_rows, run_scene
from analog.scenes.scene import builtin_scene_files, load_scene, parse_scene
from analog.cli.main import main
from analog.model.params import ParameterError

PAPER_SCENES = {
    "pinch-damping",
    "pinch-tube",
    "sweep-from-regulation",
    "sweep-from-oscillation",
    "original-valve",
    "rho-valve",
    "sequencer",
}
#: scenes whose full run in both back ends is cheap enough for the default test run (~2-8 s each)
QUICK = (
    "pinch-damping",
    "pinch-tube",
    "sweep-from-regulation",
    "sweep-from-oscillation",
    "sequencer",
    "actuator-oscillator",
)
#: the 160 s Fig. 17 scenes (~10-20 s per back end): full runs are slow; a short form runs by default
LONG = ("original-valve", "rho-valve")


def _data(name):
    return tomllib.loads(builtin_scene_files()[name].read_text())


def test_the_paper_scenes_are_built_in_with_a_description_and_checks():
    assert PAPER_SCENES <= set(builtin_scene_files())
    for name in PAPER_SCENES:
        scene = load_scene(name)
        assert scene.description.strip() and scene.paper and scene.checks, name


def test_scenes_command_lists_each_scene_on_one_line(capsys):
    assert main(["scenes"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert sorted(ln.split(":")[0] for ln in lines) == sorted(builtin_scene_files())


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(colour="red"), "unknown key"),
        (lambda d: d.update(effects=[]), "needs the effect 'damping_schedule'"),
        (lambda d: d.update(effects=["damping_schedule", "push"]), "declared but no event uses them"),
        (lambda d: d["checks"][0].update(mode="chaos"), "mode: expected one of"),
        (lambda d: d["elements"][0].update(name="q\n.control"), "not a valid name"),
        (lambda d: d["elements"][0].update(node="a b"), "not a valid name"),
        (lambda d: d["elements"][0].update(q_slpm="4"), "expected a number"),
        (lambda d: d.update(name="x\n.control"), "not a scene name"),
        (lambda d: d["outputs"].update(save=["p(chamber)"]), r"needs x\(valve\) in outputs.save"),
        (lambda d: d["events"][0].update(t_off_s=19.0), "t_off > t_on"),
        (lambda d: d["elements"][2].update(set={"damping": -1.0}), "damping: must be > 0"),
    ],
)
def test_scene_format_errors_name_the_field(edit, message):
    data = _data("pinch-damping")
    edit(data)
    with pytest.raises(ParameterError, match=message):
        parse_scene(data)


def test_damping_event_becomes_one_schedule_on_the_valve():
    valve = load_scene("pinch-damping").circuit.element("valve")
    assert valve.damping(10.0) == 20.0 and valve.damping(25.0) == 1e4 and valve.damping(45.0) == 20.0
    assert valve.push_gain is None


def _assert_modes(scene, results):
    rows = check_rows(scene, results)
    bad = [(r["backend"], r["t_from_s"], r["expected"], r["mode"]) for r in rows if not r["ok"]]
    assert not bad, f"{scene.name}: {bad}"
    assert {r["backend"] for r in rows} == set(results)


@pytest.mark.spice
@pytest.mark.parametrize("name", QUICK)
def test_quick_scene_lands_in_the_papers_modes_in_both_back_ends(name):
    scene = load_scene(name)
    _assert_modes(scene, run_scene(scene))


@pytest.mark.slow
@pytest.mark.parametrize("name", LONG)
def test_fig17_scene_lands_in_the_papers_modes_in_both_back_ends(name):
    scene = load_scene(name)
    _assert_modes(scene, run_scene(scene))


@pytest.mark.spice
@pytest.mark.parametrize("name, late_mode", [("original-valve", "regulation"), ("rho-valve", "oscillation")])
def test_fig17_short_form_rho_decides_whether_regulation_survives_the_ramp_down(name, late_mode):
    """Short form of Fig. 17: start beside the regulation equilibrium at 20 SLPM (where the
    push leaves the valve) and ramp down to 10 SLPM in 15 s; rho = 1 has no regulation below
    Q_reg- = 17.4 SLPM (Eq. 38), rho = 0 keeps it."""
    data = _data(name)
    data["duration_s"] = 16.0
    data["effects"], data["events"] = [], []
    data["elements"][0]["q_slpm"] = [[0.0, 20.0], [1.0, 20.0], [16.0, 10.0]]
    data["initial"] = {"equilibrium": {"valve": "valve", "q_in_slpm": 20.0}}
    data["checks"] = [
        {"valve": "valve", "t_from_s": 0.0, "t_to_s": 1.0, "mode": "regulation"},
        {"valve": "valve", "t_from_s": 11.0, "t_to_s": 16.0, "mode": late_mode},
    ]
    scene = parse_scene(data)
    _assert_modes(scene, run_scene(scene))


def test_simulate_scene_writes_the_run_files(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "pinch-damping", "--backend", "scipy", "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == {"timeseries.csv", "summary.json", "plot.png"}
    summary = json.loads((out / "summary.json").read_text())
    assert [c["mode"] for c in summary["checks"]] == ["oscillation", "regulation"]
    assert (out / "plot.png").read_bytes()[:4] == b"\x89PNG"
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert header == "backend,t_s,p(chamber) [kPa],x(valve) [mm],q(valve) [SLPM]"
    assert "pinch-damping" in capsys.readouterr().out


def test_simulate_scene_file_path_and_unknown_scene(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    path.write_text(
        builtin_scene_files()["sweep-from-regulation"]
        .read_text()
        .replace("duration_s = 60.0", "duration_s = 6.0")
        .split("[[checks]]")[0]
        + '[[checks]]\nvalve = "valve"\nt_from_s = 1.0\nt_to_s = 5.0\nmode = "regulation"\n'
    )
    assert main(["simulate", str(path), "--backend", "scipy", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["checks"][0]["mode"] == "regulation"
    assert main(["simulate", "no-such-scene"]) == 2


def test_single_valve_simulate_still_works_without_a_scene(capsys):
    assert main(["simulate", "--backend", "scipy", "--duration", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"][0]["backend"] == "scipy"


def test_scene_elements_are_the_circuit():
    scene = load_scene("sweep-from-oscillation")
    src = scene.circuit.element("qin")
    assert isinstance(src, FlowSource) and src.q_slpm == Profile(((0.0, 4.0), (5.0, 4.0), (30.0, 25.0), (55.0, 0.0)))
    assert isinstance(scene.circuit.element("valve"), Valve) and scene.circuit.element("valve").outlet == "atm"


def test_scene_netlists_are_current():
    """netlists/scenes/*.cir are generated; regenerate with `analog scenes --write-lib`."""
    from analog.scenes.examples import SCENE_DIR, scene_netlists

    expected = scene_netlists()
    assert sorted(p.name for p in SCENE_DIR.glob("*.cir")) == sorted(expected)
    for name, text in expected.items():
        assert (SCENE_DIR / name).read_text() == text, name


@pytest.mark.spice
def test_a_scene_netlist_runs_in_plain_ngspice_like_the_scene(tmp_path):
    """``ngspice -b netlists/scenes/pinch-damping.cir``: its .meas lines give the check windows'
    peaks as the spice back end does (same netlist lines, so to within the printed digits)."""
    import re
    import shutil
    import subprocess

    from analog.scenes.examples import SCENE_DIR
    from analog.scenes.reader import read_netlist

    ngspice = shutil.which("ngspice")
    assert ngspice, "ngspice must be installed for this test"
    path = SCENE_DIR / "pinch-damping.cir"
    out = subprocess.run([ngspice, "-b", str(path)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    meas = {k: float(v) for k, v in re.findall(r"^(\w+)\s+=\s+([-+0-9.e]+)", out.stdout, re.M)}
    scene = load_scene("pinch-damping")
    rows = {r["t_from_s"]: r for r in check_rows(scene, run_scene(scene, ("spice",)))}
    assert meas["valve_w1_dp_max"] == pytest.approx(rows[5.0]["dp_max_kpa"], rel=1e-5)
    assert meas["valve_w2_dp_min"] == pytest.approx(rows[40.0]["dp_min_kpa"], rel=1e-5)
    circuit, duration, _ = read_netlist(path.read_text(), path.name)  # and it reads back
    assert duration == scene.duration_s and circuit.element("valve").damping == scene.circuit.element("valve").damping


def test_a_failed_check_exits_1_and_is_marked(tmp_path, capsys):
    # the oscillator of the paper checked against a wrong expectation: regulation
    scene = tmp_path / "wrong.toml"
    scene.write_text("""name = "wrong-expectation"
duration_s = 10.0
[[elements]]
kind = "flow_source"
name = "qin"
node = "chamber"
q_slpm = 4.0
[[elements]]
kind = "chamber"
name = "c0"
node = "chamber"
c = 0.06
[[elements]]
kind = "valve"
name = "valve"
inlet = "chamber"
outlet = "atm"
[[checks]]
valve = "valve"
t_from_s = 5.0
t_to_s = 10.0
mode = "regulation"
""")
    assert main(["simulate", str(scene), "--backend", "scipy"]) == 1
    captured = capsys.readouterr()
    assert "FAILED" in captured.out
    assert "check failed for valve over 5-10 s: expected regulation, got oscillation" in captured.err


def test_report_windows_toml_printing_and_pointed_messages(tmp_path, capsys):
    from analog.model.params import ParameterError
    from analog.scenes.scene import parse_scene

    base = {
        "name": "report-only",
        "duration_s": 10.0,
        "elements": [
            {"kind": "flow_source", "name": "qin", "node": "chamber", "q_slpm": 4.0},
            {"kind": "chamber", "name": "c0", "node": "chamber", "c": 0.06},
            {"kind": "valve", "name": "valve", "inlet": "chamber", "outlet": "atm"},
        ],
    }
    scene = parse_scene({**base, "checks": [{"valve": "valve", "t_from_s": 5.0, "t_to_s": 10.0, "mode": "report"}]})
    assert scene.checks[0].mode == "-"  # reported, nothing expected
    with pytest.raises(ParameterError, match="got 5, 20 and duration 10 s"):
        parse_scene({**base, "checks": [{"valve": "valve", "t_from_s": 5.0, "t_to_s": 20.0, "mode": "report"}]})
    with pytest.raises(ParameterError, match=r"a step needs an edge, e.g. \[5, before\], \[5.001, after\]"):
        parse_scene(
            {**base, "elements": [{**base["elements"][0], "q_slpm": [[0, 1], [5, 1], [5, 4]]}, *base["elements"][1:]]}
        )
    assert main(["scenes", "pinch-damping", "--toml"]) == 0
    assert 'name = "pinch-damping"' in capsys.readouterr().out
    assert main(["simulate", "/etc/hostname"]) == 2
    assert "/etc/hostname is not a scene" in capsys.readouterr().err


def test_a_scene_without_checks_reports_only_the_valves_whose_traces_it_saves(tmp_path, capsys):
    # the default checks need a valve's x, q and port pressures; a scene saving fewer still runs
    from analog.cli.main import main

    path = tmp_path / "few-saves.toml"
    path.write_text(
        'name = "few-saves"\nduration_s = 2.0\n'
        '[[elements]]\nkind = "flow_source"\nname = "qin"\nnode = "chamber"\nq_slpm = 4.0\n'
        '[[elements]]\nkind = "chamber"\nname = "c0"\nnode = "chamber"\n'
        '[[elements]]\nkind = "valve"\nname = "valve"\ninlet = "chamber"\noutlet = "atm"\nmodel = '
        '"initial"\n'
        '[outputs]\nsave = ["p(chamber)", "x(valve)"]\n'
    )
    assert main(["simulate", str(path), "--backend", "scipy"]) == 0
    assert "Traceback" not in capsys.readouterr().err
