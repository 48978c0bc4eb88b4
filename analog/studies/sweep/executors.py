"""Where the points of a sweep run: a pool of local processes, a Dask cluster's executor, or any
other ``concurrent.futures.Executor``."""

from __future__ import annotations

import os
import re
from concurrent.futures import Executor, ProcessPoolExecutor

from analog.model.params import ParameterError, check_number


def _default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def local_executor(workers: int | None = None) -> ProcessPoolExecutor:
    """A pool of ``workers`` local processes (default: the CPUs this process may use), started
    with ``spawn`` so that no worker inherits a copy of the parent's ngspice state."""
    import multiprocessing

    n = _default_workers() if workers is None else int(check_number("workers", workers, positive=True))
    return ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"))


def close_pool(ex: Executor, wait: bool = True) -> None:
    """Shut a local pool down, its pending tasks cancelled. A Ctrl-C during the wait stops its
    workers and is raised again: a KeyboardInterrupt inside ``ProcessPoolExecutor.shutdown``
    leaves workers that nothing tells to stop, and the interpreter's exit then waits for them
    for ever (seen with a SIGINT to the CLI's process alone, ``timeout -s INT``; a terminal's
    Ctrl-C reaches the workers too). Python 3.14's ``terminate_workers`` does this; before it,
    the pool's own table of processes is the only handle on them."""
    try:
        ex.shutdown(wait=wait, cancel_futures=True)
    except KeyboardInterrupt:
        terminate = getattr(ex, "terminate_workers", None)
        if terminate is not None:
            terminate()
        else:
            for process in list((getattr(ex, "_processes", None) or {}).values()):
                process.terminate()
        ex.shutdown(wait=True, cancel_futures=True)
        raise


def executor_for(scheduler: str | None = None, workers: int | None = None):
    """(executor, close) for a Dask scheduler address (``tcp://host:port``) or, without one, a
    local process pool. ``close()`` shuts the executor (and the Dask client) down."""
    if scheduler is None:
        ex = local_executor(workers)
        return ex, lambda: close_pool(ex)
    if not isinstance(scheduler, str) or not re.match(r"^(tcp|tls|inproc|ucx)://[\w.\-\[\]:]+$", scheduler):
        raise ParameterError(f"scheduler: expected an address such as tcp://127.0.0.1:8786, got {scheduler!r}")
    try:
        from distributed import Client
    except ImportError:
        raise ParameterError("scheduler: Dask is not installed (pip install 'dask[distributed]')") from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise ParameterError(f"scheduler: cannot reach {scheduler}: {exc}") from None
    ex = client.get_executor(pure=False)

    def close() -> None:
        ex.shutdown(wait=True)
        client.close()

    return ex, close
