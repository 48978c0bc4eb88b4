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
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import re
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from analog.results.files import write_atomic
from analog.model.vocabulary import ALIASES, VALVE_FIELDS
from analog.model.params import C0_DEFAULT, PRESETS, ParameterError, ValveSystem, check_number, preset
from analog.backends.result import OK
from analog.backends.settings import CompiledSettings, ScipySettings, SpiceSettings
# the compiled batch of circuits of one structure, with modes named as every back end names them
from analog.analysis.batch_modes import batch_rows, circuit_batch_rows

#: Axis names: lower-case identifiers only (they become CSV headers and parameter names, and
#: must never carry text into a netlist).
AXIS_NAME = re.compile(r"^[a-z][a-z0-9_]{0,39}$")
#: Largest grid accepted (points); a typo such as 1e6 values per axis is refused, not started.
MAX_POINTS = 1_000_000

INVALID = "invalid"
ERROR = "error"
METRIC_COLUMNS = ("mode", "period_s", "n_cycles", "dp_max_kpa", "dp_min_kpa", "dp_final_kpa",
                  "x_final_mm", "steps", "wall_s")
STATUS_COLUMNS = ("status", "message")
TABLE_NAME = "points.csv"
META_NAME = "sweep.json"


class SweepCase(Protocol):
    """What a sweep needs of a case (single valve now, scenes later)."""

    def axes(self) -> tuple[str, ...]:
        """Names that can be swept."""

    def with_values(self, values: Mapping[str, float]) -> SweepCase:
        """A copy with the named quantities replaced; raises ParameterError when refused."""

    def evaluate(self) -> dict:
        """Run the point; a dict with ``status``, ``message`` and the METRIC_COLUMNS."""

    def describe(self) -> dict:
        """JSON-safe description (identifies the sweep for resuming)."""


# -- the single-valve case --------------------------------------------------------------------
_SYSTEM_AXES = ("q_in_slpm", "c0", "duration_s")
_VALVE_AXES = VALVE_FIELDS


