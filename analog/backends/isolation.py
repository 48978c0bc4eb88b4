"""SPICE runs in a worker process with a timeout: an ngspice abort, hang or crash in the shared
library cannot take the caller's process down.

A ``Worker`` is one child Python process (``python -m analog.backends.isolation``) that stays alive
between calls, so the cost of importing PySpice and loading libngspice is paid once. The
parent sends a pickled call over the child's stdin and reads the pickled answer from a private
pipe (the child moves its own stdout onto stderr first, so nothing ngspice prints can corrupt
the answer); the child's stderr goes to a temporary file whose last lines end up in the
message of a crash.

- a call that takes longer than ``timeout_s`` kills the child (SIGKILL) and raises
  ``WorkerTimeout``; the next call starts a new child;
- a child that dies (segfault, ``abort()``, ``exit()`` inside libngspice) raises
  ``WorkerCrashed`` naming the signal or exit status and the child's last stderr lines;
- an exception raised by the called function is re-raised in the parent as itself.

``run_isolated`` runs a simulation this way and turns a timeout or a crash into a ``Run``
with status ``timeout`` or ``crashed`` and a message, like any other failed run.

Why a subprocess rather than ``multiprocessing``: the worker must also be startable from inside
daemonic processes (Dask's workers), which ``multiprocessing`` forbids, and it must not inherit
a forked copy of a parent's ngspice state.
"""

from __future__ import annotations

import atexit
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
import weakref
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any


from analog.backends.result import CRASHED, TIMEOUT, Run, failed
from analog.model.params import check_number

#: Default wall-clock limit of one isolated call, s. A 30 s run at the default settings takes
#: about a second; sixty leaves room for a loaded machine and slow settings.
DEFAULT_TIMEOUT_S = 60.0
#: Limit on starting a worker (Python, analog, libngspice), s.
START_TIMEOUT_S = 120.0
#: Lines of the child's stderr quoted in a crash message.
STDERR_TAIL_LINES = 8

_HEADER = struct.Struct("!Q")
_PACKAGE_ROOT = str(Path(__file__).resolve().parents[2])


class WorkerError(RuntimeError):
    """The worker process did not answer a call."""


class WorkerTimeout(WorkerError):
    """The call ran past its time limit; the worker was killed."""


class WorkerCrashed(WorkerError):
    """The worker process died during the call (signal or exit status in the message)."""


def _check_timeout(timeout_s: float | None) -> float | None:
    return None if timeout_s is None else check_number("timeout_s", timeout_s, positive=True)


def _describe_exit(returncode: int | None) -> str:
    if returncode is None:
        return "closed its pipe"
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = f"signal {-returncode}"
        return f"was killed by {name} (signal {-returncode})"
    return f"exited with status {returncode}"


