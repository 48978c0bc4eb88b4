"""The back ends, each declared once: name -> how it runs a circuit, its settings, its presets and
what it supports.

Everything that names a back end reads this table: ``simulate`` dispatches through it, a scene's
``[solver.NAME]`` tables and a sweep's case carry one mapping ``{name: settings}``, the presets
are gathered from it, and the command line builds its ``--backend`` choices from it. The records
hold module paths as text (``"package.module:attribute"``) and load them only when asked, so
that ``import analog`` and every ``--help`` stay light: nothing here imports ngspice, numba or
scipy.

A back end is a module with a run function ``run(circuit, duration_s, settings, saves, **options)
-> Run`` (``options``: ``lean`` and ``measures`` for a netlist back end, ``progress`` for one that
reports it) and a frozen settings dataclass; ``register`` adds its ``Backend`` record (the built-in
three are below; a test may register its own and ``unregister`` it afterwards).
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from analog.model.params import ParameterError


def load(path: str) -> Any:
    """The attribute named by ``"package.module:attribute"``, its module imported now."""
    module, _, attribute = path.partition(":")
    return getattr(importlib.import_module(module), attribute)


@dataclass(frozen=True)
class Backend:
    """One back end: its ``name`` (what ``--backend`` and ``simulate`` take), a ``title`` for
    help texts, where its settings class and run function live (``"module:attribute"``), an
    optional ``check`` run before anything starts (``check(circuit, duration_s, settings, saves)``
    raising ParameterError, in the calling process even when the run is isolated), where its
    presets live (``"module:attribute"``, a mapping preset name -> ``presets.PresetEntry``; None:
    none measured) and what it supports:

    ``netlist``: it runs an ngspice netlist, so ``lean`` and ``measures`` apply and its Run carries
    the netlist (a run folder's netlist.cir); ``progress``: it reports the fraction of the run done;
    ``batches``: it runs many points of one circuit structure in one call (a sweep's
    ``evaluate_batch``); ``assembled_ode``: it integrates the assembled ODE (``ode.assemble``),
    the states and switching the circuit analyses are built on.

    ``scene_keys``: the keys of its ``[solver.NAME]`` table in a scene (None: every field of its
    settings). ``colour`` and ``line`` (matplotlib) draw its runs in the figures; a solid line is
    drawn wider, so the dashed and dotted ones over it stay visible.
    """

    name: str
    title: str
    settings: str
    run: str
    check: str | None = None
    presets: str | None = None
    netlist: bool = False
    progress: bool = False
    batches: bool = False
    assembled_ode: bool = False
    scene_keys: tuple[str, ...] | None = None
    colour: str = "tab:purple"
    line: str = "-."

    def settings_type(self) -> type:
        """The frozen settings class of this back end (imported now)."""
        return load(self.settings)

    def default_settings(self) -> Any:
        """The settings this back end runs with when none are given."""
        return self.settings_type()()

    def table_keys(self) -> tuple[str, ...]:
        """The keys its ``[solver.NAME]`` table of a scene may hold."""
        if self.scene_keys is not None:
            return self.scene_keys
        return tuple(f.name for f in dataclasses.fields(self.settings_type()))


_BACKENDS: dict[str, Backend] = {}


def register(record: Backend) -> Backend:
    """Add a back end; ParameterError when its name is taken."""
    if not isinstance(record, Backend):
        raise ParameterError(f"backend: expected a Backend record, got {type(record).__name__}")
    if record.name in _BACKENDS or record.name in GROUPS:
        raise ParameterError(f"backend: the name {record.name!r} is taken")
    _BACKENDS[record.name] = record
    return record


def unregister(name: str) -> None:
    """Remove a back end added by ``register`` (a test's own); the built-in ones stay."""
    if any(b.name == name for b in BUILTIN):
        raise ParameterError(f"backend: {name!r} is built in and stays")
    _BACKENDS.pop(name, None)


def names() -> tuple[str, ...]:
    """The registered back ends, the built-in ones first."""
    return tuple(_BACKENDS)


def backend(name: str) -> Backend:
    """The record of back end ``name``; ParameterError naming the known ones otherwise."""
    try:
        return _BACKENDS[name]
    except (KeyError, TypeError):
        raise ParameterError(f"backend: expected one of {names()}, got {name!r}") from None


#: names that stand for several back ends where a command runs more than one (``--backend both``)
GROUPS = ("both", "all")


def group(choice: str) -> tuple[str, ...]:
    """The back ends of a ``--backend`` choice: one name, ``both`` (ngspice and scipy, the pair
    the paper's comparison is of) or ``all`` (every registered one)."""
    if choice == "both":
        return ("spice", "scipy")
    if choice == "all":
        return names()
    return (backend(choice).name,)


def choices() -> tuple[str, ...]:
    """What ``--backend`` takes where a command runs one or several back ends."""
    return names() + GROUPS


def settings_for(name: str, settings: Mapping[str, Any] | None) -> Any:
    """The settings back end ``name`` runs with out of the mapping ``{back end: settings}``
    (its defaults when the mapping has no entry for it); ParameterError for a name the registry
    does not know or an entry that is not its back end's settings."""
    record = backend(name)
    chosen = check_settings(settings).get(name)
    return record.default_settings() if chosen is None else chosen


def check_settings(settings: Mapping[str, Any] | None) -> dict[str, Any]:
    """``settings`` (back end -> its settings) checked: every name registered, every value an
    instance of that back end's settings class (None: an empty mapping)."""
    if settings is None:
        return {}
    if not isinstance(settings, Mapping):
        raise ParameterError(f"settings: expected a mapping of back end -> settings, got {type(settings).__name__}")
    for name, value in settings.items():
        kind = backend(name).settings_type()
        if not isinstance(value, kind):
            raise ParameterError(f"settings: back end {name!r} takes {kind.__name__}, got {type(value).__name__}")
    return dict(settings)


def supporting(capability: str) -> tuple[str, ...]:
    """The registered back ends with ``capability`` (a boolean field of ``Backend``) set."""
    return tuple(n for n, b in _BACKENDS.items() if getattr(b, capability))


BUILTIN = (
    Backend(
        "spice",
        "ngspice",
        "analog.backends.settings:SpiceSettings",
        "analog.backends.spice.retry:run_spice",
        check="analog.backends.spice.size:check_spice_size",
        presets="analog.backends.presets:SPICE",
        netlist=True,
        progress=True,
        colour="tab:blue",
        line="-",
    ),
    Backend(
        "scipy",
        "scipy solve_ivp",
        "analog.backends.settings:ScipySettings",
        "analog.backends.ode.backend:simulate_ode",
        presets="analog.backends.presets:SCIPY",
        progress=True,
        assembled_ode=True,
        scene_keys=("method", "rtol", "atol", "max_step_s", "max_steps"),
        colour="tab:orange",
        line="--",
    ),
    Backend(
        "compiled",
        "compiled (numba)",
        "analog.backends.settings:CompiledSettings",
        "analog.backends.compiled.backend:simulate_compiled",
        presets="analog.backends.presets:COMPILED",
        batches=True,
        assembled_ode=True,
        colour="tab:green",
        line=":",
    ),
)
for _record in BUILTIN:
    register(_record)
#: the built-in back ends' names (what the work-precision study measures)
BUILTIN_NAMES = tuple(b.name for b in BUILTIN)
