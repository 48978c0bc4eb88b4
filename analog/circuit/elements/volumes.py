"""Volumes to the atmosphere: a rigid chamber and a bellows actuator."""

from __future__ import annotations

from dataclasses import dataclass

from analog.circuit.elements.base import Element, FieldSpec, Laws, one_node
from analog.model import laws as lw
from analog.model.checks import check_number
from analog.model.params import C0_DEFAULT


@dataclass(frozen=True)
class Chamber(Element):
    """A rigid air chamber to the atmosphere, capacitance ``c`` (SLPM s/kPa; C0 = 0.06)."""

    KIND = "chamber"
    SUMMARY = "rigid air volume to the atmosphere (capacitance C)"
    FIELDS = (FieldSpec("node", "node", "node of the chamber"),
              FieldSpec("c", "SLPM s/kPa", "pneumatic capacitance (the paper's C0)", C0_DEFAULT))
    NODE_ROLES = ("node",)

    name: str
    node: str
    c: float = C0_DEFAULT

    def __post_init__(self) -> None:
        one_node(self, "a chamber must sit on a node other than atm")
        object.__setattr__(self, "c", check_number(f"{self.name}.c", self.c, positive=True))

    def laws(self, s):
        return Laws(capacitances=((self.node, s.constant(self.c, f"{self.name}.c")),))


@dataclass(frozen=True)
class Bellows(Element):
    """A bellows actuator: capacitance C(p) = c0 + c1 p (SLPM s/kPa, c1 in SLPM s/kPa^2);
    c1 = 0 is a plain capacitor."""

    KIND = "bellows"
    SUMMARY = "actuator volume whose capacitance grows with pressure, C(p) = c0 + c1 p"
    FIELDS = (FieldSpec("node", "node", "node of the actuator"),
              FieldSpec("c0", "SLPM s/kPa", "capacitance at 0 kPa"),
              FieldSpec("c1", "SLPM s/kPa^2", "growth of the capacitance with pressure", 0.0))
    NODE_ROLES = ("node",)

    name: str
    node: str
    c0: float
    c1: float = 0.0

    def __post_init__(self) -> None:
        one_node(self, "a bellows must sit on a node other than atm")
        object.__setattr__(self, "c0", check_number(f"{self.name}.c0", self.c0, positive=True))
        object.__setattr__(self, "c1", check_number(f"{self.name}.c1", self.c1, nonneg=True))

    def laws(self, s):
        if self.c1 == 0.0:   # a plain capacitor: no pressure term in the ODE
            return Laws(capacitances=((self.node, s.constant(self.c0, f"{self.name}.c0")),))
        cap = lw.bellows_capacitance().xreplace(
            {lw.p: s.pressure(self.node), lw.c0: s.constant(self.c0, f"{self.name}.c0"),
             lw.c1: s.constant(self.c1, f"{self.name}.c1")})
        return Laws(capacitances=((self.node, cap),))
