"""Scenes: one experiment as data (TOML), loaded into a Circuit plus what to run and check.

The format is documented in ``docs/scenes.md``. Every key is checked where it enters: unknown
keys are refused with their table named, names must match ``names.NAME_PATTERN`` and values must
be numbers, so nothing a user writes reaches a netlist except a checked name or a number. The
one text a scene may hold, a custom element's ``flow`` law, is read by the whitelist parser
(``model/law_text``) into a sympy expression, and the netlist holds that expression as the
printer renders it, never the text. An actuator's ``curve`` may name a CSV file: a relative
path is taken from the scene file's folder (a field of unit ``elements.base.FILE_OR_TABLE``),
and the file's numbers are checked like the scene's own (``model/pv_curve``).

A scene declares the ``effects`` its events need (``damping_schedule``, ``push``, ``pinch``);
an event whose effect is not declared, or a declared effect no event uses, is refused, so a
scene states plainly what it switches on — and the netlist and ODE carry nothing else. In the
same way the optional [gas] table (compressibility, off by default) sets the gas laws of the
scene's orifices and volume-given chambers, and a key of it that reaches no element is refused.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping, Set
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from analog.model.params import ParameterError, ValveSystem, preset
from analog.circuit.elements.restrictions import DEFAULT_SQEPS
from analog.backends import registry
from analog.circuit.circuit import Circuit
from analog.circuit.elements import KINDS, Pinch, Valve
from analog.circuit.elements.base import FILE_OR_TABLE
from analog.model.checks import ATMOSPHERE, check_name, check_node, check_number
from analog.model.compressible import CHAMBER_PROCESSES, ORIFICE_GAS_LAWS
from analog.circuit.profiles import Profile, profile_from
from analog.scenes.catalogue import builtin_scene_files, summary_line

SCENE_NAME = re.compile(r"^[a-z][a-z0-9]*(-[a-z0-9]+)*$")
EFFECTS = ("damping_schedule", "push", "pinch")
EVENT_EFFECT = {"damping": "damping_schedule", "push": "push", "pinch": "pinch"}
MODES = ("oscillation", "regulation", "open", "closed")
#: the check mode of a window that is only reported (its metrics), with no expected mode
REPORT = "report"  # what a check may expect ("undetermined" is no answer)
#: Edge of a pulse when the scene gives none, s: short against every time scale of the valve
#: (periods ~0.1-2 s), long enough that both back ends resolve it.
DEFAULT_EDGE_S = 1e-3
#: Gain of a push (1/s) when the scene gives none: the finger holds the dome within about
#: A_v/(b g) = 0.02 mm per kPa of imbalance at b = 20 N s/mm, settling in a few ms.
DEFAULT_PUSH_RATE = 1000.0


@dataclass(frozen=True)
class Check:
    """What the paper reports for one valve over one window: its mode there."""

    valve: str
    t_from_s: float
    t_to_s: float
    mode: str
    note: str = ""


@dataclass(frozen=True)
class Scene:
    """A loaded scene: the circuit, the run, the checks and the outputs."""

    name: str
    title: str
    description: str
    paper: str
    circuit: Circuit
    duration_s: float
    effects: tuple[str, ...]
    checks: tuple[Check, ...]
    saves: tuple[str, ...]
    plot: tuple[str, ...]
    #: back end -> its settings, from its [solver.NAME] table (each back end's own: one table
    #: never sets another's); a back end without an entry runs with its defaults
    solver: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""
    #: ``.meas``/``.print`` lines its ngspice netlist carries (a hand-written netlist's own);
    #: empty: the measures of its check windows (``scenes/measures.py``)
    measures: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "solver", registry.check_settings(self.solver))

    @property
    def summary(self) -> str:
        """One line for ``analog scenes``."""
        return summary_line(self.name, self.title)

    def settings_of(self, backend: str) -> Any:
        """The settings the scene runs ``backend`` with (its [solver.NAME] table, else the back
        end's defaults)."""
        return registry.settings_for(backend, self.solver)


def _keys(table: dict, where: str, allowed: Set[str], required: Set[str] = frozenset()) -> None:
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: expected a table, got {type(table).__name__}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ParameterError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(allowed)}")
    missing = sorted(required - set(table))
    if missing:
        raise ParameterError(f"{where}: missing key(s) {missing}")


def _text(table: dict, key: str, where: str, default: str = "") -> str:
    value = table.get(key, default)
    if not isinstance(value, str):
        raise ParameterError(f"{where}.{key}: expected text, got {value!r}")
    return value


#: Scene keys of the kinds whose scene form differs from their fields (a valve takes a model
#: and parameter overrides, a pinch a restriction ``r`` with events); every other kind takes
#: its registry fields (``circuit.elements.KINDS``) as keys.
_SPECIAL_KEYS = {
    "pinch": ({"a", "b", "r", "law", "sqrt_eps_kpa"}, {"a", "b", "r"}),
    "valve": ({"inlet", "outlet", "model", "set", "x0_mm"}, {"inlet", "outlet"}),
}


def scene_keys(kind: str) -> tuple[set[str], set[str]]:
    """(allowed, required) keys of an element of ``kind`` in a scene file."""
    if kind in _SPECIAL_KEYS:
        return _SPECIAL_KEYS[kind]
    fields = KINDS[kind].FIELDS
    return {f.name for f in fields}, {f.name for f in fields if f.required}


def _element_specs(raw: list, where: str) -> list[dict]:
    if not isinstance(raw, list) or not raw:
        raise ParameterError(f"{where}: expected a non-empty array of tables [[elements]]")
    out = []
    for i, spec in enumerate(raw):
        w = f"{where}[{i}]"
        if not isinstance(spec, dict) or "kind" not in spec or "name" not in spec:
            raise ParameterError(f"{w}: every element needs 'kind' and 'name'")
        kind = spec["kind"]
        if kind not in KINDS:
            raise ParameterError(f"{w}.kind: unknown element kind {kind!r}; known: {sorted(KINDS)}")
        allowed, required = scene_keys(kind)
        _keys(spec, f"{w} ({kind})", allowed | {"kind", "name"}, required | {"kind", "name"})
        check_name(f"{w}.name", spec["name"])
        out.append(spec)
    return out


def _valve_params(spec: dict, where: str):
    model = _text(spec, "model", where, "initial")
    overrides = spec.get("set", {})
    if not isinstance(overrides, dict):
        raise ParameterError(f"{where}.set: expected a table of valve parameters")
    for k, v in overrides.items():
        check_number(f"{where}.set.{k}", v)
    return preset(model, **overrides)


def _events(raw: list, specs: dict[str, dict], effects: tuple[str, ...]) -> dict[str, dict[str, list]]:
    """element name -> {"damping"/"push"/"pinch": [event tables]}."""
    out: dict[str, dict[str, list]] = {}
    used = set()
    if not isinstance(raw, list):
        raise ParameterError("events: expected an array of tables [[events]]")
    for i, ev in enumerate(raw):
        w = f"events[{i}]"
        if not isinstance(ev, dict) or ev.get("kind") not in EVENT_EFFECT:
            raise ParameterError(f"{w}.kind: expected one of {sorted(EVENT_EFFECT)}")
        kind = ev["kind"]
        target_key = "element" if kind == "pinch" else "valve"
        value_key = {"damping": "value", "push": "x_mm", "pinch": "r"}[kind]
        optional = {"edge_s"} | ({"rate_per_s"} if kind == "push" else set())
        _keys(
            ev,
            f"{w} ({kind})",
            {"kind", target_key, "t_on_s", "t_off_s", value_key} | optional,
            {"kind", target_key, "t_on_s", "t_off_s", value_key},
        )
        target = check_name(f"{w}.{target_key}", ev[target_key])
        want = "pinch" if kind == "pinch" else "valve"
        if target not in specs or specs[target]["kind"] != want:
            raise ParameterError(f"{w}.{target_key}: no {want} element called {target!r}")
        effect = EVENT_EFFECT[kind]
        if effect not in effects:
            raise ParameterError(f"{w}: a {kind} event needs the effect {effect!r}; add it to 'effects'")
        used.add(effect)
        for key in ("t_on_s", "t_off_s", value_key, "edge_s", "rate_per_s"):
            if key in ev:
                check_number(f"{w}.{key}", ev[key])
        out.setdefault(target, {}).setdefault(kind, []).append(ev)
    for name, spec in specs.items():  # a pinch given as a whole schedule is a pinch effect too
        if spec["kind"] == "pinch" and isinstance(spec["r"], list):
            if "pinch" not in effects:
                raise ParameterError(f"element {name}: a pinch schedule needs the effect 'pinch'; add it to 'effects'")
            if name in out:
                raise ParameterError(f"element {name}: give the pinch either a schedule r = [[t, r], ...] or events")
            used.add("pinch")
    unused = sorted(set(effects) - used)
    if unused:
        raise ParameterError(f"effects: {unused} declared but no event uses them")
    return out


