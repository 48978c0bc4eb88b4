"""Ctrl-C stops any run within a second or two: exit 130, one line, no traceback, no files."""

import signal
import time

import pytest

#: what shows that the run itself has started (``conftest.CliChild``): ngspice and scipy report
#: their progress, so on a terminal the bar appears once the run is under way; the compiled
#: kernel reports nothing while it runs, so the sign is its entry point handed over compiled
#: (or loaded from the cache), which is called on the next line
SIGNS = {
    "spice": {"terminal": True},
    "scipy": {"terminal": True},
    "compiled": {"mark": "analog.backends.compiled.circuit_code:entry"},
}


@pytest.mark.parametrize("backend", ["spice", "scipy", "compiled"])
def test_ctrl_c_stops_a_long_run(backend, tmp_path, cli_child):
    out = tmp_path / "run"
    argv = ["simulate", "--backend", backend, "--duration", "100000", "--out", str(out)]
    child = cli_child(argv, **SIGNS[backend])
    if backend == "compiled":
        child.wait_for_mark()
    else:
        child.wait_for("%|")  # the bar's percentage
    t0 = time.monotonic()
    child.proc.send_signal(signal.SIGINT)
    status, _, stderr = child.finish(timeout_s=30)
    assert time.monotonic() - t0 < 5.0
    assert status == 130, stderr
    assert stderr == ["analog: interrupted"]  # on a terminal: the bar cleared, this line left
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == []
