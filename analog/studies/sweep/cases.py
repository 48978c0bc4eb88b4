"""What one point of a sweep runs: the ``SweepCase`` protocol and its two cases.

``SingleValveCase`` is the paper's single-valve circuit; ``SceneCase`` is a scene (built-in or
``.toml``) with valve fields as axes (``valve__damping``). A case carries its solver settings as
one mapping ``{back end: settings}`` (``backends.registry``); a back end that runs many points
of one circuit structure in one call (``Backend.batches``) gets them through ``evaluate_batch``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, Protocol

import numpy as np

# the compiled batch of circuits of one structure, with modes named as every back end names them
from analog.analysis.batch_modes import batch_rows, circuit_batch_rows
from analog.backends import registry
from analog.model.memo import memo
from analog.model.params import C0_DEFAULT, PRESETS, ParameterError, ValveSystem, check_number, preset
from analog.model.vocabulary import VALVE_FIELDS

#: the metrics of a point, the columns of the table after its status (``evaluate``'s keys)
METRIC_COLUMNS = (
    "mode",
    "period_s",
    "n_cycles",
    "dp_max_kpa",
    "dp_min_kpa",
    "dp_final_kpa",
    "x_final_mm",
    "steps",
    "wall_s",
)


def _row(result, m) -> dict:
    """A point's row: the run's status and message, then its metrics (``METRIC_COLUMNS``)."""
    return {
        "status": result.status,
        "message": result.message,
        "mode": m.mode,
        "period_s": m.period_s,
        "n_cycles": m.n_cycles,
        "dp_max_kpa": m.dp_max_kpa,
        "dp_min_kpa": m.dp_min_kpa,
        "dp_final_kpa": m.dp_final_kpa,
        "x_final_mm": m.x_final_mm,
        "steps": result.stats.get("steps"),
        "wall_s": result.wall_s,
    }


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


class BatchedCase(SweepCase, Protocol):
    """A case whose points also run as compiled batches (``runner.batched``)."""

    def evaluate_batch(self, points: list[Mapping[str, float]]) -> list[dict]:
        """Rows of many points in one compiled call."""


# -- the single-valve case --------------------------------------------------------------------
_SYSTEM_AXES = ("q_in_slpm", "c0", "duration_s")
_VALVE_AXES = VALVE_FIELDS


def _open_at_start(start, x_open_mm: float, valve) -> int:
    """1 when the valve starts on its open branch: above x_open; exactly on it, when the closed
    field pushes the dome up (Delta p above the spring pressure there), as
    ``CircuitOde.initial_branches`` decides (the spring's numbers, and sympy, only then)."""
    if start.x_mm != x_open_mm:
        return int(start.x_mm > x_open_mm)
    from analog.model.numeric import ValveFunctions

    return int(start.dp_kpa > float(ValveFunctions(valve).spring_pressure_kpa(x_open_mm)))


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
    #: back end -> its settings (``backends.registry``); a back end without an entry: its defaults
    settings: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.model not in PRESETS:
            raise ParameterError(f"model: unknown preset {self.model!r}; known: {sorted(PRESETS)}")
        if self.start not in ("closed", "equilibrium"):
            raise ParameterError(f"start: expected 'closed' or 'equilibrium', got {self.start!r}")
        registry.backend(self.backend)
        # every registered back end's settings, its defaults filled in: the description (and so
        # a resumed sweep's check) names the settings that ran, whichever entries were given
        given = registry.check_settings(self.settings)
        object.__setattr__(
            self, "settings", {b: given.get(b, registry.backend(b).default_settings()) for b in registry.names()}
        )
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

    def _split(self, values: Mapping[str, float]) -> tuple[dict[str, Any], dict[str, float]]:
        """(system axes, valve fields) of a point's values; ParameterError on an unknown name."""
        direct: dict[str, Any] = {k: v for k, v in values.items() if k in _SYSTEM_AXES}
        valve = {k: v for k, v in values.items() if k in _VALVE_AXES}
        unknown = sorted(set(values) - set(direct) - set(valve))
        if unknown:
            raise ParameterError(f"grid: unknown axis {unknown}; known: {sorted(self.axes())}")
        return direct, {**dict(self.overrides), **valve}

    def with_values(self, values: Mapping[str, float]) -> SingleValveCase:
        """A copy with the named quantities replaced (valve fields go to ``overrides``)."""
        direct, valve = self._split(values)
        return replace(self, overrides=tuple(valve.items()), **direct)

    def _point(self, values: Mapping[str, float], valves: dict | None = None) -> tuple[ValveSystem, float]:
        """(the validated ValveSystem, duration in s) of ``with_values(values)``, without the
        case itself: a batch's points share the case's back end, settings and start, so only
        what a point changes is validated again (a whole case per point was about half of a
        compiled map's Python time). ``valves``: the ValveParams made so far, by their fields'
        values (frozen, so points with the same valve share one: a map has few)."""
        direct, valve = self._split(values)
        q_in, c0 = direct.get("q_in_slpm", self.q_in_slpm), direct.get("c0", self.c0)
        duration_s = check_number("duration_s", direct.get("duration_s", self.duration_s), positive=True)
        key = tuple((k, type(v), v) for k, v in valve.items())  # True and 1 are equal keys, not equal inputs
        try:
            params = valves.get(key) if valves is not None else None
        except TypeError:  # a value that is no number (refused by preset below)
            params, valves = None, None
        if params is None:
            params = preset(self.model, **valve)
            if valves is not None:
                valves[key] = params
        return ValveSystem(params, q_in, c0), duration_s

    def evaluate(self) -> dict:
        """Run the point and summarise it (metrics over the last half of the run)."""
        from analog.results.metrics import compute_metrics
        from analog.backends.simulate import simulate_valve
        from analog.scenes.single_valve import start_state

        system = self.system()
        start = start_state(system, self.start, self.dp0_kpa, self.x0_mm)
        result = simulate_valve(system, start, self.duration_s, self.backend, self.settings)
        m = compute_metrics(result, system.valve)
        return _row(result, m)

    def evaluate_batch(self, points: list[Mapping[str, float]]) -> list[dict]:
        """Rows of many points in one compiled call (``backends/compiled/batch.py``): the same
        circuit structure, the points' numbers put into its constants by their labels
        (``element.field``), the metrics computed in compiled code. For ``backend="compiled"``."""
        from analog.backends.compiled.backend import prepare
        from analog.circuit.single_valve import CHAMBER_NODE, INFLOW, VALVE, single_valve_circuit
        from analog.model.params import InitialState
        from analog.scenes.single_valve import start_state

        made: dict = {}
        systems, durations = zip(*(self._point(v, made) for v in points))
        starts = [start_state(s, self.start, self.dp0_kpa, self.x0_mm) for s in systems]
        # the structure comes from the case's own valve, not from the chunk's first point: every
        # chunk of every map of this case then shares one run-cache entry (a new process makes
        # none anew, so it imports no sympy); the numbers of each point go in as K, Y0 and x_open
        own = self.system()
        base = single_valve_circuit(own, InitialState.closed(own.valve))
        if len(set(durations)) != 1 or any(s.valve.piecewise != own.valve.piecewise for s in systems):
            raise ParameterError("batch: the points of one compiled call need one duration and one model structure")
        prep = prepare(base, kept=True)
        labels = prep.ode.constant_labels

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
        codes = np.array([_open_at_start(st, x, s.valve) for st, x, s in zip(starts, xo, systems)], np.int64)
        return batch_rows(
            prep,
            K,
            Y0,
            codes,
            xo[:, None].copy(),
            [s.valve for s in systems],
            durations[0],
            self.settings[self.backend],
            VALVE,
        )

    def describe(self) -> dict:
        """JSON description: every field, each back end's settings under its name."""
        d: dict[str, Any] = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "settings"}
        d.update({b: asdict(s) for b, s in self.settings.items()})
        d["overrides"] = dict(self.overrides)
        d["case"] = type(self).__name__
        return d


