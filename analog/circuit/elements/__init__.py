"""The element kinds and their one registry.

Each kind is one module of this package: a frozen dataclass deriving from ``base.Element`` with
its ``KIND``, its fields declared once with ``base.param``/``base.node_field`` (units, meanings,
defaults; ``FIELDS`` and ``NODE_ROLES`` are derived from them) and its laws. ``KINDS`` collects
every such class found in this package's modules, so adding a kind is adding its module (and
its test): the scene loader, the ODE assembler, the netlist writer, the docs table and
``analog elements`` all read the registry.
"""

from __future__ import annotations

import importlib
import pkgutil

from analog.circuit.elements.actuator import Actuator
from analog.circuit.elements.base import Element, FieldSpec
from analog.circuit.elements.check_valve import CheckValve
from analog.circuit.elements.custom import Custom
from analog.circuit.elements.geometric import RoundOrifice, RoundTube
from analog.circuit.elements.leak import Leak
from analog.circuit.elements.restrictions import Orifice, Pinch, Tube
from analog.circuit.elements.sources import FlowSource, PressureSource
from analog.circuit.elements.valve import Valve
from analog.circuit.elements.volumes import Bellows, Chamber


def _discover() -> dict[str, type[Element]]:
    kinds: dict[str, type[Element]] = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name == "base":
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for obj in vars(module).values():
            if isinstance(obj, type) and issubclass(obj, Element) and obj.KIND and obj.__module__ == module.__name__:
                if obj.KIND in kinds and kinds[obj.KIND] is not obj:
                    raise RuntimeError(f"two element kinds are called {obj.KIND!r}")
                kinds[obj.KIND] = obj
    return kinds


#: kind -> element class, for every kind module in this package
KINDS: dict[str, type[Element]] = _discover()

__all__ = [
    "Element",
    "FieldSpec",
    "KINDS",
    "Actuator",
    "Bellows",
    "Chamber",
    "CheckValve",
    "Custom",
    "FlowSource",
    "Leak",
    "Orifice",
    "Pinch",
    "PressureSource",
    "RoundOrifice",
    "RoundTube",
    "Tube",
    "Valve",
]