@dataclass(frozen=True)
class SingleValveCase:
    """One run of the paper's single-valve circuit: preset ``model`` with valve ``overrides``
    (field -> value), inflow ``q_in_slpm`` (SLPM), chamber ``c0`` (SLPM*s/kPa), ``start``
    (``closed`` or ``equilibrium``, optionally overridden by ``dp0_kpa``/``x0_mm``),
    ``duration_s`` (s), ``backend`` and its settings. Validated on construction."""

    model: str = "initial"
    overrides: tuple[tuple[str, float], ...] = ()
    q_in_slpm: float = 4.0
    c0: float = C0_DEFAULT
    start: str = "closed"
    dp0_kpa: float | None = None
    x0_mm: float | None = None
    duration_s: float = 30.0
    backend: str = "spice"
    spice: SpiceSettings = field(default_factory=SpiceSettings)
    scipy: ScipySettings = field(default_factory=ScipySettings)
    compiled: CompiledSettings = field(default_factory=CompiledSettings)

    def __post_init__(self) -> None:
        from analog.backends.simulate import BACKENDS
        if self.model not in PRESETS:
            raise ParameterError(f"model: unknown preset {self.model!r}; known: {sorted(PRESETS)}")
        if self.start not in ("closed", "equilibrium"):
            raise ParameterError(f"start: expected 'closed' or 'equilibrium', got {self.start!r}")
        if self.backend not in BACKENDS:
            raise ParameterError(f"backend: expected one of {BACKENDS}, got {self.backend!r}")
        if (not isinstance(self.spice, SpiceSettings) or not isinstance(self.scipy, ScipySettings)
                or not isinstance(self.compiled, CompiledSettings)):
            raise ParameterError("settings: expected SpiceSettings, ScipySettings and CompiledSettings")
        object.__setattr__(self, "overrides", tuple(sorted(dict(self.overrides).items())))
        object.__setattr__(self, "duration_s", check_number("duration_s", self.duration_s, positive=True))
        for name in ("dp0_kpa", "x0_mm"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, check_number(name, getattr(self, name)))
        self.system()  # validates the model, the overrides, q_in and c0

    def axes(self) -> tuple[str, ...]:
        """The valve fields, ``q_in_slpm``, ``c0`` and ``duration_s``."""
        return _SYSTEM_AXES + _VALVE_AXES

    def system(self) -> ValveSystem:
        """The validated ValveSystem of this case."""
        return ValveSystem(preset(self.model, **dict(self.overrides)), self.q_in_slpm, self.c0)

    def with_values(self, values: Mapping[str, float]) -> SingleValveCase:
        """A copy with the named quantities replaced (valve fields go to ``overrides``)."""
        direct = {k: v for k, v in values.items() if k in _SYSTEM_AXES}
        valve = {k: v for k, v in values.items() if k in _VALVE_AXES}
        unknown = sorted(set(values) - set(direct) - set(valve))
        if unknown:
            raise ParameterError(f"grid: unknown axis {unknown}; known: {sorted(self.axes())}")
        return replace(self, overrides=tuple({**dict(self.overrides), **valve}.items()), **direct)

    def evaluate(self) -> dict:
        """Run the point and summarise it (metrics over the last half of the run)."""
        from analog.results.metrics import compute_metrics
        from analog.backends.simulate import simulate_valve
        from analog.scenes.single_valve import start_state

        system = self.system()
        start = start_state(system, self.start, self.dp0_kpa, self.x0_mm)
        result = simulate_valve(system, start, self.duration_s, self.backend, self.spice, self.scipy,
                                compiled=self.compiled)
        m = compute_metrics(result, system.valve)
        return {"status": result.status, "message": result.message, "mode": m.mode,
                "period_s": m.period_s, "n_cycles": m.n_cycles, "dp_max_kpa": m.dp_max_kpa,
                "dp_min_kpa": m.dp_min_kpa, "dp_final_kpa": m.dp_final_kpa, "x_final_mm": m.x_final_mm,
                "steps": result.stats.get("steps"), "wall_s": result.wall_s}

    def evaluate_batch(self, points: list[Mapping[str, float]]) -> list[dict]:
        """Rows of many points in one compiled call (``backends/compiled/batch.py``): the same
        circuit structure, the points' numbers put into its constants by their labels
        (``element.field``), the metrics computed in compiled code. For ``backend="compiled"``."""
        from analog.backends.compiled.backend import prepare
        from analog.circuit.single_valve import CHAMBER_NODE, INFLOW, VALVE, single_valve_circuit
        from analog.model.numeric import ValveFunctions
        from analog.scenes.single_valve import start_state

        cases = [self.with_values(v) for v in points]
        systems = [c.system() for c in cases]
        starts = [start_state(s, c.start, c.dp0_kpa, c.x0_mm) for s, c in zip(systems, cases)]
        base = single_valve_circuit(systems[0], starts[0])
        prep = prepare(base)
        labels = base.symbols_and_laws[0].constant_labels
        if (len(set(c.duration_s for c in cases)) != 1
                or any(s.valve.piecewise != systems[0].valve.piecewise for s in systems)):
            raise ParameterError("batch: the points of one compiled call need one duration and one model structure")

        def value(label, system):
            element, _, fld = label.partition(".")
            if element == INFLOW:
                return system.q_in_slpm
            if element == CHAMBER_NODE:
                return system.c0
            if element == VALVE:
                return getattr(system.valve, fld)
            raise ParameterError(f"batch: no value for constant {label!r}")

        K = np.array([[value(lb, s) for lb in labels] for s in systems], float)
        Y0 = np.array([[st.dp_kpa, st.x_mm] for st in starts], float)
        xo = np.array([s.valve.x_open_mm for s in systems], float)
        # open above x_open; exactly on it, open when the closed field pushes the dome up
        # (Delta p above the spring pressure there), as CircuitOde.initial_branches decides
        codes = np.array([int(st.x_mm > x or (st.x_mm == x and st.dp_kpa > float(
            ValveFunctions(s.valve).spring_pressure_kpa(x)))) for st, x, s in zip(starts, xo, systems)], np.int64)
        return batch_rows(prep, K, Y0, codes, xo[:, None].copy(), [s.valve for s in systems], cases[0].duration_s,
                           self.compiled, VALVE)

    def describe(self) -> dict:
        """JSON description: every field, settings included."""
        d = asdict(self)
        d["overrides"] = dict(self.overrides)
        d["case"] = type(self).__name__
        return d


# -- a scene as a case -----------------------------------------------------------------------
#: Separator of a scene axis: ``<valve element>__<ValveParams field>`` (element names never hold
#: a double underscore, see ``model.checks``).
SCENE_AXIS_SEP = "__"


def _load_scene_cached(source: str):
    from functools import lru_cache

    global _scene_loader
    if _scene_loader is None:
        from analog.scenes.scene import load_scene
        _scene_loader = lru_cache(maxsize=16)(load_scene)
    return _scene_loader(source)


