"""A linear leak: a small flow out of a node through a porous wall or a pin-hole, Q = g Delta p."""

from __future__ import annotations

from dataclasses import dataclass

from analog.circuit.elements.base import Element, Flow, Laws, node_field, param, two_nodes
from analog.model.checks import ATMOSPHERE, check_number


@dataclass(frozen=True)
class Leak(Element):
    """A linear leak from ``a`` to ``b`` (default: the atmosphere) with conductance ``g``
    (SLPM/kPa): Q = g (p_a - p_b)."""

    KIND = "leak"
    SUMMARY = "linear leak, Q = g Delta p (a porous wall or a pin-hole)"

    name: str
    a: str = node_field(help="node that leaks")
    g: float = param(unit="SLPM/kPa", help="leak conductance")
    b: str = node_field(ATMOSPHERE, help="where the leak goes")

    def __post_init__(self) -> None:
        two_nodes(self, "leak")
        object.__setattr__(self, "g", check_number(f"{self.name}.g", self.g, positive=True))

    def laws(self, s):
        q = s.constant(self.g) * (s.pressure(self.a) - s.pressure(self.b))
        return Laws(flows=(Flow(self.a, self.b, q),), traces={f"q({self.name})": q})

    def trace_names(self):
        return (f"q({self.name})",)
