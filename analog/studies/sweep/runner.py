"""Running a sweep: every point of the grid one task on an executor, rows arriving as the tidy
table (``store``), one bad point never stopping the sweep.

Per-point status: ``ok``, ``failed`` (the back end failed, its message kept), ``invalid`` (the
point's parameters were refused, for example no stable equilibrium to start from), ``timeout``
and ``crashed`` (isolated runs, see ``isolation``), ``error`` (anything else, with its type).
A broken executor stops a sweep, and the points it lost stay pending.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeGuard

from analog.backends import registry
from analog.backends.result import OK
from analog.model.params import ParameterError, check_number
from analog.studies.sweep.cases import BatchedCase, SweepCase
from analog.studies.sweep.executors import close_pool, local_executor
from analog.studies.sweep.grid import check_grid, grid_points
from analog.studies.sweep.store import TABLE_NAME, csv_line, prepare_out, table_columns

INVALID = "invalid"
ERROR = "error"


def evaluate_point(
    case: SweepCase, values: Mapping[str, float], isolate: bool = False, timeout_s: float | None = None
) -> dict:
    """Run one point and return its row (axis values, status, message, metrics, pid).

    With ``isolate`` the point runs in this process's (this thread's) isolated worker, so a
    crash or a hang (past ``timeout_s``, s) becomes a row with status ``crashed``/``timeout``.
    """
    from analog.backends.isolation import CRASHED, TIMEOUT, WorkerCrashed, WorkerTimeout, process_worker

    row: dict[str, Any] = dict(values)
    try:
        point = case.with_values(values)
        if isolate:
            row.update(process_worker().call(_evaluate_case, point, timeout_s=timeout_s, label="the point"))
        else:
            row.update(point.evaluate())
    except ParameterError as exc:
        row.update(status=INVALID, message=str(exc))
    except WorkerTimeout as exc:
        row.update(status=TIMEOUT, message=str(exc))
    except WorkerCrashed as exc:
        row.update(status=CRASHED, message=str(exc))
    except Exception as exc:  # noqa: BLE001 -- one bad point must not stop the sweep; kept in the row
        row.update(status=ERROR, message=f"{type(exc).__name__}: {exc}")
    row["pid"] = os.getpid()
    return row


def _evaluate_case(case: SweepCase) -> dict:
    return case.evaluate()


def _run_chunk(case: SweepCase, chunk: list[tuple[int, dict]], isolate: bool, timeout_s: float | None) -> list[dict]:
    if batched(case, isolate):
        try:  # the whole chunk in one compiled call; point by point only if that is refused
            batch = case.evaluate_batch([values for _, values in chunk])
        except ParameterError:
            batch = None
        if batch is not None:
            return [{**values, **row, "pid": os.getpid(), "index": index} for (index, values), row in zip(chunk, batch)]
    rows = []
    for index, values in chunk:
        row = evaluate_point(case, values, isolate, timeout_s)
        row["index"] = index
        rows.append(row)
    return rows


@dataclass
class SweepResult:
    """Rows of a sweep (ordered by index), and what this call did: points run now
    (``n_run``), found done in ``out`` (``n_resumed``), lost to a broken executor
    (``n_pending``), the wall time (s) of the run phase and the throughput (points/s)."""

    columns: list[str]
    rows: list[dict]
    n_run: int
    n_resumed: int
    n_pending: int
    wall_s: float
    interrupted: bool = False

    @property
    def runs_per_s(self) -> float:
        """Points run by this call per second of wall time."""
        return self.n_run / self.wall_s if self.wall_s > 0 else float("nan")

    def status_counts(self) -> dict[str, int]:
        """How many rows have each status."""
        counts: dict[str, int] = {}
        for r in self.rows:
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        return counts


#: grids of this many points to run or more are announced on stderr before they start
LARGE_SWEEP_POINTS = 10_000
#: points per compiled call when the sweep's back end runs batches (``compiled``): 256 ran a
#: 10 000-point map 4 % faster than 64 in four interleaved rounds (fewer calls, and less of
#: each call waiting for its slower thread); a Ctrl-C leaves at most one chunk to run again
BATCH_CHUNK = 256


def _as_finished(pending: set[Future]):
    """The futures of ``pending`` (a set it empties) in groups, as they finish."""
    while pending:
        finished, rest = wait(pending, return_when=FIRST_COMPLETED)
        pending.difference_update(finished)
        yield finished


def _run_here(case, chunk, isolate: bool, timeout_s: float | None) -> list[Future]:
    """One chunk run in this thread, as a finished future (the shape ``_as_finished`` yields)."""
    fut: Future = Future()
    try:
        fut.set_result(_run_chunk(case, chunk, isolate, timeout_s))
    except Exception as exc:  # noqa: BLE001 -- reported as a lost task, as an executor's would be
        fut.set_exception(exc)
    return [fut]


def batched(case, isolate: bool) -> TypeGuard[BatchedCase]:
    """True when the points of ``case`` run as compiled batches: its back end runs batches
    (``registry.Backend.batches``), the case has ``evaluate_batch`` and the points are not isolated."""
    name = getattr(case, "backend", None)
    return (
        name in registry.names() and registry.backend(name).batches and hasattr(case, "evaluate_batch") and not isolate
    )


def _checked(
    case: SweepCase, grid: Mapping[str, Sequence[float]], timeout_s: float | None, chunk_size: int | None, isolate: bool
) -> tuple[dict, float | None, int]:
    """The grid, the time limit (s) and the chunk size of a sweep once checked, refused with a
    ParameterError before anything runs."""
    grid = check_grid(case, grid)
    if timeout_s is not None and batched(case, False):
        raise ParameterError(
            "timeout: the compiled back end bounds a run by its max_steps, not by a time "
            "limit in a worker process; leave out --timeout/--isolate for it"
        )
    if timeout_s is not None:
        timeout_s = check_number("timeout_s", timeout_s, positive=True)
    if chunk_size is None:  # compiled batches amortise their call over many points
        chunk_size = BATCH_CHUNK if batched(case, isolate) else 1
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ParameterError(f"chunk_size: must be a whole number >= 1, got {chunk_size!r}")
    # A value the case refuses on its own is a user error: refuse it before anything runs. Each
    # axis value is checked once against the base point (a 10^6-point grid of a few axes costs
    # a few checks, not 10^6 of ~1 ms); a combination refused only together becomes that
    # point's row with status invalid (``evaluate_point``), as one bad point never stops a sweep.
    for name, values in grid.items():
        for value in values:
            try:
                case.with_values({name: value})
            except ParameterError as exc:
                raise ParameterError(f"grid {name}={value:g}: {exc}") from None
    return grid, timeout_s, chunk_size


def run_sweep(
    case: SweepCase,
    grid: Mapping[str, Sequence[float]],
    *,
    out: str | Path | None = None,
    executor: Executor | None = None,
    workers: int | None = None,
    isolate: bool = False,
    timeout_s: float | None = None,
    retry_failed: bool = False,
    restart: bool = False,
    chunk_size: int | None = None,
    progress: bool | None = None,
) -> SweepResult:
    """Run ``case`` at every point of ``grid`` and return the table.

    ``executor``: any concurrent.futures.Executor (a Dask ``Client.get_executor()`` works);
    None makes a local process pool of ``workers`` and shuts it down at the end. ``out``: the
    folder of the resumable table (see the module doc); ``retry_failed`` re-runs rows whose
    status is not ``ok``; ``restart`` discards what ``out`` held. ``isolate``/``timeout_s``:
    run each point in an isolated worker process with that limit (s). ``chunk_size`` points
    go to the executor per task (more per task: less overhead, coarser progress; default 1,
    or ``BATCH_CHUNK`` for the compiled back end, whose chunks run as one call on all cores). ``progress``:
    a tqdm bar on stderr (default: when stderr is a terminal).
    """
    grid, timeout_s, chunk_size = _checked(case, grid, timeout_s, chunk_size, isolate)
    points = grid_points(grid)
    columns = table_columns(grid)
    meta = {"case": case.describe(), "grid": {k: list(v) for k, v in grid.items()}, "columns": columns}

    done: dict[int, dict] = {}
    table = None
    if out is not None:
        from analog.results.files import SWEEP_FILES, check_out_folder

        # the rule of every --out: a new folder or a sweep's own, never one with other files in it
        out = check_out_folder(out, SWEEP_FILES, "sweep", written_in_place=True)
        done = prepare_out(out, meta, columns, restart)
    todo = [(i, v) for i, v in enumerate(points) if i not in done or (retry_failed and done[i].get("status") != OK)]
    n_resumed = len(points) - len(todo)
    chunks = [todo[k : k + chunk_size] for k in range(0, len(todo), chunk_size)]
    if len(todo) >= LARGE_SWEEP_POINTS:  # hours of work may follow: say so, bar or no bar
        print(
            f"sweep: running {len(todo)} points ({n_resumed} found done) in {len(chunks)} tasks; with "
            "--out, Ctrl-C stops and the same command continues",
            file=sys.stderr,
            flush=True,
        )

    own_executor = executor is None
    # a compiled case runs each chunk on all cores inside one call, fed from this (the main)
    # thread: a Ctrl-C then reaches the kernel's stop flag, or ends a compile at once, and no
    # executor thread is left running for the interpreter to join at exit
    inline = own_executor and batched(case, isolate)
    if own_executor and chunks and not inline:
        executor = local_executor(workers)
    if progress is None:
        progress = sys.stderr.isatty()
    from tqdm import tqdm

    bar = tqdm(
        total=len(points), initial=n_resumed, unit="pt", disable=not progress, file=sys.stderr, dynamic_ncols=True
    )
    fresh: dict[int, dict] = {}
    counts: dict[str, int] = {}
    interrupted = False
    lost = 0
    t0 = time.perf_counter()
    pending: set[Future] = set()
    if out is not None:  # opened last, right before the try that closes it
        table = open(out / TABLE_NAME, "a", encoding="utf-8")
    try:
        if inline:
            pending = set()
            arrivals = (_run_here(case, c, isolate, timeout_s) for c in chunks)
        else:
            # no executor of its own only when there are no chunks
            pending = (
                {executor.submit(_run_chunk, case, c, isolate, timeout_s) for c in chunks}
                if executor is not None
                else set()
            )
            arrivals = _as_finished(pending)
        for finished in arrivals:
            for fut in finished:
                try:
                    rows = fut.result()
                except Exception as exc:  # noqa: BLE001 -- executor broke (worker died): points stay pending
                    lost += 1
                    if lost == 1:  # a broken pool fails every pending task: say it once
                        bar.write(
                            f"sweep: a task was lost ({type(exc).__name__}: {exc}); its points "
                            "stay pending (--isolate keeps a crash inside one point)"
                        )
                    continue
                for row in rows:
                    fresh[row["index"]] = row
                    counts[row["status"]] = counts.get(row["status"], 0) + 1
                    if table is not None:
                        table.write(csv_line(columns, row))
                        table.flush()
                bar.update(len(rows))
                bar.set_postfix(counts, refresh=False)
    except KeyboardInterrupt:
        interrupted = True
        for fut in pending:
            fut.cancel()
    finally:
        wall = time.perf_counter() - t0
        bar.close()
        if table is not None:
            table.close()
        if own_executor and executor is not None:
            close_pool(executor, wait=not interrupted)
    rows_by_index = {**done, **fresh}
    rows = [rows_by_index[i] for i in sorted(rows_by_index)]
    return SweepResult(columns, rows, len(fresh), n_resumed, len(points) - len(rows_by_index), wall, interrupted)