# -- a scene as a case -----------------------------------------------------------------------
#: Separator of a scene axis: ``<valve element>__<ValveParams field>`` (element names never hold
#: a double underscore, see ``model.checks``).
SCENE_AXIS_SEP = "__"


#: the scene readers, each wrapped in an lru_cache on first use (the scene layer loads lazily)
_CACHED: dict = {}


def _cached(name: str):
    """``scenes.scene``'s reader ``name`` behind an lru_cache of 16 sources, made once per process."""
    if name not in _CACHED:
        from functools import lru_cache

        from analog.scenes import scene

        _CACHED[name] = lru_cache(maxsize=16)(getattr(scene, name))
    return _CACHED[name]


def _load_scene_cached(source: str):
    """The Scene of ``source``, loaded once per process (``load_scene``)."""
    return _cached("load_scene")(source)


def _scene_data_cached(source: str):
    """(TOML table, source, folder) of a scene, read once per process (``load_scene_data``)."""
    return _cached("load_scene_data")(source)


#: (scene, overrides) -> the Scene built with them: a case is validated by building it, and a
#: compiled batch then runs the same builds (a scene's build is about 1 ms of a point's time)
_BUILT: dict = {}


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
    #: back end -> settings that replace the scene's own (a preset's); None: the scene's own
    settings: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        registry.backend(self.backend)
        if self.settings is not None:
            object.__setattr__(self, "settings", registry.check_settings(self.settings))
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

    def _point(self, values: Mapping[str, float]):
        """(the Scene, the duration in s or None for the scene's own) of ``with_values(values)``,
        without the case itself: a batch's points share the case's back end and settings, so
        only what a point changes is validated again."""
        unknown = sorted(set(values) - set(self.axes()))
        if unknown:
            raise ParameterError(f"grid: unknown axis {unknown}; known: {sorted(self.axes())}")
        rest = {k: v for k, v in values.items() if k != "duration_s"}
        duration = values.get("duration_s", self.duration_s)
        if duration is not None:
            duration = check_number("duration_s", duration, positive=True)
        return self._built(tuple(sorted({**dict(self.overrides), **rest}.items()))), duration

    def build(self):
        """The scene with the valve overrides applied (validated by ValveParams), built once per
        process for each scene and set of overrides."""
        return self._built(self.overrides)

    def _built(self, overrides: tuple[tuple[str, float], ...]):
        return memo(_BUILT, (self.scene, overrides), lambda: self._build(overrides))

    def _build(self, overrides: tuple[tuple[str, float], ...]):
        scene = _load_scene_cached(self.scene)
        per_valve: dict[str, dict[str, float]] = {}
        for key, value in overrides:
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
        specs = [
            dict(spec, set={**spec.get("set", {}), **per_valve[spec["name"]]})
            if spec.get("kind") == "valve" and spec.get("name") in per_valve
            else spec
            for spec in data["elements"]
        ]
        return parse_scene({**data, "elements": specs}, source, folder)

    def evaluate(self) -> dict:
        """Run the scene on the back end; metrics of the measured valve over the last half."""
        from analog.scenes.run import run_scene
        from analog.results.metrics import compute_metrics

        scene = self.build()
        result = run_scene(scene, (self.backend,), duration_s=self.duration_s, settings=self.settings)[self.backend]
        name = self.valve or next(iter(self._valves()))
        valve = scene.circuit.element(name)
        m = compute_metrics(result.valve(valve.name), valve.valve)
        return _row(result, m)

    def evaluate_batch(self, points: list[Mapping[str, float]]) -> list[dict]:
        """Rows of many points in one compiled call (``circuit_batch_rows``): the scene with each
        point's valve fields, one structure, the measured valve's metrics over the last half.
        For ``backend="compiled"``."""
        scenes, own = zip(*(self._point(v) for v in points))
        durations = {d or scenes[0].duration_s for d in own}
        if len(durations) != 1:
            raise ParameterError("batch: the points of one compiled call need one duration")
        # the scene's own settings unless the case replaces them, as run_scene takes them
        settings = registry.settings_for(self.backend, {**scenes[0].solver, **(self.settings or {})})
        return circuit_batch_rows(
            [sc.circuit for sc in scenes], durations.pop(), settings, self.valve or next(iter(self._valves()))
        )

    def describe(self) -> dict:
        """JSON description: the scene, the overrides, the run."""
        return {
            "case": type(self).__name__,
            "scene": self.scene,
            "overrides": dict(self.overrides),
            "duration_s": self.duration_s,
            "backend": self.backend,
            "valve": self.valve,
            **{
                b: None if self.settings is None or b not in self.settings else asdict(self.settings[b])
                for b in registry.names()
            },
        }
