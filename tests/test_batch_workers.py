"""The threads a compiled batch runs on (``batch.on_workers``): every worker once, worker 0 on the
calling thread, all joined on every path, the stop flag set for the others when one fails."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from analog.backends.compiled.batch import on_workers


def _batch_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("softvalve-batch-")]


def test_every_worker_runs_once_and_worker_0_on_the_calling_thread():
    seen: dict[int, tuple[int, threading.Thread]] = {}
    lock = threading.Lock()

    def work(w: int, nw: int) -> None:
        with lock:
            assert w not in seen
            seen[w] = (nw, threading.current_thread())

    control = np.zeros(1, np.int64)
    on_workers(work, 3, control)
    assert sorted(seen) == [0, 1, 2] and all(nw == 3 for nw, _ in seen.values())
    assert seen[0][1] is threading.current_thread() and seen[1][1] is not seen[2][1]
    assert control[0] == 0 and not _batch_threads()


def _stops_when_flagged(control: np.ndarray, stopped: list[int], w: int) -> None:
    """A worker like the kernel: runs until the stop flag is set (20 s at most)."""
    t_end = time.monotonic() + 20.0
    while control[0] == 0 and time.monotonic() < t_end:
        time.sleep(0.001)
    stopped.append(w)


def test_a_failing_worker_stops_the_others_and_its_error_is_raised():
    control = np.zeros(1, np.int64)
    stopped: list[int] = []

    def work(w: int, nw: int) -> None:
        if w == 2:
            raise ValueError("worker 2")
        _stops_when_flagged(control, stopped, w)

    t0 = time.monotonic()
    with pytest.raises(ValueError, match="worker 2"):
        on_workers(work, 3, control)
    assert time.monotonic() - t0 < 10.0  # stopped by the flag, not by the 20 s limit
    assert control[0] == 1 and sorted(stopped) == [0, 1] and not _batch_threads()


def test_an_interrupt_on_the_calling_thread_stops_and_joins_the_others():
    control = np.zeros(1, np.int64)
    stopped: list[int] = []

    def work(w: int, nw: int) -> None:
        if w == 0:
            time.sleep(0.05)
            raise KeyboardInterrupt
        _stops_when_flagged(control, stopped, w)

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        on_workers(work, 2, control)
    assert time.monotonic() - t0 < 10.0
    assert control[0] == 1 and stopped == [1] and not _batch_threads()