def _schedule(base: float, events: list[dict], value_key: str, default: float | None = None) -> Profile:
    """A piecewise-linear schedule: ``base``, with each event's value between its times
    (``default`` when the event does not give ``value_key``)."""
    pts = [(0.0, base)]
    for ev in sorted(events, key=lambda e: float(e["t_on_s"])):
        t_on, t_off = float(ev["t_on_s"]), float(ev["t_off_s"])
        edge = float(ev.get("edge_s", DEFAULT_EDGE_S))
        if t_on < pts[-1][0] or not t_off > t_on + edge:
            raise ParameterError(
                f"events on one element must not overlap and need t_off > t_on + edge, "
                f"got t_on={t_on}, t_off={t_off}, edge={edge}"
            )
        # without a default the key is there: the events' value keys are required
        value = float(ev[value_key] if default is None else ev.get(value_key, default))
        pts += [(t_on, base), (t_on + edge, value), (t_off, value), (t_off + edge, base)]
    if pts[1][0] == 0.0:
        pts = pts[1:]
    return Profile(tuple(pts))


def _from_fields(cls, name: str, spec: dict, where: str, folder: Path | None = None):
    """An element of a registry kind from its scene table: profile fields (unit "... profile")
    take a number or [[t_s, value], ...]; a file field (``FILE_OR_TABLE``) given as text is a
    path, relative to ``folder`` (the scene file's) unless absolute; the class validates the values."""
    values = {}
    for f in cls.FIELDS:
        if f.name in spec:
            value = spec[f.name]
            if f.unit.endswith("profile"):
                value = profile_from(f"{where}.{f.name}", value)
            elif f.unit == FILE_OR_TABLE and isinstance(value, str) and folder is not None:
                value = folder / value  # an absolute path stays as it is
            values[f.name] = value
    return cls(name, **values)


def _build_elements(specs: list[dict], events: dict, folder: Path | None = None) -> list:
    elements = []
    for spec in specs:
        kind, name = spec["kind"], spec["name"]
        w = f"element {name}"
        evs = events.get(name, {})
        if kind not in _SPECIAL_KEYS:  # any kind from its registry fields
            elements.append(_from_fields(KINDS[kind], name, spec, w, folder))
        elif kind == "pinch":
            if isinstance(spec["r"], list):
                sched = profile_from(f"{w}.r", spec["r"])
            else:
                base = check_number(f"{w}.r", spec["r"], positive=True)
                sched = _schedule(base, evs.get("pinch", []), "r")
            elements.append(
                Pinch(
                    name,
                    spec["a"],
                    spec["b"],
                    sched,
                    _text(spec, "law", w, "linear"),
                    spec.get("sqrt_eps_kpa", DEFAULT_SQEPS),
                )
            )
        elif kind == "valve":
            params = _valve_params(spec, w)
            damping = _schedule(params.damping, evs["damping"], "value") if "damping" in evs else None
            gain = target = None
            if "push" in evs:
                gain = _schedule(0.0, evs["push"], "rate_per_s", DEFAULT_PUSH_RATE)
                target = _schedule(float(evs["push"][0]["x_mm"]), evs["push"], "x_mm")
            elements.append(
                Valve(name, spec["inlet"], spec["outlet"], params, spec.get("x0_mm"), damping, gain, target)
            )
    return elements


#: [gas] key -> (element kinds it applies to, the element field it sets, its allowed values or
#: None for a number); an element that sets the field itself keeps its own value
GAS_KEYS = {
    "orifice_law": (("orifice", "round_orifice"), "gas", ORIFICE_GAS_LAWS),
    "critical_ratio": (("orifice", "round_orifice"), "critical_ratio", None),
    "chamber_process": (("chamber",), "process", CHAMBER_PROCESSES),
}


def gas_targets(key: str, specs: list[dict]) -> list[dict]:
    """The element tables that the [gas] key ``key`` reaches: orifices for the orifice law,
    chambers given by volume_ml for the process (a chamber given by c is a capacitance already),
    orifices whose law is choked for ``critical_ratio``."""
    kinds = GAS_KEYS[key][0]
    return [
        spec
        for spec in specs
        if spec.get("kind") in kinds
        and (spec["kind"] != "chamber" or "volume_ml" in spec)
        and (key != "critical_ratio" or spec.get("gas") == "choked")
    ]


