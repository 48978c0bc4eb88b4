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
    proc = subprocess.run([sys.executable, "-m", "analog.cli.main", *argv], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, env=env)
    return proc.returncode, proc.stdout, proc.stderr


def _wrote(stdout: str) -> list[Path]:
    """The files a ``wrote DIR/a, b, c`` line names."""
    line = next(ln for ln in stdout.splitlines() if ln.startswith("wrote "))
    first, *rest = line[len("wrote "):].split(", ")
    return [Path(first)] + [Path(first).parent / name for name in rest]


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
    assert sorted(p.name for p in _wrote(stdout)) == sorted(p.name for p in out.iterdir()) \
        == ["plot.png", "summary.json", "timeseries.csv"]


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
    assert main(["sweep", "--grid", "damping=10,20", "--backend", "scipy", "--duration", "1",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"out: {out} holds other files" in err[0]
    assert sorted(p.name for p in out.iterdir()) == before
    if foreign == "notes":   # and the other way round: simulate refuses the same folder
        assert main(["simulate", "--backend", "scipy", "--duration", "1", "--out", str(out)]) == 2


def test_simulate_refuses_a_sweep_folder_and_a_sweep_resumes_its_own(tmp_path, capsys):
    out = tmp_path / "sweep"
    argv = ["sweep", "--grid", "damping=10,20", "--backend", "scipy", "--duration", "1", "--out", str(out)]
    assert main(argv) == 0
    assert main(argv) == 0   # its own folder: resumed
    assert "0 run now" in capsys.readouterr().out
    assert main(["simulate", "--backend", "scipy", "--duration", "1", "--out", str(out)]) == 2
    assert "holds other files (points.csv, sweep.json)" in capsys.readouterr().err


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
    assert main(["sweep", "--scene", "pinch-damping", "--grid", "valve__damping=5,20,80", "--duration", "20",
                 "--backend", "spice", "--workers", "1", "--no-progress", "--out", str(out)]) == 0
    _, rows = read_table(out / "points.csv")
    assert len({(r["dp_max_kpa"], r["x_final_mm"]) for r in rows}) == 3   # three dampings, three runs


def test_a_scene_sets_the_compiled_back_ends_own_settings(tmp_path, monkeypatch):
    from analog.backends.settings import CompiledSettings
    from analog.scenes.run import run_scene
    from analog.scenes.scene import load_scene
    base = ('name = "osc"\nduration_s = 1.0\n'
            '[[elements]]\nkind = "flow_source"\nname = "qin"\nnode = "chamber"\nq_slpm = 15.0\n'
            '[[elements]]\nkind = "chamber"\nname = "c0"\nnode = "chamber"\nc = 0.06\n'
            '[[elements]]\nkind = "valve"\nname = "valve"\ninlet = "chamber"\noutlet = "atm"\n')
    own = tmp_path / "own.toml"
    own.write_text(base + '[solver.compiled]\nmethod = "rodas4"\nrtol = 1e-5\natol = 1e-7\nmax_steps = 5000\n')
    scene = load_scene(own)
    assert scene.compiled == CompiledSettings(method="rodas4", rtol=1e-5, atol=1e-7, max_steps=5000)
    # [solver.scipy] is scipy's alone: the compiled back end keeps its own defaults
    other = tmp_path / "scipy.toml"
    other.write_text(base + '[solver.scipy]\nrtol = 1e-4\natol = 1e-6\nmax_step_s = 0.5\n')
    assert load_scene(other).compiled == CompiledSettings()
    seen = []   # what the one run path is given (a compiled run compiles for a minute: not run here)
    monkeypatch.setattr("analog.scenes.run.simulate", lambda *a, compiled, **k: seen.append(compiled))
    run_scene(scene, ("compiled",))
    assert seen == [scene.compiled]