_scene_loader = None


def _scene_data_cached(source: str):
    """(TOML table, source, folder) of a scene, read once per process (``load_scene_data``)."""
    from functools import lru_cache

    global _scene_data_loader
    if _scene_data_loader is None:
        from analog.scenes.scene import load_scene_data
        _scene_data_loader = lru_cache(maxsize=16)(load_scene_data)
    return _scene_data_loader(source)


_scene_data_loader = None


@dataclass(frozen=True)
class SceneCase:
    """One run of a scene (built-in name or ``.toml`` path) with valve fields replaced.

    Axes: ``<valve>__<field>`` for every valve element of the scene and every ValveParams field
    (e.g. ``valve__damping``), and ``duration_s`` (None: the scene's own). The metrics are those
    of valve ``valve`` (default: the scene's first valve) over the last half of the run. An axis
    value is the valve's parameter as if the scene's ``set`` table held it: a damping schedule
    keeps its pulses' values and takes the axis value outside them.
    """

    scene: str
    overrides: tuple[tuple[str, float], ...] = ()
    duration_s: float | None = None
    backend: str = "spice"
    valve: str | None = None
    spice: SpiceSettings | None = None   # None: the scene's own solver settings
    scipy: ScipySettings | None = None
    compiled: CompiledSettings | None = None   # None: the scene's own [solver.compiled]

    def __post_init__(self) -> None:
        from analog.backends.simulate import BACKENDS
        if self.backend not in BACKENDS:
            raise ParameterError(f"backend: expected one of {BACKENDS}, got {self.backend!r}")
        if self.duration_s is not None:
            object.__setattr__(self, "duration_s", check_number("duration_s", self.duration_s, positive=True))
        object.__setattr__(self, "overrides", tuple(sorted(dict(self.overrides).items())))
        valves = self._valves()
        if not valves:
            raise ParameterError(f"scene: {self.scene!r} has no valve to measure")
        if self.valve is not None and self.valve not in valves:
            raise ParameterError(f"valve: scene {self.scene!r} has no valve {self.valve!r}; valves: {sorted(valves)}")
        self.build()  # validates the overrides

    def _valves(self) -> dict:
        from analog.circuit.elements import Valve
        return {e.name: e for e in _load_scene_cached(self.scene).circuit.elements if isinstance(e, Valve)}

    def axes(self) -> tuple[str, ...]:
        """``duration_s`` and ``<valve>__<field>`` for each valve of the scene."""
        return ("duration_s",) + tuple(f"{v}{SCENE_AXIS_SEP}{f}" for v in self._valves() for f in _VALVE_AXES)

    def with_values(self, values: Mapping[str, float]) -> SceneCase:
        """A copy with the named quantities replaced."""
        unknown = sorted(set(values) - set(self.axes()))
        if unknown:
            raise ParameterError(f"grid: unknown axis {unknown}; known: {sorted(self.axes())}")
        rest = {k: v for k, v in values.items() if k != "duration_s"}
        duration = values.get("duration_s", self.duration_s)
        return replace(self, overrides=tuple({**dict(self.overrides), **rest}.items()), duration_s=duration)

    def build(self):
        """The scene with the valve overrides applied (validated by ValveParams)."""
        scene = _load_scene_cached(self.scene)
        per_valve: dict[str, dict[str, float]] = {}
        for key, value in self.overrides:
            name, _, fld = key.partition(SCENE_AXIS_SEP)
            per_valve.setdefault(name, {})[fld] = value
        unknown = sorted(set(per_valve) - set(self._valves()))
        if unknown:
            raise ParameterError(f"overrides: scene {self.scene!r} has no valve {unknown}")
        if not per_valve:
            return scene
        # The values go into the valve's `set` table and the scene is read again, as if its file
        # said them: what the scene builds from a valve parameter (a damping schedule's level
        # outside its pulses, an [initial] equilibrium) then follows the axis (docs/scenes.md).
        from analog.scenes.scene import parse_scene
        data, source, folder = _scene_data_cached(self.scene)
        specs = [dict(spec, set={**spec.get("set", {}), **per_valve[spec["name"]]})
                 if spec.get("kind") == "valve" and spec.get("name") in per_valve else spec
                 for spec in data["elements"]]
        return parse_scene({**data, "elements": specs}, source, folder)

    def evaluate(self) -> dict:
        """Run the scene on the back end; metrics of the measured valve over the last half."""
        from analog.scenes.run import run_scene
        from analog.results.metrics import compute_metrics

        scene = self.build()
        result = run_scene(scene, (self.backend,), duration_s=self.duration_s, spice=self.spice,
                           scipy=self.scipy, compiled=self.compiled)[self.backend]
        name = self.valve or next(iter(self._valves()))
        valve = scene.circuit.element(name)
        m = compute_metrics(result.valve(valve.name), valve.valve)
        return {"status": result.status, "message": result.message, "mode": m.mode,
                "period_s": m.period_s, "n_cycles": m.n_cycles, "dp_max_kpa": m.dp_max_kpa,
                "dp_min_kpa": m.dp_min_kpa, "dp_final_kpa": m.dp_final_kpa, "x_final_mm": m.x_final_mm,
                "steps": result.stats.get("steps"), "wall_s": result.wall_s}

    def evaluate_batch(self, points: list[Mapping[str, float]]) -> list[dict]:
        """Rows of many points in one compiled call (``circuit_batch_rows``): the scene with each
        point's valve fields, one structure, the measured valve's metrics over the last half.
        For ``backend="compiled"``."""
        cases = [self.with_values(v) for v in points]
        scenes = [c.build() for c in cases]
        durations = {c.duration_s or scenes[0].duration_s for c in cases}
        if len(durations) != 1:
            raise ParameterError("batch: the points of one compiled call need one duration")
        compiled = scenes[0].compiled if self.compiled is None else self.compiled   # as run_scene
        return circuit_batch_rows([sc.circuit for sc in scenes], durations.pop(), compiled,
                                  self.valve or next(iter(self._valves())))

    def describe(self) -> dict:
        """JSON description: the scene, the overrides, the run."""
        return {"case": type(self).__name__, "scene": self.scene, "overrides": dict(self.overrides),
                "duration_s": self.duration_s, "backend": self.backend, "valve": self.valve,
                "spice": None if self.spice is None else asdict(self.spice),
                "scipy": None if self.scipy is None else asdict(self.scipy),
                "compiled": None if self.compiled is None else asdict(self.compiled)}


