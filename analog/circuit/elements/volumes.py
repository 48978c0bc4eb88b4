"""Volumes to the atmosphere: a rigid chamber and a bellows actuator."""

from __future__ import annotations

from dataclasses import dataclass

from analog.circuit.elements.base import Element, Laws, node_field, one_node, param
from analog.model.checks import check_number
from analog.model.law_constants import CHAMBER_PROCESSES
from analog.model.params import C0_DEFAULT, ParameterError

#: mL: chamber volumes beyond 1000 L are refused as slips of unit
MAX_VOLUME_ML = 1e6


@dataclass(frozen=True)
class Chamber(Element):
    """A rigid air chamber to the atmosphere, capacitance ``c`` (SLPM s/kPa; C0 = 0.06), or
    given by its volume ``volume_ml`` and the ``process`` of its gas: isothermal, C = V / p_atm
    (101.3 mL is C0), or adiabatic filling, C = V / (1.4 p_atm) (``compressible.chamber_capacitance``).
    Either way C is constant: in standard-flow units the ideal gas's C does not depend on p.
    After construction ``c`` holds the capacitance in use."""

    KIND = "chamber"
    SUMMARY = "rigid air volume to the atmosphere (capacitance C, or volume and gas process)"

    name: str
    node: str = node_field(help="node of the chamber")
    c: float | None = param(
        None,
        unit="SLPM s/kPa",
        help=f"pneumatic capacitance (the paper's C0); default C0 = {C0_DEFAULT} unless volume_ml is given",
    )
    volume_ml: float | None = param(None, unit="mL", help="volume of the chamber, instead of c")
    process: str = param("isothermal", role="choice", help=f"with volume_ml: gas process, one of {CHAMBER_PROCESSES}")

    def __post_init__(self) -> None:
        one_node(self, "a chamber must sit on a node other than atm")
        if self.process not in CHAMBER_PROCESSES:
            raise ParameterError(f"{self.name}.process: expected one of {CHAMBER_PROCESSES}, got {self.process!r}")
        if self.volume_ml is None:
            if self.process != "isothermal":
                raise ParameterError(f"{self.name}.process: a process needs the chamber's volume_ml, not c")
            c = C0_DEFAULT if self.c is None else self.c
            object.__setattr__(self, "c", check_number(f"{self.name}.c", c, positive=True))
            return
        v = check_number(f"{self.name}.volume_ml", self.volume_ml, positive=True)
        if v > MAX_VOLUME_ML:
            raise ParameterError(f"{self.name}.volume_ml: expected at most {MAX_VOLUME_ML:g} mL, got {v}")
        if self.c is not None and not self.c == self.capacitance_of(v, self.process):
            # a chamber read back (dataclasses.replace) carries both; a user gives one
            raise ParameterError(f"{self.name}: give c or volume_ml, not both")
        object.__setattr__(self, "volume_ml", v)
        object.__setattr__(self, "c", self.capacitance_of(v, self.process))

    @staticmethod
    def capacitance_of(volume_ml: float, process: str) -> float:
        """Capacitance (SLPM s/kPa) of a rigid volume ``volume_ml`` (mL) with gas ``process``."""
        from analog.model import compressible  # the law is written once, in sympy

        return float(compressible.chamber_capacitance(process).subs(compressible.volume_l, volume_ml / 1e3))

    def capacitance_nodes(self):
        return (self.node,)

    def laws(self, s):
        return Laws(capacitances=tuple((n, s.constant(self.c, f"{self.name}.c")) for n in self.capacitance_nodes()))


@dataclass(frozen=True)
class Bellows(Element):
    """A bellows actuator: capacitance C(p) = c0 + c1 p (SLPM s/kPa, c1 in SLPM s/kPa^2);
    c1 = 0 is a plain capacitor."""

    KIND = "bellows"
    SUMMARY = "actuator volume whose capacitance grows with pressure, C(p) = c0 + c1 p"

    name: str
    node: str = node_field(help="node of the actuator")
    c0: float = param(unit="SLPM s/kPa", help="capacitance at 0 kPa")
    c1: float = param(0.0, unit="SLPM s/kPa^2", help="growth of the capacitance with pressure")

    def __post_init__(self) -> None:
        one_node(self, "a bellows must sit on a node other than atm")
        object.__setattr__(self, "c0", check_number(f"{self.name}.c0", self.c0, positive=True))
        object.__setattr__(self, "c1", check_number(f"{self.name}.c1", self.c1, nonneg=True))

    def capacitance_nodes(self):
        return (self.node,)

    def laws(self, s):
        if self.c1 == 0.0:  # a plain capacitor: no pressure term in the ODE
            return Laws(capacitances=((self.node, s.constant(self.c0, f"{self.name}.c0")),))
        from analog.model import laws as lw

        cap = lw.bellows_capacitance().xreplace(
            {
                lw.p: s.pressure(self.node),
                lw.c0: s.constant(self.c0, f"{self.name}.c0"),
                lw.c1: s.constant(self.c1, f"{self.name}.c1"),
            }
        )
        return Laws(capacitances=((self.node, cap),))
