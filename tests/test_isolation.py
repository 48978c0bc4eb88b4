"""Isolation: an ngspice crash, abort or hang in a worker process comes back as a status and a
message, and the caller's process carries on."""

from __future__ import annotations

import ctypes
import os
import time

import numpy as np
import pytest

from analog.backends.isolation import CRASHED, TIMEOUT, Worker, WorkerCrashed, WorkerTimeout
from analog.model.params import ParameterError, ValveSystem, preset
from analog.backends.result import OK
from analog.backends.settings import SpiceSettings
from analog.backends.simulate import simulate_valve
from analog.scenes.single_valve import start_state

#: Loose, fast settings: these tests are about the process around ngspice, not accuracy.
FAST = SpiceSettings(reltol=1e-3, tstep_s=1e-2, tmax_s=None)
#: Settings that make a transient take far longer than any limit here (3e7 forced steps in 3 s): a real ngspice "hang".
HANG = SpiceSettings(
    tstep_s=1e-7, tmax_s=1e-7
)  # 3 s at 1e-7 s steps: minutes of ngspice work, under the 4 GB size limit
HANG_S = 3.0
#: Slack on a time limit for killing and reaping the worker on a loaded machine, s.
KILL_SLACK_S = 3.0

#: Code that segfaults inside libngspice itself: ngSpice_Circ dereferences its NULL argument.
NGSPICE_SEGFAULT = """
from analog.backends.spice.runner import NgspiceSession
session = NgspiceSession.get()
session._shared._ngspice_shared.ngSpice_Circ(session._null)
"""


@pytest.fixture(scope="module")
def oscillator():
    system = ValveSystem(preset("initial", damping=20.0), 4.0)
    return system, start_state(system, "closed")


@pytest.fixture()
def worker():
    """A worker ready for SPICE runs (analog and libngspice loaded at start)."""
    with Worker(timeout_s=30.0) as w:
        yield w


@pytest.fixture()
def bare():
    """A worker that loads nothing at start: quick to restart, for the process mechanics."""
    with Worker(timeout_s=30.0, preload=False) as w:
        yield w


@pytest.mark.spice
def test_isolated_run_equals_in_process_run(oscillator, worker):
    system, start = oscillator
    here = simulate_valve(system, start, 5.0, "spice", settings={"spice": FAST})
    there = simulate_valve(system, start, 5.0, "spice", isolate=True, settings={"spice": FAST}, worker=worker)
    assert there.status == OK and worker.pid not in (None, os.getpid())
    # ngspice is deterministic: the same netlist must give the same numbers bit for bit.
    for name in ("t_s", "dp_kpa", "x_mm", "q_out_slpm"):
        assert np.array_equal(getattr(here, name), getattr(there, name)), name


@pytest.mark.spice
def test_segfault_inside_ngspice_is_a_crashed_result_and_the_worker_restarts(oscillator, worker):
    with pytest.raises(WorkerCrashed, match="SIGSEGV"):
        worker.call(exec, NGSPICE_SEGFAULT)
    system, start = oscillator
    after = simulate_valve(system, start, 2.0, "spice", isolate=True, settings={"spice": FAST}, worker=worker)
    assert after.status == OK and worker.starts == 2


@pytest.mark.parametrize(
    "fn, args, expected",
    [
        (os.abort, (), r"SIGABRT \(signal 6\)"),
        (ctypes.string_at, (0,), r"SIGSEGV \(signal 11\)"),
        (os._exit, (3,), "exited with status 3"),
    ],
)
def test_abort_crash_and_exit_are_named(bare, fn, args, expected):
    with pytest.raises(WorkerCrashed, match=expected):
        bare.call(fn, *args)
    assert bare.call(os.getpid) != os.getpid() and bare.starts == 2  # a fresh child serves the next call


@pytest.mark.spice
def test_crash_becomes_a_result_with_status_and_message(oscillator, monkeypatch, worker):
    system, start = oscillator
    # Let the worker "run" a segfault where simulate would run: the Result must say crashed.
    monkeypatch.setattr(worker, "call", lambda *a, **k: Worker.call(worker, exec, NGSPICE_SEGFAULT))
    r = simulate_valve(system, start, 2.0, "spice", isolate=True, settings={"spice": FAST}, worker=worker)
    assert r.status == CRASHED and "SIGSEGV" in r.message and not r.ok and len(r.t_s) == 0


@pytest.mark.spice
def test_ngspice_hang_is_killed_at_the_time_limit(oscillator, worker):
    system, start = oscillator
    limit = 1.5
    worker.call(os.getpid)  # start the child first: the limit bounds the call, not the start-up
    t0 = time.perf_counter()
    r = simulate_valve(system, start, HANG_S, "spice", {"spice": HANG}, isolate=True, timeout_s=limit, worker=worker)
    elapsed = time.perf_counter() - t0
    assert r.status == TIMEOUT and f"{limit:g} s" in r.message
    assert limit <= elapsed < limit + KILL_SLACK_S
    assert worker.pid is None  # the hung child was killed, not left running


def test_exceptions_of_the_function_come_back_as_themselves(bare):
    with pytest.raises(ValueError, match="invalid literal"):
        bare.call(int, "not a number")
    with pytest.raises(ParameterError, match="damping"):
        bare.call(preset, "initial", damping=-1.0)
    assert bare.starts == 1  # an exception is not a crash: the same child goes on


def test_bad_timeout_is_refused(oscillator):
    system, start = oscillator
    for bad in (0.0, -1.0, float("nan"), "5"):
        with pytest.raises(ParameterError, match="timeout_s"):
            simulate_valve(system, start, 1.0, "spice", isolate=True, timeout_s=bad)


def test_sleep_past_the_limit_raises_timeout(bare):
    with pytest.raises(WorkerTimeout, match="time limit of 0.5 s"):
        bare.call(time.sleep, 30, timeout_s=0.5)
    assert bare.call(sum, [1, 2, 3]) == 6 and bare.starts == 2


@pytest.mark.spice
def test_simulate_timeout_flag_turns_a_hang_into_a_status(capsys):
    import json

    from analog.cli.main import main
    from analog.backends.isolation import close_workers

    try:
        rc = main(
            [
                "simulate",
                "--backend",
                "spice",
                "--duration",
                "3",
                "--tstep",
                "1e-7",
                "--tmax",
                "1e-7",
                "--timeout",
                "1.5",
                "--json",
            ]
        )
    finally:
        close_workers()
    (row,) = json.loads(capsys.readouterr().out)["runs"]
    assert rc == 1 and row["status"] == TIMEOUT and "time limit of 1.5 s" in row["message"]