# -- grids ------------------------------------------------------------------------------------
def check_grid(case: SweepCase, grid: Mapping[str, Sequence[float]]) -> dict[str, tuple[float, ...]]:
    """The grid with names resolved (aliases) and every value checked: names must match
    AXIS_NAME and be axes of the case, values finite numbers, at least one per axis, at most
    MAX_POINTS points in all. Raises ParameterError naming the axis and the value."""
    if not grid:
        raise ParameterError("grid: give at least one axis, e.g. damping=10,20,40")
    out: dict[str, tuple[float, ...]] = {}
    known = set(case.axes())
    for raw, values in grid.items():
        if not isinstance(raw, str) or not AXIS_NAME.match(raw):
            raise ParameterError(f"grid: axis name {raw!r} is not a lower-case identifier "
                                 f"(pattern {AXIS_NAME.pattern})")
        name = ALIASES.get(raw, raw)
        if name not in known:
            aliases = {a for a, target in ALIASES.items() if target in known}
            raise ParameterError(f"grid: unknown axis {raw!r}; known: {sorted(known | aliases)}")
        if name in out:
            raise ParameterError(f"grid: axis {name!r} given twice")
        if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
            raise ParameterError(f"grid: axis {name!r} needs a list of numbers, got {values!r}")
        checked = tuple(check_number(f"grid {name}", v) for v in values)
        if not checked:
            raise ParameterError(f"grid: axis {name!r} has no values")
        out[name] = checked
    n = math.prod(len(v) for v in out.values())
    if n > MAX_POINTS:
        raise ParameterError(f"grid: {n} points is more than the {MAX_POINTS} allowed; split it into "
                             "sweeps of fewer points (one per value of an axis, each with its own --out)")
    return out


def grid_points(grid: Mapping[str, Sequence[float]]) -> list[dict[str, float]]:
    """The grid's points in row-major order (the last axis varies fastest)."""
    names = list(grid)
    return [dict(zip(names, combo)) for combo in itertools.product(*(grid[n] for n in names))]


