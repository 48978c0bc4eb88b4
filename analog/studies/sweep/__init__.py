"""Parameter sweeps on any ``concurrent.futures.Executor``, with a tidy table written as it goes.

A sweep is a *case* (what one point runs) and a *grid* (axis name -> values). Every point of the
grid's Cartesian product is one task; tasks run on an executor: local processes by default, a
Dask cluster's ``Client.get_executor()`` when asked (``executor_for``), or any other
``concurrent.futures.Executor``. Results arrive as rows of a tidy table (one row per point:
index, axis values, status, message, the run's metrics, wall time).

Resumable output: with ``out``, the folder holds ``sweep.json`` (the case and the grid, written
once, atomically) and ``points.csv`` (one line appended and flushed per finished point). Run the
same sweep again into the same folder and only the points missing from ``points.csv`` run; a
line cut short by a kill is dropped on resume (the table is rewritten atomically first).
A different sweep into the same folder is refused rather than mixed in.

Per-point status: ``ok``, ``failed`` (the back end failed, its message kept), ``invalid`` (the
point's parameters were refused, for example no stable equilibrium to start from), ``timeout``
and ``crashed`` (isolated runs, see ``isolation``), ``error`` (anything else, with its type).
One bad point never stops a sweep; a broken executor does, and the points it lost stay pending.

A case is any picklable object with ``axes()``, ``with_values(values)``, ``evaluate()`` and
``describe()`` (``SweepCase``). ``SingleValveCase`` is the single-valve circuit; ``SceneCase``
is a scene (built-in or ``.toml``) with valve fields as axes (``valve__damping``).

The modules, one job each: ``cases`` (what a point runs), ``grid`` (the axes and their points),
``store`` (the resumable table), ``executors`` (where points run), ``runner`` (``run_sweep``).
This package re-exports what the command line, the studies and the tests use.
"""

from analog.studies.sweep.cases import (
    METRIC_COLUMNS,
    SCENE_AXIS_SEP,
    SceneCase,
    SingleValveCase,
    SweepCase,
    circuit_batch_rows,
)
from analog.studies.sweep.executors import executor_for, local_executor
from analog.studies.sweep.grid import AXIS_NAME, MAX_POINTS, check_grid, grid_points, parse_axis
from analog.studies.sweep.runner import (
    BATCH_CHUNK,
    ERROR,
    INVALID,
    LARGE_SWEEP_POINTS,
    SweepResult,
    evaluate_point,
    run_sweep,
)
from analog.studies.sweep.store import META_NAME, STATUS_COLUMNS, TABLE_NAME, csv_line, read_table, table_columns

__all__ = [
    "AXIS_NAME",
    "BATCH_CHUNK",
    "ERROR",
    "INVALID",
    "LARGE_SWEEP_POINTS",
    "MAX_POINTS",
    "META_NAME",
    "METRIC_COLUMNS",
    "SCENE_AXIS_SEP",
    "STATUS_COLUMNS",
    "TABLE_NAME",
    "SceneCase",
    "SingleValveCase",
    "SweepCase",
    "SweepResult",
    "check_grid",
    "circuit_batch_rows",
    "csv_line",
    "evaluate_point",
    "executor_for",
    "grid_points",
    "local_executor",
    "parse_axis",
    "read_table",
    "run_sweep",
    "table_columns",
]
