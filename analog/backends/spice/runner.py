"""Run netlists in ngspice's shared library through PySpice, and fetch vectors as numpy arrays.

Why not PySpice's own ``exec_command``/``load_circuit`` checks: PySpice 1.5 treats *every*
stderr line that does not start with ``Warning:`` as a failed command, and ngspice 42 and newer
print ``Using SPARSE 1.3 as Direct Linear Solver`` on stderr (PySpice issues 379 and 392), so
PySpice fails on those versions. Here stderr lines are classified by ``error_lines``: known
notes are tolerated, error lines become a ``SpiceError`` carrying ngspice's words.

The shared library is one per process; ``NgspiceSession`` wraps it, removes each circuit and
its plots after the vectors are copied out (PySpice never does, so memory grows, issues 246
and 373), and counts statistics from ngspice's ``rusage``.
"""

from __future__ import annotations

import ctypes.util
import logging
import os
import re
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


class SpiceError(RuntimeError):
    """ngspice refused a netlist or failed a run; ``ngspice_message`` holds its own lines."""

    def __init__(self, what: str, lines: list[str]):
        self.ngspice_message = "\n".join(lines)
        super().__init__(f"{what}: {self.ngspice_message}" if lines else what)


#: stderr lines that are information, not failure (ngspice 39 to 44).
_BENIGN = (
    re.compile(r"^\s*$"),
    re.compile(r"^Warning\b", re.I),
    re.compile(r"^Using SPARSE \d+(\.\d+)* as Direct Linear Solver", re.I),
    re.compile(r"^Using KLU as Direct Linear Solver", re.I),
    re.compile(r"^Note:", re.I),
    re.compile(r"^\s*Trying gmin", re.I),
    re.compile(r"^\s*Trying source stepping", re.I),
)
#: stdout lines that ngspice uses for errors (it writes some errors to stdout, not stderr).
_STDOUT_ERROR = re.compile(r"^\s*(Error|Fatal)\b|timestep too small|aborted|singular matrix", re.I)


def error_lines(stderr: Sequence[str], stdout: Sequence[str] = ()) -> list[str]:
    """The distinct lines of ngspice output that mean failure, in order: any stderr line not
    known to be a note, and stdout lines that read as errors."""
    bad = [ln.strip() for ln in stderr if not any(p.search(ln) for p in _BENIGN)]
    bad += [ln.strip() for ln in stdout if _STDOUT_ERROR.search(ln)]
    return list(dict.fromkeys(bad))  # ngspice repeats a failing line at every retry: keep one


def stat_fraction(message: str) -> float | None:
    """The fraction done in an ngspice status message (``"tran: 45.2%"`` -> 0.452), else None."""
    _, colon, rest = message.partition(":")
    rest = rest.strip()
    if not colon or not rest.endswith("%"):
        return None
    try:
        return min(1.0, max(0.0, float(rest[:-1]) / 100.0))
    except ValueError:
        return None


def library_path() -> str:
    """Path of libngspice: $NGSPICE_LIBRARY_PATH, else what the loader finds (Debian's
    libngspice0 ships only ``libngspice.so.0``, which PySpice's default name misses)."""
    return os.environ.get("NGSPICE_LIBRARY_PATH") or ctypes.util.find_library("ngspice") or "libngspice.so.0"


@dataclass
class RunStats:
    """Cost of one run: phases timed here (s) and ngspice's own counts."""

    load_s: float = 0.0
    run_s: float = 0.0
    fetch_s: float = 0.0
    analysis_s: float = float("nan")  # ngspice's "Total analysis time"
    accepted_steps: int = -1
    rejected_steps: int = -1
    iterations: int = -1