def parse_axis(text: str) -> tuple[str, tuple[float, ...]]:
    """``NAME=v1,v2,...`` or ``NAME=START:STOP:N`` (linear) or ``NAME=START:STOP:N:log``."""
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not spec.strip():
        raise ParameterError(f"grid: expected NAME=v1,v2,... or NAME=START:STOP:N[:log], got {text!r}")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3].strip() not in ("lin", "log")):
            raise ParameterError(f"grid {name}: expected START:STOP:N[:lin|log], got {spec!r}")
        lo, hi = (_number_text(f"grid {name}", p) for p in parts[:2])
        n_text = parts[2].strip()
        if not n_text.isdigit() or not 1 <= int(n_text) <= MAX_POINTS:
            raise ParameterError(f"grid {name}: N must be a whole number 1..{MAX_POINTS}, got {parts[2]!r}")
        n = int(n_text)
        if len(parts) == 4 and parts[3].strip() == "log":
            if not (lo > 0 and hi > 0):
                raise ParameterError(f"grid {name}: a log axis needs START and STOP > 0, got {lo}, {hi}")
            values = [lo] if n == 1 else [math.exp(math.log(lo) + i * (math.log(hi) - math.log(lo)) / (n - 1))
                                          for i in range(n)]
        else:
            values = [lo] if n == 1 else [lo + i * (hi - lo) / (n - 1) for i in range(n)]
        return name, tuple(values)
    return name, tuple(_number_text(f"grid {name}", p) for p in spec.split(","))


