"""What the command line says and writes is what happened: the files it names exist and hold
data, its messages speak the user's words (flags, back ends), and every --out follows one rule."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from analog.cli.main import main

ROOT = Path(__file__).resolve().parents[1]


def _analog(*argv, env=None, timeout=300):
    """``python -m analog.cli.main ARGV`` from the checkout: (exit status, stdout, stderr)."""
    proc = subprocess.run(
        [sys.executable, "-m", "analog.cli.main", *argv],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )
    return proc.returncode, proc.stdout, proc.stderr


def _wrote(stdout: str) -> list[Path]:
    """The files a ``wrote DIR/a, b, c`` line names."""
    line = next(ln for ln in stdout.splitlines() if ln.startswith("wrote "))
    first, *rest = line[len("wrote ") :].split(", ")
    return [Path(first)] + [Path(first).parent / name for name in rest]


@pytest.mark.spice
@pytest.mark.parametrize("target", [[], ["pinch-damping"]])
def test_a_timed_out_run_writes_and_names_only_what_exists(target, tmp_path):
    out = tmp_path / "run"
    code, stdout, stderr = _analog("simulate", *target, "--backend", "spice", "--timeout", "0.05", "--out", str(out))
    assert code == 1
    named = _wrote(stdout)
    assert sorted(p.name for p in named) == sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert "Warning" not in stderr and "run_here" not in stderr
    assert "the spice run ran past its time limit of 0.05 s" in stderr
    assert "None" not in stdout


def test_a_finished_run_names_the_files_it_wrote(tmp_path):
    out = tmp_path / "run"
    code, stdout, _ = _analog("simulate", "--backend", "scipy", "--duration", "2", "--out", str(out))
    assert code == 0
    assert (
        sorted(p.name for p in _wrote(stdout))
        == sorted(p.name for p in out.iterdir())
        == ["plot.png", "summary.json", "timeseries.csv"]
    )


@pytest.mark.parametrize("foreign", ["notes", "simulate-run"])
def test_sweep_refuses_a_folder_of_other_files_as_simulate_does(foreign, tmp_path, capsys):
    out = tmp_path / "out"
    if foreign == "notes":
        out.mkdir()
        (out / "notes.txt").write_text("mine")
    else:
        assert main(["simulate", "--backend", "scipy", "--duration", "1", "--out", str(out)]) == 0
    before = sorted(p.name for p in out.iterdir())
    capsys.readouterr()
    assert main(["sweep", "--grid", "damping=10,20", "--backend", "scipy", "--duration", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"out: {out} holds other files" in err[0]
    assert sorted(p.name for p in out.iterdir()) == before
    if foreign == "notes":  # and the other way round: simulate refuses the same folder
        assert main(["simulate", "--backend", "scipy", "--duration", "1", "--out", str(out)]) == 2


@pytest.mark.parametrize(
    "argv",
    [
        ["analyze", "equilibria"],
        ["analyze", "stability"],
        ["analyze", "cycle", "sequencer"],
        ["analyze", "continuation", "--param", "q_in_slpm", "--from", "1", "--to", "5"],
        ["analyze", "basins", "--x", "dp(chamber)=0:10:3", "--y", "x(valve)=0:2:3"],
        ["figures", "--only", "5"],
    ],
)
def test_figures_and_analyses_refuse_a_folder_of_other_files_before_they_compute(argv, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    t0 = time.perf_counter()
    assert main([*argv, "--out", str(out)]) == 2
    assert time.perf_counter() - t0 < 1.0  # refused where it enters, not after the analysis
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"out: {out} holds other files (notes.txt)" in err[0]
    assert [p.name for p in out.iterdir()] == ["notes.txt"] and (out / "notes.txt").read_text() == "mine"


def test_one_folder_collects_a_studys_figures_and_analyses(tmp_path, capsys):
    # docs/analysis.md writes the paper's figures and an analysis into one folder; a second
    # analysis, and the same one again, are let in (they replace only their own files)
    out = tmp_path / "figs"
    assert main(["analyze", "equilibria", "--out", str(out)]) == 0
    assert main(["analyze", "stability", "--out", str(out)]) == 0
    assert main(["analyze", "equilibria", "--json", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "equilibria.json",
        "equilibria.png",
        "stability.json",
        "stability.png",
    ]
    assert main(["simulate", "--backend", "scipy", "--duration", "1", "--out", str(out)]) == 2
    assert "holds other files (equilibria.json, equilibria.png, stability.json, ...)" in capsys.readouterr().err


def test_simulate_refuses_a_sweep_folder_and_a_sweep_resumes_its_own(tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = ["sweep", "--grid", "damping=10,20", "--backend", "scipy", "--duration", "1", "--out", str(out)]
    assert main(argv) == 0
    assert main(argv) == 0  # its own folder: resumed
    assert "0 run now" in capsys.readouterr().out
    assert main(["simulate", "--backend", "scipy", "--duration", "1", "--out", str(out)]) == 2
    assert "holds other files (points.csv, sweep.json)" in capsys.readouterr().err


@pytest.mark.spice
def test_a_scene_axis_sets_the_damping_outside_the_scene_pulse(tmp_path, capsys):
    # pinch-damping raises b to 1e4 from 20 s to 30 s; an axis over valve__damping is the level
    # outside that pulse, as if the scene's `set` table said it, and the pulse keeps its value
    from analog.studies.sweep import SceneCase, read_table

    scene = SceneCase("pinch-damping").with_values({"valve__damping": 5.0}).build()
    valve = scene.circuit.element("valve")
    assert valve.valve.damping == 5.0
    assert valve.damping(10.0) == 5.0 and valve.damping(25.0) == 1e4
    assert valve.damping(50.0) == 5.0
    out = tmp_path / "sweep"
    assert (
        main(
            [
                "sweep",
                "--scene",
                "pinch-damping",
                "--grid",
                "valve__damping=5,20,80",
                "--duration",
                "20",
                "--backend",
                "spice",
                "--workers",
                "1",
                "--no-progress",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    _, rows = read_table(out / "points.csv")
    assert len({(r["dp_max_kpa"], r["x_final_mm"]) for r in rows}) == 3  # three dampings, three runs


def test_a_scene_sets_the_compiled_back_ends_own_settings(tmp_path, monkeypatch):
    from analog.backends.settings import CompiledSettings
    from analog.scenes.run import run_scene
    from analog.scenes.scene import load_scene

    base = (
        'name = "osc"\nduration_s = 1.0\n'
        '[[elements]]\nkind = "flow_source"\nname = "qin"\nnode = "chamber"\nq_slpm = 15.0\n'
        '[[elements]]\nkind = "chamber"\nname = "c0"\nnode = "chamber"\nc = 0.06\n'
        '[[elements]]\nkind = "valve"\nname = "valve"\ninlet = "chamber"\noutlet = "atm"\n'
    )
    own = tmp_path / "own.toml"
    own.write_text(base + '[solver.compiled]\nmethod = "rodas4"\nrtol = 1e-5\natol = 1e-7\nmax_steps = 5000\n')
    scene = load_scene(own)
    assert scene.settings_of("compiled") == CompiledSettings(method="rodas4", rtol=1e-5, atol=1e-7, max_steps=5000)
    # [solver.scipy] is scipy's alone: the compiled back end keeps its own defaults
    other = tmp_path / "scipy.toml"
    other.write_text(base + "[solver.scipy]\nrtol = 1e-4\natol = 1e-6\nmax_step_s = 0.5\n")
    assert load_scene(other).settings_of("compiled") == CompiledSettings()
    seen = []  # what the one run path is given (a compiled run compiles for a minute: not run here)
    monkeypatch.setattr("analog.scenes.run.simulate", lambda *a, **k: seen.append(a[3]["compiled"]))
    run_scene(scene, ("compiled",))
    assert seen == [scene.settings_of("compiled")]


def _cold_cache_env(tmp_path) -> dict:
    """The environment of a first compiled run: an empty compile cache (codegen.cache_dir)."""
    env = {k: v for k, v in os.environ.items() if k != "SOFTVALVE_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    return env


@pytest.mark.compiled
def test_ctrl_c_during_a_first_compile_stops_at_once(tmp_path):
    # compiles cold on purpose (its own empty cache), and stops two seconds into the compile
    import selectors

    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "analog.cli.main",
            "simulate",
            "--backend",
            "compiled",
            "--duration",
            "100000",
            "--out",
            str(tmp_path / "run"),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=_cold_cache_env(tmp_path),
    )
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    err = b""
    deadline = time.monotonic() + 300
    while b"compiling" not in err and time.monotonic() < deadline and proc.poll() is None:
        if sel.select(timeout=1.0):
            err += os.read(proc.stderr.fileno(), 4096)
    assert b"compiling" in err, err
    time.sleep(2.0)  # well inside the compile (15-60 s, minutes on a loaded machine)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    while b"interrupted" not in err and time.monotonic() - t0 < 60:
        if sel.select(timeout=0.05):
            err += os.read(proc.stderr.fileno(), 4096)
    assert time.monotonic() - t0 < 2.5, err  # said at once, not after the compile
    _, rest = proc.communicate(timeout=60)
    assert time.monotonic() - t0 < 5.0  # and gone, as tests/test_interrupt.py asks of a run
    lines = (err + rest).decode().strip().splitlines()
    assert proc.returncode == 130 and len(lines) == 2 and lines[1] == "analog: interrupted", lines
    assert not (tmp_path / "run").exists()


def test_json_has_one_shape_for_the_single_valve_and_a_scene(capsys):
    assert main(["simulate", "--backend", "scipy", "--duration", "1", "--json"]) == 0
    single = json.loads(capsys.readouterr().out)
    main(["simulate", "pinch-damping", "--backend", "scipy", "--preset", "fast", "--json"])
    scene = json.loads(capsys.readouterr().out)
    assert isinstance(single, dict) and isinstance(scene, dict)
    run_keys = {"backend", "status", "message", "wall_s", "steps", "stats"}
    assert run_keys <= set(single["runs"][0]) and run_keys <= set(scene["runs"][0])
    assert scene["scene"] == "pinch-damping" and scene["checks"]


class _CountingCase:
    """A sweep case that counts how often the sweep checks a point (and never runs one)."""

    checks = 0

    def axes(self):
        return ("alpha", "beta")

    def with_values(self, values):
        type(self).checks += 1
        return self

    def evaluate(self):
        raise AssertionError("not run")

    def describe(self):
        return {"case": "counting"}


class _StopAtOnce:
    """An executor that stands for the user pressing Ctrl-C as the first task goes out."""

    def submit(self, *args, **kwargs):
        raise KeyboardInterrupt

    def shutdown(self, *args, **kwargs):
        pass


def test_a_million_point_grid_is_checked_per_axis_value_and_announced(capsys):
    from analog.studies.sweep import run_sweep

    values = [float(v) for v in range(1000)]
    _CountingCase.checks = 0
    res = run_sweep(_CountingCase(), {"alpha": values, "beta": values}, executor=_StopAtOnce(), progress=False)
    assert res.interrupted and res.n_pending == 10**6
    assert _CountingCase.checks <= 2 * len(values)  # not once per point of the product
    assert "sweep: running 1000000 points" in capsys.readouterr().err


def test_an_interrupted_sweep_with_nothing_done_prints_no_empty_counts(monkeypatch, capsys):
    from analog.studies.sweep import SweepResult

    monkeypatch.setattr(
        "analog.studies.sweep.run_sweep", lambda *a, **k: SweepResult(["index"], [], 0, 0, 900, 0.5, interrupted=True)
    )
    assert main(["sweep", "--grid", "damping=10,20", "--backend", "compiled"]) == 130
    captured = capsys.readouterr()
    assert captured.out.startswith("0 of 900 points done; ") and "()" not in captured.out
    # without --out there is nothing to continue from: it does not say to run it again
    assert captured.err.splitlines() == ["analog: interrupted: nothing is kept without --out DIR"]


def test_points_lost_to_the_executor_say_what_to_do_with_and_without_out(monkeypatch, tmp_path, capsys):
    from analog.studies.sweep import SweepResult

    monkeypatch.setattr(
        "analog.studies.sweep.run_sweep", lambda *a, **k: SweepResult(["index"], [], 0, 0, 2, 0.5, interrupted=False)
    )
    run = ["sweep", "--grid", "damping=10,20", "--backend", "scipy"]
    assert main(run) == 1
    assert capsys.readouterr().err.splitlines() == [
        "no --out: the points' table is not kept (add --out DIR to keep it)",
        "2 points were lost to the executor: nothing is kept without --out DIR",
    ]
    assert main([*run, "--out", str(tmp_path / "s")]) == 1
    assert capsys.readouterr().err.splitlines() == [
        "2 points were lost to the executor: run the same command again to finish them"
    ]


def test_a_restart_discards_the_figure_of_the_table_it_discards(tmp_path, capsys):
    out = tmp_path / "sweep"
    run = ["--backend", "scipy", "--duration", "1", "--out", str(out)]
    assert main(["sweep", "--grid", "damping=10,20", "--grid", "qin=4,8", *run, "--plot"]) == 0
    assert (out / "modes.png").exists()
    assert main(["sweep", "--grid", "damping=10,20", *run, "--restart"]) == 0
    assert not (out / "modes.png").exists()  # it showed the 2 x 2 grid the restart threw away
    assert len((out / "points.csv").read_text().splitlines()) == 1 + 2


def test_a_sweep_without_out_says_its_table_is_not_kept_and_a_restart_needs_out(capsys):
    run = ["sweep", "--grid", "damping=10,20", "--backend", "scipy", "--duration", "1"]
    assert main(run) == 0
    assert capsys.readouterr().err.splitlines() == [
        "no --out: the points' table is not kept (add --out DIR to keep it)"
    ]
    assert main([*run, "--restart"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "--restart" in err[0] and "needs --out DIR" in err[0], err


@pytest.mark.parametrize(
    "argv, prog",
    [
        (["netlist", "pinch-damping"], "analog netlist"),  # a scene's netlist is `analog scenes NAME`
        (["netlist", "--rtol", "1e-3"], "analog netlist"),  # no scipy or compiled setting goes into a netlist
        (["simulate", "--foo"], "analog simulate"),
        (["analyze", "equilibria", "--bogus", "1"], "analog analyze equilibria"),
    ],
)
def test_an_unknown_argument_is_refused_by_its_sub_command(argv, prog, capsys):
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"{prog}: error: unrecognized arguments: "), err
    assert err[0].endswith(f"(see {prog} --help)"), err


def test_analyses_offer_only_the_flags_they_take(capsys):
    for analysis in ("stability", "equilibria", "cycles", "bifurcation"):
        with pytest.raises(SystemExit):
            main(["analyze", analysis, "--help"])
        text = capsys.readouterr().out
        for flag in (
            "--rtol",
            "--reltol",
            "--tmax",
            "--spice-method",
            "--compiled-method",
            "--max-steps",
            "--start",
            "--dp0",
            "--x0",
        ):
            assert flag not in text, (analysis, flag)
        assert "--damping" in text and "--duration" in text


def test_bifurcation_without_cycles_does_not_claim_there_is_no_fold(capsys):
    assert main(["analyze", "bifurcation", "--values", "10,20", "--no-cycles"]) == 0
    text = capsys.readouterr().out
    assert "lpc (fold of limit cycles): not computed (--no-cycles)" in text
    assert "lpc (fold of limit cycles): none" not in text


def test_a_bad_fit_csv_names_its_line(tmp_path, capsys):
    data = tmp_path / "data.csv"
    data.write_text("# measured\nq_out_slpm,dp_kpa\n10,5.1\n12,abc\n")
    assert main(["analyze", "fit", "--data", str(data)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "line 4, column dp_kpa" in err[0] and "'abc'" in err[0]


def test_bench_help_names_the_files_quick_writes():
    import re
    from analog.cli.main import build_parser

    source = "".join(p.read_text() for p in sorted((ROOT / "compare" / "work_precision").glob("*.py")))
    quick_names = set(re.findall(r'"(\w+_quick\.\w+)"', source))
    assert quick_names  # the study names its quick files
    bench = build_parser()._subparsers._group_actions[0].choices["bench"]
    text = " ".join(bench.format_help().split())
    for name in quick_names:
        stem, ext = name.rsplit(".", 1)
        assert name in text or f"{stem}.csv/.{ext}" in text or f"{stem}.csv/.png" in text, name


@pytest.mark.parametrize(
    "interrupt",
    [
        "m.build_parser = lambda argv=None: signal.raise_signal(signal.SIGINT)",
        # while the arguments are read: their types import what they check (--grid: numpy)
        "argparse.ArgumentParser.parse_known_args = lambda *a, **k: signal.raise_signal(signal.SIGINT)",
    ],
)
def test_ctrl_c_while_the_command_line_loads_is_one_line(interrupt):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"import argparse, signal, sys\nimport analog.cli.main as m\n{interrupt}\nsys.exit(m.main(['scenes']))",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and err.strip().splitlines() == ["analog: interrupted"], err


@pytest.mark.compiled
@pytest.mark.parametrize("delay_s", [0.3, 2.0])
def test_ctrl_c_during_a_compiled_sweep_is_one_line_and_quick(delay_s, tmp_path):
    import selectors

    out = tmp_path / "sweep"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "analog.cli.main",
            "sweep",
            "--backend",
            "compiled",
            "--grid",
            "damping=10:1000:20:log",
            "--grid",
            "qin=2:30:20",
            "--duration",
            "300",
            "--no-progress",
            "--out",
            str(out),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 600
    while not (out / "points.csv").exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)  # the sweep has started: its table is there
    err = b""
    sel = selectors.DefaultSelector()
    sel.register(proc.stderr, selectors.EVENT_READ)
    t_wait = time.monotonic() + delay_s
    while time.monotonic() < t_wait:  # inside the first batch (or its compile)
        if sel.select(timeout=0.05):
            err += os.read(proc.stderr.fileno(), 4096)
    assert proc.poll() is None
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    stdout, rest = proc.communicate(timeout=120)
    assert time.monotonic() - t0 < 5.0
    lines = [
        ln for ln in (err + rest).decode().splitlines() if not ln.startswith("analog: compil")
    ]  # a first compile of the batch kernel says so
    # 130, or ended by the SIGINT itself (-2), which a shell reports as 130 too: in two of about
    # twenty whole-suite runs the process printed its one line and then ended by SIGINT, a
    # cause not found (never in 40 runs of this test alone, some beside CPU burners)
    assert proc.returncode in (130, -signal.SIGINT), proc.returncode
    assert lines == ["analog: interrupted: run the same command again to continue"], lines
    assert b"points done" in stdout


def test_a_sweep_into_a_folder_of_another_names_the_settings_that_differ(tmp_path, capsys):
    out = tmp_path / "sweep"
    run = ["sweep", "--grid", "damping=10,20", "--backend", "scipy", "--out", str(out)]
    assert main([*run, "--duration", "1"]) == 0
    capsys.readouterr()
    assert main([*run, "--duration", "2"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "(differs in case.duration_s);" in err[0], err


def test_an_analysis_over_inflows_refuses_qin(capsys):
    assert main(["analyze", "modes", "--qin", "99", "--n", "3", "--qmin", "5", "--qmax", "10"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == ["analog: error: --qin: not applicable to an analysis over inflows (it takes --qmin, --qmax, --n)"]