def _gas_defaults(raw: dict, specs: list[dict]) -> list[dict]:
    """The element tables with the scene's [gas] defaults filled in where an element does not
    set the field itself. Off by default: without [gas] the analogue's laws stay. A key that
    reaches no element (no orifice, no chamber given by volume_ml, no orifice whose law is
    choked for ``critical_ratio``) is refused, as an unused effect is; so is an orifice's own
    ``critical_ratio`` beside a law that does not use it."""
    _keys(raw, "gas", set(GAS_KEYS))
    out = [dict(spec) for spec in specs]
    for key in sorted(raw, key=lambda k: k == "critical_ratio"):  # the laws first: b reaches choked ones
        value = raw[key]
        _, field_name, allowed = GAS_KEYS[key]
        if allowed is None:
            check_number(f"gas.{key}", value, nonneg=True)
            if not value < 1.0:
                raise ParameterError(f"gas.{key}: a critical pressure ratio must be below 1 (0 <= b < 1), got {value}")
        elif value not in allowed:
            raise ParameterError(f"gas.{key}: expected one of {allowed}, got {value!r}")
        reached = gas_targets(key, out)
        if not reached:
            what = {
                "chamber_process": "chamber given by volume_ml",
                "orifice_law": "orifice or round_orifice",
                "critical_ratio": "orifice or round_orifice with the choked law",
            }[key]
            raise ParameterError(f"gas.{key}: the scene has no {what} for it to apply to")
        for spec in reached:
            spec.setdefault(field_name, value)
    for spec in out:
        if spec["kind"] in GAS_KEYS["critical_ratio"][0] and "critical_ratio" in spec and spec.get("gas") != "choked":
            raise ParameterError(
                f"{spec.get('name', spec['kind'])}.critical_ratio: only the choked law uses it, and "
                f"its "
                f"gas law is {spec.get('gas', 'incompressible')!r}"
            )
    return out


def _initial(raw: dict, elements: list) -> tuple[dict, dict]:
    """(node -> kPa, valve -> x0 mm) from [initial]."""
    _keys(raw, "initial", {"pressures_kpa", "equilibrium"})
    pressures = dict(raw.get("pressures_kpa", {}))
    for node, value in pressures.items():
        check_node("initial.pressures_kpa", node)
        check_number(f"initial.pressures_kpa.{node}", value)
    x0 = {}
    if "equilibrium" in raw:
        eq = raw["equilibrium"]
        _keys(eq, "initial.equilibrium", {"valve", "q_in_slpm"}, {"valve", "q_in_slpm"})
        name = check_name("initial.equilibrium.valve", eq["valve"])
        valve = next((e for e in elements if isinstance(e, Valve) and e.name == name), None)
        if valve is None:
            raise ParameterError(f"initial.equilibrium.valve: no valve {name!r}")
        if valve.outlet != ATMOSPHERE:
            raise ParameterError("initial.equilibrium: only for a valve venting to atm (Eq. 6)")
        q = check_number("initial.equilibrium.q_in_slpm", eq["q_in_slpm"], positive=True)
        from analog.scenes.single_valve import start_state

        start = start_state(ValveSystem(valve.valve, q), "equilibrium")
        pressures[valve.inlet] = start.dp_kpa
        x0[name] = start.x_mm
    return pressures, x0


def _settings(raw: dict) -> dict[str, Any]:
    """The [solver.NAME] tables, one per registered back end (``registry``): each back end's own
    settings, its defaults where a table or key is missing (one table never sets another's)."""
    _keys(raw, "solver", set(registry.names()))
    for name in registry.names():
        _keys(raw.get(name, {}), f"solver.{name}", set(registry.backend(name).table_keys()))
    return {name: registry.backend(name).settings_type()(**raw.get(name, {})) for name in registry.names()}