def _number_text(field_name: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ParameterError(f"{field_name}: expected a number, got {text!r}") from None
    return check_number(field_name, v)


# -- running ----------------------------------------------------------------------------------
def evaluate_point(case: SweepCase, values: Mapping[str, float], isolate: bool = False,
                   timeout_s: float | None = None) -> dict:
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


def _run_chunk(case: SweepCase, chunk: list[tuple[int, dict]], isolate: bool,
               timeout_s: float | None) -> list[dict]:
    if getattr(case, "backend", None) == "compiled" and hasattr(case, "evaluate_batch") and not isolate:
        try:   # the whole chunk in one compiled call; point by point only if that is refused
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


def table_columns(grid: Mapping[str, Sequence[float]]) -> list[str]:
    """Columns of the tidy table: index, the axes, status, message, metrics, pid."""
    return ["index", *grid, *STATUS_COLUMNS, *METRIC_COLUMNS, "pid"]


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return " | ".join(str(value).splitlines())


def _csv_line(columns: list[str], row: Mapping[str, Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_format(row.get(c)) for c in columns])
    return buf.getvalue()


_NUMERIC = {"index", "n_cycles", "steps", "pid"}


def _parse_row(columns: list[str], cells: list[str]) -> dict:
    row: dict[str, Any] = {}
    for c, text in zip(columns, cells):
        if c in ("status", "message", "mode"):
            row[c] = text
        elif text == "":
            row[c] = None
        elif c in _NUMERIC:
            row[c] = int(text)
        else:
            row[c] = float(text)
    return row


def read_table(path: Path) -> tuple[list[str], list[dict]]:
    """Columns and rows of a sweep table; a last line cut short (no newline, wrong number of
    cells, unparsable) is dropped, as is any other malformed line."""
    text = Path(path).read_text()
    if not text:
        return [], []
    complete = text if text.endswith("\n") else text[: text.rfind("\n") + 1]
    lines = list(csv.reader(io.StringIO(complete)))
    if not lines:
        return [], []
    columns, rows = lines[0], []
    for cells in lines[1:]:
        if len(cells) != len(columns):
            continue
        try:
            rows.append(_parse_row(columns, cells))
        except ValueError:
            continue
    return columns, rows


def _prepare_out(out: Path, meta: dict, columns: list[str], restart: bool) -> dict[int, dict]:
    """Create or reopen ``out``; return the rows already done (by index)."""
    out.mkdir(parents=True, exist_ok=True)
    meta_path, table_path = out / META_NAME, out / TABLE_NAME
    meta_text = json.dumps(meta, indent=2, sort_keys=True) + "\n"
    if restart or not meta_path.exists():
        write_atomic(meta_path, meta_text)
        write_atomic(table_path, ",".join(columns) + "\n")
        return {}
    try:
        old = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ParameterError(f"out: {meta_path} is not a sweep description ({exc}); "
                             "choose another folder or restart the sweep") from None
    if old != json.loads(meta_text):
        changed = sorted(k for k in set(old) | set(meta) if old.get(k) != meta.get(k))
        raise ParameterError(f"out: {out} holds a different sweep (differs in {changed}); "
                             "choose another folder or restart the sweep (--restart)")
    done: dict[int, dict] = {}
    if table_path.exists():
        old_columns, rows = read_table(table_path)
        if old_columns == columns:
            for r in rows:
                done[r["index"]] = r
    # Rewrite the table without any cut-short line, so appending continues on a clean line.
    write_atomic(table_path, "".join([",".join(columns) + "\n",
                                      *(_csv_line(columns, done[i]) for i in sorted(done))]))
    return done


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


#: grids of this many points to run or more are announced on stderr before they start
LARGE_SWEEP_POINTS = 10_000
#: points per compiled call when the sweep's back end is ``compiled``
BATCH_CHUNK = 64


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


def _batched(case, isolate: bool) -> bool:
    """True when the points of ``case`` run as compiled batches."""
    return getattr(case, "backend", None) == "compiled" and hasattr(case, "evaluate_batch") and not isolate


def run_sweep(case: SweepCase, grid: Mapping[str, Sequence[float]], *, out: str | Path | None = None,
              executor: Executor | None = None, workers: int | None = None, isolate: bool = False,
              timeout_s: float | None = None, retry_failed: bool = False, restart: bool = False,
              chunk_size: int | None = None, progress: bool | None = None) -> SweepResult:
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
    grid = check_grid(case, grid)
    if timeout_s is not None and _batched(case, False):
        raise ParameterError("timeout: the compiled back end bounds a run by its max_steps, not by a time "
                             "limit in a worker process; leave out --timeout/--isolate for it")
    if timeout_s is not None:
        timeout_s = check_number("timeout_s", timeout_s, positive=True)

    if chunk_size is None:   # compiled batches amortise their call over many points
        chunk_size = BATCH_CHUNK if _batched(case, isolate) else 1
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
    points = grid_points(grid)
    columns = table_columns(grid)
    meta = {"case": case.describe(), "grid": {k: list(v) for k, v in grid.items()}, "columns": columns}

    done: dict[int, dict] = {}
    table = None
    if out is not None:
        from analog.results.files import SWEEP_FILES, check_out_folder
        # the rule of every --out: a new folder or a sweep's own, never one with other files in it
        out = check_out_folder(out, SWEEP_FILES, "sweep", written_in_place=True)
        done = _prepare_out(out, meta, columns, restart)
    todo = [(i, v) for i, v in enumerate(points)
            if i not in done or (retry_failed and done[i].get("status") != OK)]
    n_resumed = len(points) - len(todo)
    chunks = [todo[k:k + chunk_size] for k in range(0, len(todo), chunk_size)]
    if len(todo) >= LARGE_SWEEP_POINTS:   # hours of work may follow: say so, bar or no bar
        print(f"sweep: running {len(todo)} points ({n_resumed} found done) in {len(chunks)} tasks; with "
              "--out, Ctrl-C stops and the same command continues", file=sys.stderr, flush=True)

    own_executor = executor is None
    # a compiled case runs each chunk on all cores inside one call, fed from this (the main)
    # thread: a Ctrl-C then reaches the kernel's stop flag, or ends a compile at once, and no
    # executor thread is left running for the interpreter to join at exit
    inline = own_executor and _batched(case, isolate)
    if own_executor and chunks and not inline:
        executor = local_executor(workers)
    if progress is None:
        progress = sys.stderr.isatty()
    from tqdm import tqdm
    bar = tqdm(total=len(points), initial=n_resumed, unit="pt", disable=not progress,
               file=sys.stderr, dynamic_ncols=True)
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
            pending = {executor.submit(_run_chunk, case, c, isolate, timeout_s) for c in chunks}
            arrivals = _as_finished(pending)
        for finished in arrivals:
            for fut in finished:
                try:
                    rows = fut.result()
                except Exception as exc:  # noqa: BLE001 -- executor broke (worker died): points stay pending
                    lost += 1
                    if lost == 1:  # a broken pool fails every pending task: say it once
                        bar.write(f"sweep: a task was lost ({type(exc).__name__}: {exc}); its points "
                                  "stay pending (--isolate keeps a crash inside one point)")
                    continue
                for row in rows:
                    fresh[row["index"]] = row
                    counts[row["status"]] = counts.get(row["status"], 0) + 1
                    if table is not None:
                        table.write(_csv_line(columns, row))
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
            executor.shutdown(wait=not interrupted, cancel_futures=True)
    rows_by_index = {**done, **fresh}
    rows = [rows_by_index[i] for i in sorted(rows_by_index)]
    return SweepResult(columns, rows, len(fresh), n_resumed, len(points) - len(rows_by_index), wall, interrupted)
