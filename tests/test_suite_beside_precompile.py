"""The suite runs beside the precompile that test.sh starts: tests that need no compiled code go
first and run at once, a compiled test waits until the precompile has ended (``conftest.py``, by
``SOFTVALVE_PRECOMPILE_PID``), and without a precompile nothing waits or moves."""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import conftest

HERE = Path(__file__).resolve().parent

#: a file of one compiled test, named to come first, and one of a plain test: each notes when it ran
COMPILED = """
import time
import pytest

@pytest.mark.compiled
def test_compiled(tmp_path_factory):
    open({log!r}, "a").write(f"compiled {{time.time()}}\\n")
"""
PLAIN = """
import time

def test_plain():
    open({log!r}, "a").write(f"plain {{time.time()}}\\n")
"""


def _suite(tmp_path: Path, pid: str) -> list[tuple[str, float]]:
    """The two files run by pytest with this suite's conftest, ``SOFTVALVE_PRECOMPILE_PID=pid``:
    the tests in the order they ran, and when."""
    log = tmp_path / "ran.txt"
    suite = tmp_path / "suite"
    suite.mkdir()
    shutil.copy(HERE / "conftest.py", suite / "conftest.py")
    (suite / "pytest.ini").write_text("[pytest]\nmarkers =\n    compiled: runs compiled code\n")
    (suite / "test_a_compiled.py").write_text(COMPILED.format(log=str(log)))
    (suite / "test_b_plain.py").write_text(PLAIN.format(log=str(log)))
    env = dict(os.environ, SOFTVALVE_PRECOMPILE_PID=pid)
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:xdist", "-p", "no:cacheprovider", str(suite)],
        cwd=suite,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return [(name, float(at)) for name, at in (line.split() for line in log.read_text().splitlines())]


def test_a_compiled_test_waits_for_the_precompile_and_the_plain_ones_go_first(tmp_path):
    precompile = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(3)"])
    try:
        ran = _suite(tmp_path, str(precompile.pid))
        ended = time.time()
    finally:
        precompile.kill()
        precompile.wait()
    assert [name for name, _ in ran] == ["plain", "compiled"]
    (_, plain_at), (_, compiled_at) = ran
    assert compiled_at - plain_at > 1.5  # the compiled test waited out the 3 s "precompile"
    assert compiled_at <= ended


def test_without_a_precompile_nothing_waits_nor_moves(tmp_path):
    ran = _suite(tmp_path, "")
    assert [name for name, _ in ran] == ["compiled", "plain"]  # the files' own order


def test_a_precompile_that_has_ended_is_not_running_even_before_it_is_reaped():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        assert conftest._running(child.pid)
        child.kill()
        deadline = time.monotonic() + 30
        while conftest._running(child.pid):  # killed, a zombie until wait(): not running
            assert time.monotonic() < deadline, "a killed child still counts as running"
            time.sleep(0.05)
        assert Path(f"/proc/{child.pid}").exists()  # it was the zombie that was told apart
    finally:
        child.kill()
        child.wait()
    assert not conftest._running(child.pid)  # reaped: no such process
