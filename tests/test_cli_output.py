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
