"""Where the points of a sweep run: a pool of local processes, a Dask cluster's executor, or any
other ``concurrent.futures.Executor``."""

from __future__ import annotations

import os
import re
from concurrent.futures import ProcessPoolExecutor

from analog.model.params import ParameterError, check_number


def _default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def local_executor(workers: int | None = None) -> ProcessPoolExecutor:
    """A pool of ``workers`` local processes (default: the CPUs this process may use), started
    with ``spawn`` so that no worker inherits a copy of the parent's ngspice state."""
    import multiprocessing

    n = _default_workers() if workers is None else int(check_number("workers", workers, positive=True))
    return ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"))


def executor_for(scheduler: str | None = None, workers: int | None = None):
    """(executor, close) for a Dask scheduler address (``tcp://host:port``) or, without one, a
    local process pool. ``close()`` shuts the executor (and the Dask client) down."""
    if scheduler is None:
        ex = local_executor(workers)
        return ex, lambda: ex.shutdown(wait=True, cancel_futures=True)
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