class NgspiceSession:
    """The process's ngspice shared library, used one circuit at a time (thread-locked)."""

    _lock = threading.Lock()
    _instance: NgspiceSession | None = None

    def __init__(self) -> None:
        logging.getLogger("PySpice").setLevel(logging.CRITICAL)  # its stderr judgement is replaced here
        from PySpice.Spice.NgSpice.Shared import FFI, NgSpiceShared, ffi

        self._ffi, self._null = ffi, FFI.NULL

        class _Shared(NgSpiceShared):
            LIBRARY_PATH = library_path()

            def exec_command(inner, command: str, join_lines: bool = True):  # noqa: N805
                inner.clear_output()
                rc = inner._ngspice_shared.ngSpice_Command(command.encode("ascii"))
                bad = error_lines(inner._stderr, inner._stdout)
                if rc or bad:
                    raise SpiceError(f"ngspice command {command!r} failed (rc={rc})", bad)
                return inner.stdout if join_lines else list(inner._stdout)

            @staticmethod
            def _background_thread_running(not_running, ngspice_id, user_data):
                # ngspice passes true when its background thread is *not* running (sharedspice.h;
                # PySpice names the flag the other way round). PySpice's callback returns None,
                # which cffi reports on stderr; this one returns 0 and tells the waiting run
                # when the thread has ended.
                me = ffi.from_handle(user_data)
                me._is_running = not not_running
                if not_running:
                    me._finished.set()
                return 0

            def send_stat(inner, message, ngspice_id):  # noqa: N805
                inner._last_stat = message  # "tran: 45.2%": read by the waiting run's progress
                return 0

        _Shared._finished = threading.Event()
        self._shared = _Shared(ngspice_id=0, send_data=False)
        self.version = self._shared._ngspice_version

    @property
    def shared(self):
        """The PySpice ``NgSpiceShared`` under this session, for PySpice's own simulator
        (``pyspice.ngspice_shared``); not locked: one run at a time, from one thread."""
        return self._shared

    @classmethod
    def get(cls) -> NgspiceSession:
        """The one session of this process, created on first use."""
        with cls._lock:
            if cls._instance is None:
                cls._instance = cls()
            return cls._instance

    def run(self, netlist: str, vectors: list[str], progress=None) -> tuple[dict[str, np.ndarray], RunStats]:
        """Load ``netlist``, run its analysis and return copies of ``vectors`` (plus ``time``
        for a transient). ``progress``: called with the fraction of the analysis done (0 to 1),
        as ngspice reports it (a few times a second), while the run goes on.

        Raises SpiceError with ngspice's own message when the netlist is refused, the run fails
        (for example "timestep too small") or a vector is missing.
        """
        with self._lock:
            stats = RunStats()
            try:
                t0 = time.perf_counter()
                self._load(netlist)
                t1 = time.perf_counter()
                self._run_interruptibly(progress)
                t2 = time.perf_counter()
                data = self._fetch(vectors)
                t3 = time.perf_counter()
                stats.load_s, stats.run_s, stats.fetch_s = t1 - t0, t2 - t1, t3 - t2
                self._read_rusage(stats)
            finally:
                self._clear()
            return data, stats

    def _run_interruptibly(self, progress=None) -> None:
        """``run`` in ngspice's background thread, waited for here: a synchronous ``run`` keeps
        this thread inside libngspice, where PySpice's output callback swallows Ctrl-C. On
        KeyboardInterrupt ngspice is halted (``bg_halt``) before the interrupt goes on."""
        sh = self._shared
        lib = sh._ngspice_shared
        sh.clear_output()
        sh._finished.clear()
        sh._last_stat = ""
        rc = lib.ngSpice_Command(b"bg_run")
        if rc:  # the thread never started: nothing will ever say it ended
            raise SpiceError(f"ngspice command 'bg_run' failed (rc={rc})", error_lines(sh._stderr, sh._stdout))
        try:
            # the callback's event, and ngspice's own flag, so that a late "ended" of an
            # earlier, halted run cannot end this wait early
            while not (sh._finished.wait(0.05) and not lib.ngSpice_running()):
                if progress is not None:
                    fraction = stat_fraction(sh._last_stat)
                    if fraction is not None:
                        progress(fraction)
        except KeyboardInterrupt:
            lib.ngSpice_Command(b"bg_halt")
            deadline = time.monotonic() + 10.0
            while lib.ngSpice_running() and time.monotonic() < deadline:  # before the circuit is freed
                time.sleep(0.01)
            raise
        bad = error_lines(sh._stderr, sh._stdout)
        if bad:
            raise SpiceError("ngspice command 'run' failed (rc=0)", bad)
        if progress is not None:  # the last status between two polls is not seen: a finished run is done
            progress(1.0)

    def _load(self, netlist: str) -> None:
        sh = self._shared
        lines = [ln for ln in netlist.splitlines() if ln.strip()] + [""]
        keep = [self._ffi.new("char[]", ln.encode("ascii")) for ln in lines] + [self._null]
        sh.clear_output()
        rc = sh._ngspice_shared.ngSpice_Circ(self._ffi.new("char *[]", keep))
        bad = error_lines(sh._stderr, sh._stdout)
        if rc or bad:
            raise SpiceError(f"ngspice refused the netlist (rc={rc})", bad)

    def _fetch(self, names: list[str]) -> dict[str, np.ndarray]:
        lib, ffi = self._shared._ngspice_shared, self._ffi
        plot = ffi.string(lib.ngSpice_CurPlot()).decode()
        if plot.startswith("tran") and "time" not in names:
            names = ["time", *names]
        out = {}
        for name in names:
            key = name[2:-1] if name.lower().startswith("v(") and name.endswith(")") else name
            info = lib.ngGet_Vec_Info(f"{plot}.{key}".encode("ascii"))
            if info == self._null or info.v_realdata == self._null:
                raise SpiceError(f"ngspice has no real vector {name!r} in plot {plot}", [])
            n = info.v_length
            out[name] = np.frombuffer(ffi.buffer(info.v_realdata, n * 8), dtype=np.float64).copy()
        return out

    _RUSAGE = {
        "Total analysis time": ("analysis_s", float),
        "Accepted timepoints": ("accepted_steps", int),
        "Rejected timepoints": ("rejected_steps", int),
        "Transient iterations": ("iterations", int),
    }

    def _read_rusage(self, stats: RunStats) -> None:
        for line in self._shared.exec_command("rusage all", join_lines=False):
            key, _, value = line.partition("=")
            key = key.replace("(seconds)", "").strip()
            if key in self._RUSAGE:
                attr, kind = self._RUSAGE[key]
                try:
                    setattr(stats, attr, kind(float(value.split()[0])))
                except (ValueError, IndexError):
                    pass

    def _clear(self) -> None:
        """Free the circuit and all plots so that memory stays flat over many runs."""
        for command in ("destroy all", "remcirc"):
            try:
                self._shared.exec_command(command)
            except SpiceError:
                pass  # nothing loaded (the netlist was refused): nothing to free