class Worker:
    """One isolated worker process, restarted on demand after a crash or a timeout.

    Thread-safe: calls from several threads are served one at a time.
    """

    def __init__(self, timeout_s: float | None = DEFAULT_TIMEOUT_S, preload: bool = True) -> None:
        self.timeout_s = _check_timeout(timeout_s)
        self.preload = bool(preload)  # load analog and libngspice before the first call
        self._proc: subprocess.Popen | None = None
        self._answers: int | None = None
        self._stderr: IO[bytes] | None = None
        self._lock = threading.Lock()
        self.starts = 0  # how many child processes this worker has started (restarts + 1)
        _LIVE.add(self)

    # -- life cycle -------------------------------------------------------------------------
    @property
    def pid(self) -> int | None:
        """Process id of the current child, None when none is running."""
        return self._proc.pid if self._proc is not None and self._proc.poll() is None else None

    def _start(self) -> None:
        read_fd, write_fd = os.pipe()
        self._stderr = tempfile.TemporaryFile(mode="a+b", prefix="analog-worker-")
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (_PACKAGE_ROOT, env.get("PYTHONPATH")) if p)
        try:
            self._proc = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "analog.backends.isolation",
                    str(write_fd),
                    "preload" if self.preload else "bare",
                ],
                stdin=subprocess.PIPE,
                stdout=subprocess.DEVNULL,
                stderr=self._stderr,
                pass_fds=(write_fd,),
                env=env,
                close_fds=True,
            )
        finally:
            os.close(write_fd)
        self._answers = read_fd
        self.starts += 1
        # Wait for the child to load Python, analog and libngspice: the time limit of a call
        # bounds the call, not the start-up (seconds on a loaded machine).
        try:
            (size,) = _HEADER.unpack(self._read(_HEADER.size, time.monotonic() + START_TIMEOUT_S))
            self._read(size, time.monotonic() + START_TIMEOUT_S)
        except WorkerError as exc:
            tail = self._stderr_tail()
            self._kill()
            raise WorkerCrashed(
                f"the worker process did not start ({type(exc).__name__})"
                + (f"; its last stderr lines: {tail}" if tail else "")
            ) from None

    def close(self) -> None:
        """Stop the child (politely: EOF on its stdin, then SIGKILL after a second)."""
        proc, self._proc = self._proc, None
        if proc is not None:
            try:
                if proc.stdin is not None:
                    proc.stdin.close()
                proc.wait(timeout=1.0)
            except (OSError, subprocess.TimeoutExpired):
                proc.kill()
                proc.wait()
        if self._answers is not None:
            os.close(self._answers)
            self._answers = None
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def _kill(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 -- interpreter shutdown: nothing left to report to
            pass

    def __enter__(self) -> Worker:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- calls ------------------------------------------------------------------------------
    def call(
        self, fn: Callable, *args: Any, timeout_s: float | None = -1.0, label: str | None = None, **kwargs: Any
    ) -> Any:
        """Run ``fn(*args, **kwargs)`` in the worker and return its value.

        ``timeout_s`` (s; default the worker's own, None for no limit) bounds the wall time of
        the call; starting a new child is not counted (it has its own limit, START_TIMEOUT_S).
        Raises WorkerTimeout or WorkerCrashed; an exception of ``fn`` is re-raised here.
        ``label``: what the messages call the call (e.g. "the spice run"; default the name of
        ``fn``), since a user reads them and never wrote ``fn``.
        """
        what = label or _name(fn)
        limit = self.timeout_s if timeout_s == -1.0 else _check_timeout(timeout_s)
        payload = pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
        with self._lock:
            if self._proc is None or self._proc.poll() is not None:
                self.close()
                self._start()
            # _start made them
            assert self._proc is not None and self._proc.stdin is not None and self._stderr is not None
            deadline = None if limit is None else time.monotonic() + limit  # from now: start-up excluded
            self._stderr.truncate(0)
            try:
                self._proc.stdin.write(_HEADER.pack(len(payload)) + payload)
                self._proc.stdin.flush()
                (size,) = _HEADER.unpack(self._read(_HEADER.size, deadline))
                kind, value = pickle.loads(self._read(size, deadline))
            except WorkerTimeout:
                self._kill()
                raise WorkerTimeout(
                    f"{what} ran past its time limit of {limit:g} s; the worker process was killed"
                ) from None
            except (WorkerCrashed, BrokenPipeError, EOFError) as exc:
                tail = self._stderr_tail()
                code = self._proc.wait() if self._proc is not None else None
                self.close()
                raise WorkerCrashed(
                    f"the worker process {_describe_exit(code)} while running "
                    f"{what}" + (f"; its last stderr lines: {tail}" if tail else "")
                ) from (None if isinstance(exc, WorkerCrashed) else exc)
        if kind == "error":
            raise value
        return value

    def _read(self, n: int, deadline: float | None) -> bytes:
        assert self._answers is not None  # a call reads only from a started child
        buf = bytearray()
        while len(buf) < n:
            wait = None if deadline is None else deadline - time.monotonic()
            if wait is not None and wait <= 0:
                raise WorkerTimeout()
            ready, _, _ = select.select([self._answers], [], [], wait)
            if not ready:
                raise WorkerTimeout()
            chunk = os.read(self._answers, min(n - len(buf), 1 << 20))
            if not chunk:
                raise WorkerCrashed()
            buf += chunk
        return bytes(buf)

    def _stderr_tail(self) -> str:
        if self._stderr is None:
            return ""
        self._stderr.seek(0)
        lines = self._stderr.read().decode(errors="replace").strip().splitlines()
        return " | ".join(ln.strip() for ln in lines[-STDERR_TAIL_LINES:] if ln.strip())


def _name(fn: Callable) -> str:
    return getattr(fn, "__qualname__", repr(fn))


_LIVE: weakref.WeakSet[Worker] = weakref.WeakSet()


@atexit.register
def _close_all() -> None:
    for worker in list(_LIVE):
        worker.close()


# -- the workers of this process (used by sweeps: one child per executor process and thread) --
_THREAD_WORKERS: dict[tuple[int, int], Worker] = {}
_THREAD_WORKERS_LOCK = threading.Lock()


def process_worker() -> Worker:
    """This process's (this thread's) own isolated worker, created on first use. Each thread
    gets its own, so a multi-threaded executor (a Dask worker with several threads) still runs
    points in parallel; a forked copy of a parent's worker is never reused."""
    key = (os.getpid(), threading.get_ident())
    with _THREAD_WORKERS_LOCK:
        worker = _THREAD_WORKERS.get(key)
        if worker is None:
            worker = _THREAD_WORKERS[key] = Worker(timeout_s=None)
        return worker


def close_workers() -> None:
    """Stop every worker that ``process_worker`` started in this process."""
    with _THREAD_WORKERS_LOCK:
        workers = [w for (pid, _), w in _THREAD_WORKERS.items() if pid == os.getpid()]
        _THREAD_WORKERS.clear()
    for worker in workers:
        worker.close()


def run_isolated(
    fn: Callable,
    *args: Any,
    backend: str,
    timeout_s: float | None = DEFAULT_TIMEOUT_S,
    worker: Worker | None = None,
    valves: dict | None = None,
    **kwargs: Any,
) -> Run:
    """``fn(*args, **kwargs)`` (which returns a Run) in a worker process: a hang past
    ``timeout_s`` (s) or a crash of the worker comes back as a Run of ``backend`` with status
    ``timeout`` or ``crashed`` and a message. ``worker`` defaults to this process's (thread's)
    own worker, kept alive between calls; an exception of ``fn`` is raised here as itself."""
    limit = _check_timeout(timeout_s)
    w = process_worker() if worker is None else worker
    t0 = time.perf_counter()
    try:
        return w.call(fn, *args, timeout_s=limit, label=f"the {backend} run", **kwargs)
    except WorkerTimeout as exc:
        return failed(backend, str(exc), time.perf_counter() - t0, status=TIMEOUT, valves=valves)
    except WorkerCrashed as exc:
        return failed(backend, str(exc), time.perf_counter() - t0, status=CRASHED, valves=valves)


def _serve(answer_fd: int, preload: bool = True) -> None:
    """The child's loop: read a call from stdin, write its pickled outcome to ``answer_fd``."""
    answers = os.fdopen(answer_fd, "wb", buffering=0)
    # Ctrl-C in a terminal reaches the whole process group: the parent decides what an
    # interrupt means (a point in flight stays pending), so the child must not die of it and
    # be mistaken for a crash. The parent stops it by closing the pipe or by SIGKILL.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.dup2(2, 1)  # whatever anything prints on stdout now goes to the stderr file
    sys.stdout = sys.stderr
    requests = sys.stdin.buffer
    if preload:  # load and render what SPICE runs need before saying ready (see Worker._start)
        from analog.backends.ode.assemble import assemble
        from analog.backends.spice.library import valve_library
        from analog.backends.spice.runner import NgspiceSession
        from analog.circuit.single_valve import single_valve_circuit
        from analog.model.params import PRESETS, InitialState, ValveSystem

        NgspiceSession.get()
        valve_library()  # renders both valve models to ngspice text (sympy, cached)
        for valve in PRESETS.values():  # compiles the single valve's ODE of both models (cached)
            ode = assemble(single_valve_circuit(ValveSystem(valve, 1.0), InitialState.closed(valve)))
            for branch in ("closed", "open"):
                ode.functions([branch])
    ready = pickle.dumps(("ready", os.getpid()))
    answers.write(_HEADER.pack(len(ready)) + ready)
    while True:
        header = requests.read(_HEADER.size)
        if len(header) < _HEADER.size:
            # The parent closed the pipe: stop at once, skipping libngspice's slow teardown.
            sys.stderr.flush()
            os._exit(0)
        (size,) = _HEADER.unpack(header)
        fn, args, kwargs = pickle.loads(requests.read(size))
        try:
            outcome = ("ok", fn(*args, **kwargs))
        except Exception as exc:  # noqa: BLE001 -- every failure of fn goes back to the caller
            outcome = ("error", exc)
        try:
            data = pickle.dumps(outcome, protocol=pickle.HIGHEST_PROTOCOL)
            pickle.loads(data)  # an exception type that cannot be rebuilt must not reach the parent
        except Exception as exc:  # noqa: BLE001 -- an unpicklable value or exception
            data = pickle.dumps(
                ("error", RuntimeError(f"{type(exc).__name__}: {exc} (the outcome was: {outcome[1]!r})"))
            )
        answers.write(_HEADER.pack(len(data)) + data)


if __name__ == "__main__":
    _serve(int(sys.argv[1]), preload=sys.argv[2:3] != ["bare"])
