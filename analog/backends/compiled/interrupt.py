"""How a compiled call stays stoppable by Ctrl-C: ``interruptible`` runs a kernel call on the
main thread and a watcher thread sets its stop flag on SIGINT; ``on_kernel_thread`` runs numba's
compiles on a daemon thread, which a Ctrl-C can leave behind.

Why the kernel runs on the main thread: handing each call to a thread and waiting for it cost
two thread wake-ups a call, and on this 2-core shared host a woken thread waits for a core: about
0.2 ms a call at a load of 1-2, 3-10 ms at a load of 6, for the inlined kernel and the one compiled
once per installation alike (measured A/B; ``docs/benchmarks/call_parts.md``). Not the GIL: numba
takes the circuit functions' machine-code addresses as the call starts (0.14 ms of Python, on
either thread) and calls them natively. The kernel releases the GIL but cannot run Python's SIGINT
handler, so the C-level handler's byte on the signal wakeup descriptor wakes the watcher, which
sets the flag; the kernel stops at its next step. Python's handler is replaced meanwhile by one
that only notes the Ctrl-C: the default one raised its KeyboardInterrupt inside numba's return
path ("returned a result with an exception set", a SystemError, in 36 of 40 interrupts), so
``interruptible`` raises it once the call is back.

Why compiles do not: a compile (seconds to minutes) has no steps to stop at. It runs on the kernel
thread while the main thread waits; a Ctrl-C raises ``STOP_WAIT_S`` later at the latest and leaves
the daemon thread compiling as the process exits (``compile_abandoned``).
"""

from __future__ import annotations

import os
import queue
import signal
import socket
import threading

import numpy as np

#: after a Ctrl-C, how long to wait for the kernel thread's job to see its stop flag, s: a running
#: kernel stops within a step (microseconds); one that has not is compiling, which cannot be stopped
STOP_WAIT_S = 1.0


class _KernelThread:
    """One daemon thread that runs jobs for the main thread (started on first use): starting a
    thread per call cost about 0.25 ms."""

    def __init__(self) -> None:
        self.jobs: queue.SimpleQueue = queue.SimpleQueue()
        threading.Thread(target=self._serve, name="softvalve-kernel", daemon=True).start()

    def _serve(self) -> None:
        while True:
            fn, control, box, done = self.jobs.get()
            try:
                box["out"] = fn(control)
            except BaseException as exc:  # noqa: BLE001 -- re-raised in the caller
                box["error"] = exc
            done.set()
            del fn, control, box, done  # not kept alive (a circuit, a result) until the next job


class _CtrlCWatch:
    """A daemon thread blocked on the signal wakeup descriptor while ``interruptible`` runs a call
    on the main thread: on a SIGINT it sets the call's stop flag (``control[0]``), and it hands
    every byte on to the descriptor that was set before (an event loop's, say)."""

    def __init__(self) -> None:
        self._read, self._write = socket.socketpair()
        self._write.setblocking(False)  # signal.set_wakeup_fd takes only a non-blocking one
        self.fd = self._write.fileno()
        self.control: np.ndarray | None = None
        self.interrupted = False
        self.forward = -1
        threading.Thread(target=self._watch, name="softvalve-ctrl-c", daemon=True).start()

    def _watch(self) -> None:
        while True:
            data = self._read.recv(512)
            control = self.control
            if signal.SIGINT in data and control is not None:
                control[0] = 1
            if self.forward >= 0:
                try:
                    os.write(self.forward, data)
                except OSError:
                    pass

    def note(self, signum, frame) -> None:
        """The SIGINT handler while a call runs: the stop flag, and a KeyboardInterrupt to raise."""
        self.interrupted = True
        if self.control is not None:
            self.control[0] = 1


_KERNEL_THREAD: _KernelThread | None = None
_WATCH: _CtrlCWatch | None = None
_START_LOCK = threading.Lock()


def _forget_threads() -> None:
    """In a forked child: the parent's threads do not exist there, so start anew (a job queued
    for the kernel thread would wait for ever)."""
    global _KERNEL_THREAD, _WATCH, _START_LOCK
    _KERNEL_THREAD = None
    _WATCH = None
    _START_LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_threads)


_ABANDONED = False


def compile_abandoned() -> bool:
    """True when a Ctrl-C left the kernel thread compiling (``on_kernel_thread``): the process
    should then end without Python's shutdown, which waits seconds on numba's locks."""
    return _ABANDONED


def on_kernel_thread(fn, control: np.ndarray | None = None):
    """``fn(control)`` run on the kernel thread while the main thread waits, so that Ctrl-C stops
    the wait: it sets ``control[0]`` and, if ``fn`` is still busy ``STOP_WAIT_S`` later (numba
    compiling), raises anyway, leaving the daemon thread to finish while the process exits (a
    later job in this process waits for it). Called from any other thread, ``fn`` runs right
    there."""
    global _KERNEL_THREAD, _ABANDONED
    control = np.zeros(1, np.int64) if control is None else control
    if threading.current_thread() is not threading.main_thread():
        return fn(control)
    with _START_LOCK:
        if _KERNEL_THREAD is None:
            _KERNEL_THREAD = _KernelThread()
    box: dict = {}
    done = threading.Event()
    queued = False
    watch = _WATCH
    try:  # the job is queued inside the try, so a Ctrl-C right after still reaches its control
        _KERNEL_THREAD.jobs.put((fn, control, box, done))
        queued = True
        while not done.wait(0.05):
            if watch is not None and watch.interrupted:  # inside interruptible: its handler noted it
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        control[0] = 1
        if queued and not done.wait(STOP_WAIT_S):
            _ABANDONED = True
        raise
    if "error" in box:
        raise box["error"]
    return box["out"]


def interruptible(fn):
    """Run ``fn(control)`` so that Ctrl-C stops it: on the main thread, with ``control[0]`` set on
    SIGINT by the watcher thread (the kernel releases the GIL and stops at its next step), and
    KeyboardInterrupt raised once ``fn`` returns. Called from any other thread (which never
    receives Ctrl-C), ``fn`` runs right there; under a SIGINT handler other than Python's default
    one, on the kernel thread (``on_kernel_thread``), the main thread waiting."""
    global _WATCH
    control = np.zeros(1, np.int64)
    if threading.current_thread() is not threading.main_thread():
        return fn(control)
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        return on_kernel_thread(fn, control)
    with _START_LOCK:
        if _WATCH is None:
            _WATCH = _CtrlCWatch()
    watch = _WATCH
    watch.control, watch.interrupted = control, False
    handler = signal.signal(signal.SIGINT, watch.note)
    try:
        previous = signal.set_wakeup_fd(watch.fd)
        try:
            watch.forward = previous
            out = fn(control)
        finally:
            signal.set_wakeup_fd(previous)
    finally:
        signal.signal(signal.SIGINT, handler)
        interrupted = watch.interrupted
        watch.control, watch.interrupted, watch.forward = None, False, -1
        if interrupted:  # a Ctrl-C wins over what fn raised
            raise KeyboardInterrupt
    return out
