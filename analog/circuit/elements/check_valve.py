"""A check valve: flow from ``a`` to ``b`` once the pressure difference passes the cracking
pressure, none below it and none backwards."""

from __future__ import annotations

from dataclasses import dataclass

from analog.circuit.elements.base import Element, FieldSpec, Flow, Laws, two_nodes
from analog.circuit.elements.restrictions import DEFAULT_SQEPS
from analog.model import laws as lw
from analog.model.checks import check_number
from analog.model.params import ParameterError

CHECK_VALVE_LAWS = ("linear", "orifice")
#: kPa: the default width of the opening step; the valve is shut (opening < 2e-9) 5 kPa below
#: cracking and open (> 1 - 2e-9) 5 kPa above
DEFAULT_WIDTH_KPA = 0.5
#: the cracking pressure in widths of the opening step, at least (then shut against backflow)
CRACK_WIDTHS = 3.0


@dataclass(frozen=True)
class CheckValve(Element):
    """A check valve from ``a`` to ``b``: shut below the cracking pressure ``cracking_kpa``, open
    above with conductance ``g`` (SLPM/kPa for the ``linear`` law, Q = g dp; SLPM/sqrt(kPa) for
    the ``orifice`` law, Q = g ssqrt(dp)), the opening a smooth step of width ``width_kpa``
    (``laws.check_valve_opening``: tanh, so both back ends see a smooth law and ngspice's Newton
    steps have a derivative everywhere). Backflow (dp < 0) is blocked.

    A narrower step is closer to an ideal valve but stiffer: the slope of Q at cracking is
    about g cracking_kpa / (2 width_kpa).
    """

    KIND = "check_valve"
    SUMMARY = "check valve: shut below the cracking pressure, conductance g above (smooth step)"
    FIELDS = (FieldSpec("a", "node", "inlet: flow goes from a to b"),
              FieldSpec("b", "node", "outlet"),
              FieldSpec("cracking_kpa", "kPa", "pressure difference a - b at which the valve opens (half open)"),
              FieldSpec("g", "SLPM/kPa or SLPM/kPa^0.5", "conductance when open (linear or orifice law)"),
              FieldSpec("width_kpa", "kPa", "width of the opening step", DEFAULT_WIDTH_KPA),
              FieldSpec("law", "", f"flow law when open, one of {CHECK_VALVE_LAWS}", "linear"),
              FieldSpec("sqrt_eps_kpa", "kPa", "regularisation scale (orifice law)", DEFAULT_SQEPS))
    NODE_ROLES = ("a", "b")

    name: str
    a: str
    b: str
    cracking_kpa: float
    g: float
    width_kpa: float = DEFAULT_WIDTH_KPA
    law: str = "linear"
    sqrt_eps_kpa: float = DEFAULT_SQEPS

    def __post_init__(self) -> None:
        two_nodes(self, "check valve")
        object.__setattr__(self, "cracking_kpa", check_number(f"{self.name}.cracking_kpa", self.cracking_kpa, nonneg=True))
        object.__setattr__(self, "g", check_number(f"{self.name}.g", self.g, positive=True))
        object.__setattr__(self, "width_kpa", check_number(f"{self.name}.width_kpa", self.width_kpa, positive=True))
        if self.cracking_kpa < CRACK_WIDTHS * self.width_kpa:
            # the smooth step must be shut at dp <= 0: at 3 widths below the cracking pressure it
            # is 0.25 % open, so the backflow stays below 0.25 % of g |dp|
            raise ParameterError(f"{self.name}.cracking_kpa: must be at least {CRACK_WIDTHS:g} x width_kpa "
                                 f"({CRACK_WIDTHS * self.width_kpa:g} kPa) so that the valve is shut against "
                                 f"backflow, got {self.cracking_kpa:g}; lower width_kpa for a smaller cracking pressure")
        if self.law not in CHECK_VALVE_LAWS:
            raise ParameterError(f"{self.name}.law: expected one of {CHECK_VALVE_LAWS}, got {self.law!r}")
        object.__setattr__(self, "sqrt_eps_kpa", check_number(f"{self.name}.sqrt_eps_kpa", self.sqrt_eps_kpa, positive=True))

    def laws(self, s):
        subs = {lw.dp: s.pressure(self.a) - s.pressure(self.b), lw.g: s.constant(self.g, f"{self.name}.g"),
                lw.p_crack: s.constant(self.cracking_kpa, f"{self.name}.cracking_kpa"),
                lw.width: s.constant(self.width_kpa, f"{self.name}.width_kpa")}
        if self.law == "orifice":
            subs[lw.sqeps] = s.constant(self.sqrt_eps_kpa, f"{self.name}.sqrt_eps_kpa")
        q = lw.check_valve_flow(self.law == "orifice").xreplace(subs)
        return Laws(flows=(Flow(self.a, self.b, q),), traces={f"q({self.name})": q})

    def trace_names(self):
        return (f"q({self.name})",)
