"""Many points of one circuit structure in one compiled call, on all cores.

``run_batch`` takes one prepared circuit (its structure and generated code) and, per point, the
constants, the start, the valves' x_open and where the measured valve's fully open state starts;
the kernel's ``batch`` integrates the points on one thread per core and computes the metrics of
``analog.results.metrics`` in compiled code, so nothing per point but a row of numbers crosses
back into Python.

The threads are Python's, each running the serial kernel (which releases the GIL) over every
n-th point, not numba's ``parallel=True``: the parallel kernels' first compile took 2.2-2.6x
the serial ones' CPU seconds (89 against 40 for ``batch``, ``docs/benchmarks/cold_compile.md``),
at the same speed warm.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, fields
from typing import cast

import numpy as np

from analog.backends.compiled import kernel as kn
from analog.backends.compiled.backend import CompileWatch, Prepared, interruptible, step_control
from analog.backends.compiled.records import KernelStatus, status_message
from analog.backends.settings import CompiledSettings
from analog.circuit.elements.valve import Valve

MODES = {
    kn.M_FAILED: "failed",
    kn.M_OSCILLATION: "oscillation",
    kn.M_REGULATION: "regulation",
    kn.M_OPEN: "open",
    kn.M_CLOSED: "closed",
    kn.M_UNDETERMINED: "undetermined",
}
METHODS = {1: "dopri5", 2: "rosenbrock23", 3: "rodas4", 4: "dopri5 + rodas4 (stiff)"}
_METHOD_CODE = {"auto": 0, "dopri5": 1, "rosenbrock23": 2, "rodas4": 3}


def on_workers(work, n_workers: int, control: np.ndarray) -> None:
    """``work(w, n_workers)`` for every worker w in 0 .. n_workers - 1: worker 0 on this thread,
    the others on threads of their own, all joined before this returns or raises. Should one
    fail, ``control[0]`` (the kernels' stop flag) is set so that the others stop at their next
    step, and its exception raised; a Ctrl-C stops them all through the same flag (set by
    ``interruptible``'s watcher)."""
    errors: list[BaseException] = []

    def run(w: int) -> None:
        try:
            work(w, n_workers)
        except BaseException as exc:  # noqa: BLE001 -- raised on the calling thread
            control[0] = 1
            errors.append(exc)

    started: list[threading.Thread] = []
    try:
        for w in range(1, n_workers):
            t = threading.Thread(target=run, args=(w,), name=f"softvalve-batch-{w}", daemon=True)
            t.start()
            started.append(t)
        work(0, n_workers)
    except BaseException:
        control[0] = 1
        raise
    finally:
        for t in started:
            t.join()
    if errors:
        raise errors[0]


@dataclass
class BatchPoints:
    """Per point: constants K (points x constants), start Y0 (points x states), branch code,
    the valves' x_open SW_XO (points x valves, mm) and the measured valve's x_open and the
    position where its fully open state starts (mm; the kernel's ``x_min_open``: a steady
    state below it and above x_open is named regulation, from it open)."""

    K: np.ndarray
    Y0: np.ndarray
    codes: np.ndarray
    SW_XO: np.ndarray
    x_open: np.ndarray
    x_min_open: np.ndarray


def _subset(points: BatchPoints, rows: np.ndarray) -> BatchPoints:
    """The points ``rows`` of ``points`` (their own arrays)."""
    return BatchPoints(*(np.ascontiguousarray(getattr(points, f.name)[rows]) for f in fields(BatchPoints)))


def run_batch(
    p: Prepared,
    points: BatchPoints,
    duration_s: float,
    settings: CompiledSettings,
    valve: str,
    threshold_kpa: float,
    t_from_s: float | None = None,
    t_to_s: float | None = None,
) -> list[dict]:
    """One row per point: status, message, mode, period_s, n_cycles, dp_max_kpa, dp_min_kpa,
    dp_final_kpa, x_final_mm, steps, wall_s (this call's wall time shared out per point),
    the metrics over [t_from_s, t_to_s] (default: the second half) of valve ``valve``, with the
    metrics' oscillation threshold ``threshold_kpa`` (``results.metrics.OSCILLATION_THRESHOLD_KPA``,
    passed in: the metrics' layer sits above the back ends)."""
    v = cast(Valve, p.ode.circuit.element(valve))  # each batch metric names a valve
    names = p.ode.state_names
    i_in = names.index(f"p({v.inlet})")
    i_out = names.index(f"p({v.outlet})") if f"p({v.outlet})" in names else -1
    if i_out < 0 and v.outlet != "atm":
        raise ValueError(
            f"{valve}: its outlet {v.outlet} is a pressure-driven node; batch metrics need a state node or atm"
        )
    i_x = names.index(f"x({valve})")
    t_to = duration_s if t_to_s is None else t_to_s
    t_from = 0.5 * t_to if t_from_s is None else t_from_s
    stops = np.array(p.ode.circuit.breakpoints(duration_s), float)
    import numba  # loaded with the generated module already; imported here to keep this module light

    npts = points.K.shape[0]
    res = np.full((npts, 11), np.nan)
    n_workers = max(1, min(numba.get_num_threads(), npts))
    method = _METHOD_CODE[settings.method]
    # auto before the circuit's Jacobian and Rodas4 step are compiled: the points on stand-ins
    # first, and only those that reach a Rodas4 probe again with them (``kernel.AUTO_STANDIN``)
    standin = method == 0 and not p.module.rodas4_compiled()

    def run(rows: np.ndarray, pts: BatchPoints, code: int, control: np.ndarray) -> None:
        workers = max(1, min(n_workers, len(rows)))
        on_workers(
            lambda w, nw: p.module.batch(
                pts.Y0,
                pts.codes,
                float(duration_s),
                stops,
                p.ut,
                p.uv,
                p.un,
                pts.K,
                p.sw_idx,
                pts.SW_XO,
                p.n_turning,
                *step_control(settings, control),
                code,
                i_in,
                i_out,
                i_x,
                pts.x_open,
                pts.x_min_open,
                t_from,
                t_to,
                threshold_kpa,
                w,
                nw,
                rows,
                standin=code == -1,
            ),
            workers,
            control,
        )

    def run_all(control: np.ndarray) -> None:
        run(res, points, -1 if standin else method, control)
        again = np.flatnonzero(res[:, kn.B_STATUS] == KernelStatus.NEEDS_RODAS4)
        if standin and len(again):
            p.module.ready("batch")  # the circuit's jac and rodas, compiled before the workers start
            rows = np.full((len(again), 11), np.nan)
            run(rows, _subset(points, again), method, control)
            res[again] = rows

    t0 = time.perf_counter()
    with CompileWatch() as watch:
        p.module.ready("batch", standin)  # compiled here, before the workers start
        interruptible(run_all)
    wall = (time.perf_counter() - t0 - watch.seconds) / max(len(res), 1)  # a first compile is not a point's
    rows = []
    for r in res:
        ok = int(r[kn.B_STATUS]) == KernelStatus.OK
        n_cycles = r[kn.B_NCYC]
        rows.append(
            {
                "status": "ok" if ok else "failed",
                "message": "" if ok else f"compiled kernel: {status_message(int(r[kn.B_STATUS]))}",
                "mode": MODES[int(r[kn.B_MODE])],
                "period_s": float(r[kn.B_PERIOD]),
                "n_cycles": int(n_cycles) if n_cycles == n_cycles else 0,  # NaN: no cycle counted
                "dp_max_kpa": float(r[kn.B_DPMAX]),
                "dp_min_kpa": float(r[kn.B_DPMIN]),
                "dp_final_kpa": float(r[kn.B_DPFINAL]),
                "x_final_mm": float(r[kn.B_XFINAL]),
                "steps": int(r[kn.B_STEPS]),
                "wall_s": wall,
                "method": METHODS.get(int(r[kn.B_METHOD]), ""),
            }
        )
    return rows


#: ``basin_batch``'s codes of the methods (it does not switch: see ``kernel.basin_batch``)
_BASIN_METHOD = {"dopri5": 1, "rosenbrock23": 2, "rodas4": 3}


def frozen_inputs(p: Prepared, t_s: float) -> Prepared:
    """``p`` with every input held at its value at ``t_s`` (s): what ``run_basins`` needs, since
    it runs each point in pieces that each start at t = 0."""
    from dataclasses import replace

    n_in = len(p.ode.inputs)
    uv = np.array([[float(prof(t_s))] for prof in p.ode.inputs], float).reshape(n_in, 1)
    return replace(p, ut=np.zeros((n_in, 1)), uv=uv, un=np.ones(n_in, np.int64))


#: how often ``run_basins`` reports the points done, s (counting one column takes about 1 ms for
#: a million points, on a thread that sleeps in between)
PROGRESS_EVERY_S = 0.25


class _PointsDone:
    """While the ``with`` block runs, a daemon thread calls ``progress`` with the points of
    ``res`` done every ``PROGRESS_EVERY_S`` (the kernel writes a point's step count last, into
    its NaN-filled row), and once more after the block. Nothing at all when ``progress`` is None."""

    def __init__(self, res: np.ndarray, progress) -> None:
        self._res, self._progress = res, progress
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _report(self) -> None:
        self._progress(int(np.count_nonzero(~np.isnan(self._res[:, kn.A_STEPS]))))

    def _poll(self) -> None:
        while not self._stop.wait(PROGRESS_EVERY_S):
            self._report()

    def __enter__(self) -> _PointsDone:
        if self._progress is not None:
            self._thread = threading.Thread(target=self._poll, name="softvalve-basin-progress", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
            if exc[0] is None:
                self._report()


@dataclass
class BasinRows:
    """What ``run_basins`` returns per point: kernel status (``records.KernelStatus``), how it
    settled (``kernel.SETTLE_*``), the target index (steady or cycle target, -1 none), the
    section of the settling hit (valve j's upward x_open crossing, or len(valves) for the maxima
    of state 0; -1 none), the period between two hits of a cycle of its own (s), the time it
    settled or stopped (s), steps, the final state and the state at the settling hit
    (points x states, kPa and mm)."""

    status: np.ndarray
    kind: np.ndarray
    index: np.ndarray
    section: np.ndarray
    period_s: np.ndarray
    t_s: np.ndarray
    steps: np.ndarray
    y_final: np.ndarray
    y_section: np.ndarray
    wall_s: float


def run_basins(
    p: Prepared,
    Y0: np.ndarray,
    codes: np.ndarray,
    K: np.ndarray,
    SW_XO: np.ndarray,
    chunk_s: float,
    duration_s: float,
    settings: CompiledSettings,
    method: str,
    steady: np.ndarray,
    cycle_sections: np.ndarray,
    cycle_states: np.ndarray,
    tol: np.ndarray,
    threshold_kpa: float,
    progress=None,
) -> BasinRows:
    """Run every point (rows of Y0, codes, K, SW_XO) of one circuit structure until it settles
    or ``duration_s`` (s) has passed, checking every ``chunk_s`` (s), in one compiled call on
    all cores (``kernel.basin_batch``; Ctrl-C stops it). ``p``'s inputs must be constant
    (``frozen_inputs``); ``method``: dopri5, rosenbrock23 or rodas4. ``progress``: called with
    the number of points done every ``PROGRESS_EVERY_S`` (s) while the call runs, and once
    when it has returned."""
    if np.any(p.un > 1) and not np.all(p.uv == p.uv[:, :1]):
        raise ValueError("run_basins: the inputs must be constant (see frozen_inputs)")
    import numba  # loaded with the generated module already

    n = Y0.shape[1]
    npts = K.shape[0]
    res = np.full((npts, kn.A_COLUMNS + 2 * n), np.nan)
    n_workers = max(1, min(numba.get_num_threads(), npts))
    t0 = time.perf_counter()
    p.module.ready("basin_batch")  # compiled here, before the workers start
    with _PointsDone(res, progress):
        interruptible(
            lambda control: on_workers(
                lambda w, nw: p.module.basin_batch(
                    np.ascontiguousarray(Y0, float),
                    np.asarray(codes, np.int64),
                    float(chunk_s),
                    float(duration_s),
                    np.zeros(0),
                    p.ut,
                    p.uv,
                    p.un,
                    np.ascontiguousarray(K, float),
                    p.sw_idx,
                    np.ascontiguousarray(SW_XO, float),
                    p.n_turning,
                    *step_control(settings, control),
                    _BASIN_METHOD[method],
                    np.ascontiguousarray(steady, float).reshape(-1, n),
                    np.asarray(cycle_sections, np.int64),
                    np.ascontiguousarray(cycle_states, float).reshape(-1, n),
                    np.asarray(tol, float),
                    float(threshold_kpa),
                    w,
                    nw,
                    res,
                ),
                n_workers,
                control,
            )
        )
    wall = time.perf_counter() - t0
    c = kn.A_COLUMNS
    return BasinRows(
        res[:, kn.A_STATUS].astype(int),
        res[:, kn.A_KIND].astype(int),
        res[:, kn.A_INDEX].astype(int),
        res[:, kn.A_SECTION].astype(int),
        res[:, kn.A_PERIOD],
        res[:, kn.A_T],
        res[:, kn.A_STEPS].astype(np.int64),
        res[:, c : c + n],
        res[:, c + n : c + 2 * n],
        wall,
    )