def parse_scene(data: dict, source: str = "", folder: Path | None = None) -> Scene:
    """A Scene from the parsed TOML table (see docs/scenes.md); ``folder``: where relative file
    paths in it (an actuator's curve) are taken from (None: the working folder)."""
    _keys(
        data,
        "scene",
        {
            "name",
            "title",
            "description",
            "paper",
            "duration_s",
            "effects",
            "elements",
            "events",
            "initial",
            "outputs",
            "checks",
            "solver",
            "gas",
        },
        {"name", "duration_s", "elements"},
    )
    name = data["name"]
    if not isinstance(name, str) or not SCENE_NAME.fullmatch(name):
        raise ParameterError(f"name: {name!r} is not a scene name (lower-case words joined by '-')")
    duration = check_number("duration_s", data["duration_s"], positive=True)
    effects = data.get("effects", [])
    if not isinstance(effects, list) or any(e not in EFFECTS for e in effects):
        raise ParameterError(f"effects: expected a list drawn from {EFFECTS}, got {effects!r}")
    specs = _gas_defaults(data.get("gas", {}), _element_specs(data["elements"], "elements"))
    by_name = {s["name"]: s for s in specs}
    if len(by_name) != len(specs):
        raise ParameterError("elements: two elements share a name")
    events = _events(data.get("events", []), by_name, tuple(effects))
    elements = _build_elements(specs, events, folder)
    pressures, x0 = _initial(data.get("initial", {}), elements)
    if x0:
        elements = [
            Valve(e.name, e.inlet, e.outlet, e.valve, x0[e.name], e.damping, e.push_gain, e.push_target)
            if isinstance(e, Valve) and e.name in x0
            else e
            for e in elements
        ]
    title = _text(data, "title", "scene", name)
    circuit = Circuit(tuple(elements), pressures, title=f"scene {name}")
    outputs = data.get("outputs", {})
    _keys(outputs, "outputs", {"save", "plot"})
    saves = tuple(circuit.check_saves(outputs.get("save", circuit.default_saves())))
    plot = tuple(outputs.get("plot", saves))
    missing = [p for p in plot if p not in saves]
    if missing:
        raise ParameterError(f"outputs.plot: {missing} are not saved; add them to outputs.save")
    checks = []
    for i, ch in enumerate(data.get("checks", [])):
        _keys(
            ch, f"checks[{i}]", {"valve", "t_from_s", "t_to_s", "mode", "note"}, {"valve", "t_from_s", "t_to_s", "mode"}
        )
        valve = check_name(f"checks[{i}].valve", ch["valve"])
        v = circuit.element(valve)
        if not isinstance(v, Valve):
            raise ParameterError(f"checks[{i}].valve: {valve!r} is not a valve")
        for trace in (f"x({valve})", f"q({valve})") + tuple(f"p({n})" for n in (v.inlet, v.outlet) if n != ATMOSPHERE):
            if trace not in saves:
                raise ParameterError(f"checks[{i}]: needs {trace} in outputs.save")
        t0 = check_number(f"checks[{i}].t_from_s", ch["t_from_s"], nonneg=True)
        t1 = check_number(f"checks[{i}].t_to_s", ch["t_to_s"], positive=True)
        if not t0 < t1 <= duration:
            raise ParameterError(
                f"checks[{i}]: need t_from_s < t_to_s <= duration_s, got {t0:g}, {t1:g} and duration {duration:g} s"
            )
        if ch["mode"] not in MODES + (REPORT,):
            raise ParameterError(f"checks[{i}].mode: expected one of {MODES + (REPORT,)}, got {ch['mode']!r}")
        mode = "-" if ch["mode"] == REPORT else ch["mode"]  # a window to report, with no expectation
        checks.append(Check(valve, t0, t1, mode, _text(ch, "note", f"checks[{i}]")))
    return Scene(
        name,
        title,
        _text(data, "description", "scene"),
        _text(data, "paper", "scene"),
        circuit,
        duration,
        tuple(effects),
        tuple(checks),
        saves,
        plot,
        _settings(data.get("solver", {})),
        source=source,
    )


def load_scene_data(path_or_name: str | Path) -> tuple[dict, str, Path]:
    """The parsed TOML table of a built-in scene (by name) or a scene file (.toml), where it
    came from, and the folder its relative file paths (an actuator's curve) start from (for a
    study that changes a table, such as [gas], before ``parse_scene``)."""
    path = Path(path_or_name)
    if path.suffix == ".toml" and path.exists():
        text = path.read_text()
        source, folder = str(path), path.parent
    else:
        name = str(path_or_name)
        files = builtin_scene_files()
        if name not in files:
            if path.exists():
                raise ParameterError(
                    f"scene: {path} is not a scene: give a built-in name, a .toml scene file or a "
                    f".cir netlist (built-in: {', '.join(sorted(files))})"
                )
            raise ParameterError(f"scene: no built-in scene {name!r} and no file {path}; built-in: {sorted(files)}")
        text = files[name].read_text()
        source, folder = f"built-in {name}", Path(str(files[name])).parent
    try:
        return tomllib.loads(text), source, folder
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"scene {source}: not valid TOML: {exc}") from None


def load_scene(path_or_name: str | Path) -> Scene:
    """A built-in scene by name, or a scene file (.toml) by path."""
    data, source, folder = load_scene_data(path_or_name)
    return parse_scene(data, source, folder)


def builtin_scenes() -> list[Scene]:
    """All built-in scenes, loaded."""
    return [load_scene(name) for name in builtin_scene_files()]
