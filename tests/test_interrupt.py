"""Ctrl-C stops any run within a second or two: exit 130, one line, no traceback, no files."""

import signal
import subprocess
import sys
import time

import pytest


@pytest.mark.parametrize("backend", ["spice", "scipy", "compiled"])
def test_ctrl_c_stops_a_long_run(backend, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "analog.cli.main",
            "simulate",
            "--backend",
            backend,
            "--duration",
            "100000",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(12 if backend == "compiled" else 6)  # imports (and loading compiled code) first
    assert proc.poll() is None, proc.communicate()
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    assert time.monotonic() - t0 < 5.0
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines() == ["analog: interrupted"]
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == []
