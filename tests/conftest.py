"""Shared test helpers."""

import os
import re
import subprocess
from pathlib import Path

import pytest

#: lines of ngspice's output that mean the deck did not run as written
_NGSPICE_TROUBLE = re.compile(r"\berror\b|no such vector|failed!|out of range", re.I)


def _run_in_plain_ngspice(netlist: Path) -> str:
    """Run ``netlist`` in plain ngspice batch mode (``-r``: a deck without .meas or .print
    simulates only when it has a raw file to write) and assert it ran clean; its output."""
    netlist = Path(netlist)
    proc = subprocess.run(
        ["ngspice", "-b", "-r", "out.raw", netlist.name],
        cwd=netlist.parent,
        capture_output=True,
        text=True,
        timeout=120,
    )
    text = proc.stdout + proc.stderr
    bad = [ln for ln in text.splitlines() if _NGSPICE_TROUBLE.search(ln)]
    assert proc.returncode == 0 and not bad and "No. of Data Rows" in text, bad[:5] or text
    return text


@pytest.fixture
def plain_ngspice():
    """``plain_ngspice(path)``: the netlist at ``path`` runs clean in plain ngspice (asserted)."""
    return _run_in_plain_ngspice


# ---------------------------------------------------------------- the quick tier
#: the markers of the tests that need ngspice or the compiled back end (pyproject's markers)
HEAVY_MARKERS = ("spice", "compiled")


def _quick_tier(config) -> bool:
    """True when the marker expression leaves out every test of ``HEAVY_MARKERS`` (``-m "not slow
    and not spice and not compiled"``, the README's quick tier)."""
    expr = config.getoption("markexpr", "") or ""
    return all(f"not {m}" in expr for m in HEAVY_MARKERS)


def pytest_configure(config):
    """In the quick tier, ngspice and the compiled back end are made unreachable, in this process
    and in every process a test starts: a test that needs them but lacks its marker fails
    there at once instead of quietly running for minutes (so the markers stay true)."""
    if not _quick_tier(config):
        return
    import tempfile

    blocked = Path(tempfile.mkdtemp(prefix="softvalve-quick-"))
    fake = blocked / "ngspice"
    fake.write_text("#!/bin/sh\necho 'ngspice is blocked in the quick tier (mark the test spice)' >&2\nexit 97\n")
    fake.chmod(0o755)
    os.environ["PATH"] = f"{blocked}{os.pathsep}{os.environ.get('PATH', '')}"
    os.environ["NGSPICE_LIBRARY_PATH"] = str(blocked / "libngspice-blocked-in-the-quick-tier.so")
    # a cache folder under a file: the compiled back end cannot write or load its code
    os.environ["SOFTVALVE_CACHE_DIR"] = str(fake / "compiled-blocked-in-the-quick-tier")
    os.environ.pop("XDG_CACHE_HOME", None)


def pytest_collection_modifyitems(config, items):
    """A test parametrized by ``backend`` takes that back end's marker (``spice``, ``compiled``)
    for the instances that run it, so its scipy instance stays in the quick tier."""
    for item in items:
        backend = getattr(item, "callspec", None) and item.callspec.params.get("backend")
        if backend in HEAVY_MARKERS:
            item.add_marker(getattr(pytest.mark, backend))


# ---------------------------------------------------------------- a command to interrupt
#: how long a test waits for a command to show that its long phase runs, s: generous, for a
#: machine so loaded that the imports alone take a minute
SIGN_DEADLINE_S = 300.0

#: the child of ``CliChild(mark=...)``: the first return of MODULE:FUNCTION writes one byte on
#: descriptor FD, then the command line runs as ``python -m analog.cli.main`` would run it
_MARKED_MAIN = """
import importlib, os, runpy, sys
target, fd = sys.argv[1], int(sys.argv[2])
module_name, name = target.split(":")
module = importlib.import_module(module_name)
original = getattr(module, name)
def marked(*args, **kwargs):
    out = original(*args, **kwargs)
    os.write(fd, b"!")
    return out
setattr(module, name, marked)
sys.argv = ["analog"] + sys.argv[3:]
runpy.run_module("analog.cli.main", run_name="__main__", alter_sys=True)
"""


class CliChild:
    """``python -m analog.cli.main *argv`` in a child process, to be interrupted once it shows
    that its long phase runs (instead of after a fixed sleep, which costs its whole length on
    every run and is still a guess on a loaded machine). Two signs:

    - ``terminal=True``: stderr is a pseudo-terminal (80 columns; tqdm draws no bar on one of
      width 0), so the command draws its progress bar once the work runs, as for a user;
      ``wait_for(text)`` waits for ``text`` (the bar's label) there.
    - ``mark="module:function"``: for a phase that shows nothing, a wrapper notes the first
      return of that function on a pipe; ``wait_for_mark()`` waits for it.

    ``finish()``: exit status, stdout and the lines of stderr (on a terminal: the lines left on
    the screen, carriage returns and the bar's clearing applied)."""

    def __init__(self, argv: list[str], terminal: bool = False, mark: str | None = None):
        import sys
        import threading

        self._terminal = terminal
        self._stderr = bytearray()
        self._mark_fd = -1
        cmd = [sys.executable, "-m", "analog.cli.main", *argv]
        pass_fds: tuple[int, ...] = ()
        if mark is not None:
            self._mark_fd, write_fd = os.pipe()
            cmd = [sys.executable, "-c", _MARKED_MAIN, mark, str(write_fd), *argv]
            pass_fds = (write_fd,)
        if terminal:
            import fcntl
            import pty
            import struct
            import termios

            master, slave = pty.openpty()
            fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
            self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=slave, pass_fds=pass_fds)
            os.close(slave)
            self._reader = threading.Thread(target=self._read_terminal, args=(master,), daemon=True)
            self._reader.start()
        else:
            self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, pass_fds=pass_fds)
        if pass_fds:
            os.close(pass_fds[0])

    def _read_terminal(self, master: int) -> None:
        try:
            while True:
                try:
                    data = os.read(master, 4096)
                except OSError:  # EIO: the child and its descendants closed the terminal
                    return
                if not data:
                    return
                self._stderr += data
        finally:
            os.close(master)

    def _no_sign(self, what: str, timeout_s: float) -> str:
        state = "still runs" if self.proc.poll() is None else f"ended with status {self.proc.returncode}"
        return f"no {what} within {timeout_s:g} s; the command {state}; its stderr so far: {bytes(self._stderr)!r}"

    def wait_for(self, text: str, timeout_s: float = SIGN_DEADLINE_S) -> float:
        """Wait until ``text`` is on the terminal (``terminal=True``); the seconds waited."""
        import time

        assert self._terminal
        t0 = time.monotonic()
        needle = text.encode()
        while needle not in self._stderr:
            assert self.proc.poll() is None and time.monotonic() - t0 < timeout_s, self._no_sign(repr(text), timeout_s)
            time.sleep(0.05)
        return time.monotonic() - t0

    def wait_for_mark(self, timeout_s: float = SIGN_DEADLINE_S) -> float:
        """Wait until the marked function has returned once (``mark=``); the seconds waited."""
        import select
        import time

        t0 = time.monotonic()
        while not select.select([self._mark_fd], [], [], 0.05)[0]:
            assert self.proc.poll() is None and time.monotonic() - t0 < timeout_s, self._no_sign("mark", timeout_s)
        assert os.read(self._mark_fd, 1) == b"!", self._no_sign("mark", timeout_s)  # b"": it ended first
        return time.monotonic() - t0

    def finish(self, timeout_s: float) -> tuple[int, str, list[str]]:
        """(exit status, stdout, the lines of stderr) once the command has ended."""
        if self._terminal:
            stdout, _ = self.proc.communicate(timeout=timeout_s)
            self._reader.join(timeout_s)
            return self.proc.returncode, stdout.decode(), _screen_lines(self._stderr.decode(errors="replace"))
        stdout, stderr = self.proc.communicate(timeout=timeout_s)
        return self.proc.returncode, stdout.decode(), stderr.decode().strip().splitlines()

    def kill(self) -> None:
        """End the child if it still runs (a failed test leaves no minutes-long run behind)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if self._mark_fd >= 0:
            os.close(self._mark_fd)
            self._mark_fd = -1


def _screen_lines(text: str) -> list[str]:
    """The non-blank lines a terminal shows after ``text``: a carriage return starts its line
    over (tqdm redraws its bar so, and clears it with spaces), a new line starts the next."""
    lines = []
    for line in text.replace("\r\n", "\n").split("\n"):
        shown: list[str] = []
        for part in line.split("\r"):
            shown[: len(part)] = part
        if "".join(shown).strip():
            lines.append("".join(shown).rstrip())
    return lines


@pytest.fixture
def cli_child():
    """``cli_child(argv, terminal=..., mark=...)``: a ``CliChild``, ended at teardown if it runs."""
    children: list[CliChild] = []

    def start(argv: list[str], **kwargs) -> CliChild:
        children.append(CliChild(argv, **kwargs))
        return children[-1]

    yield start
    for child in children:
        child.kill()
