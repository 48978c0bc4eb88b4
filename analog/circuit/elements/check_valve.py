"""A check valve: flow from ``a`` to ``b`` once the pressure difference passes the cracking
pressure, none below it and none backwards. The cracking pressure is where flow starts (as
valve datasheets give it), not the half-open point (``laws.check_valve_opening``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from analog.circuit.elements.base import Element, Flow, Laws, node_field, param, set_number, two_nodes
from analog.circuit.elements.restrictions import DEFAULT_SQEPS
from analog.model.law_constants import CRACK_SHIFT
from analog.model.params import ParameterError

CHECK_VALVE_LAWS = ("linear", "orifice")
#: kPa: the default width of the opening step; the valve is 1 % open at cracking, half open
#: 1.15 kPa above it and open (> 1 - 2e-9) 6.15 kPa above
DEFAULT_WIDTH_KPA = 0.5
#: the opening at dp = 0, at most: then a backflow is below 0.25 % of g |dp|
BACKFLOW_OPENING = 0.0025
#: the cracking pressure in widths of the opening step, at least, for that: the step is
#: BACKFLOW_OPENING open atanh(1 - 2 BACKFLOW_OPENING) - CRACK_SHIFT = 0.70 widths below cracking
CRACK_WIDTHS = math.atanh(1.0 - 2.0 * BACKFLOW_OPENING) - CRACK_SHIFT


@dataclass(frozen=True)
class CheckValve(Element):
    """A check valve from ``a`` to ``b``: shut below the cracking pressure ``cracking_kpa`` (where
    flow starts: 1 % open there), opening above it to the conductance ``g`` (SLPM/kPa for the
    ``linear`` law, Q = g dp; SLPM/sqrt(kPa) for the ``orifice`` law, Q = g ssqrt(dp)), the
    opening a smooth step of width ``width_kpa`` (``laws.check_valve_opening``: tanh, so both back
    ends see a smooth law and ngspice's Newton steps have a derivative everywhere). Backflow (dp < 0) is blocked.

    A narrower step is closer to an ideal valve but stiffer: the steepest slope of Q, at the
    half-open point 2.30 widths above cracking, is about g dp / (2 width_kpa).
    """

    KIND = "check_valve"
    SUMMARY = "check valve: shut below the cracking pressure, conductance g above (smooth step)"

    name: str
    a: str = node_field(help="inlet: flow goes from a to b")
    b: str = node_field(help="outlet")
    cracking_kpa: float = param(
        unit="kPa",
        help="pressure difference a - b at which flow starts (1 % open; half "
        "open 2.30 x width_kpa above, fully open 12.3 x above)",
    )
    g: float = param(unit="SLPM/kPa or SLPM/kPa^0.5", help="conductance when open (linear or orifice law)")
    width_kpa: float = param(DEFAULT_WIDTH_KPA, unit="kPa", help="width of the opening step")
    law: str = param("linear", role="choice", help=f"flow law when open, one of {CHECK_VALVE_LAWS}")
    sqrt_eps_kpa: float = param(DEFAULT_SQEPS, unit="kPa", help="regularisation scale (orifice law)")

    def __post_init__(self) -> None:
        two_nodes(self, "check valve")
        set_number(self, "cracking_kpa", nonneg=True)
        set_number(self, "g", positive=True)
        set_number(self, "width_kpa", positive=True)
        if self.cracking_kpa < CRACK_WIDTHS * self.width_kpa:
            # the smooth step must be shut at dp <= 0: 0.70 widths below the cracking pressure it
            # is 0.25 % open, so the backflow stays below 0.25 % of g |dp|
            raise ParameterError(
                f"{self.name}.cracking_kpa: must be at least {CRACK_WIDTHS:.2f} x width_kpa "
                f"({CRACK_WIDTHS * self.width_kpa:.3g} kPa) so that the valve is shut against "
                f"backflow, got {self.cracking_kpa:g}; lower width_kpa for a smaller cracking "
                "pressure"
            )
        if self.law not in CHECK_VALVE_LAWS:
            raise ParameterError(f"{self.name}.law: expected one of {CHECK_VALVE_LAWS}, got {self.law!r}")
        set_number(self, "sqrt_eps_kpa", positive=True)

    def laws(self, s):
        from analog.model import laws as lw

        subs = {
            lw.dp: s.pressure(self.a) - s.pressure(self.b),
            lw.g: s.constant(self.g, f"{self.name}.g"),
            lw.p_crack: s.constant(self.cracking_kpa, f"{self.name}.cracking_kpa"),
            lw.width: s.constant(self.width_kpa, f"{self.name}.width_kpa"),
        }
        if self.law == "orifice":
            subs[lw.sqeps] = s.constant(self.sqrt_eps_kpa, f"{self.name}.sqrt_eps_kpa")
        q = lw.check_valve_flow(self.law == "orifice").xreplace(subs)
        return Laws(flows=(Flow(self.a, self.b, q),), traces={f"q({self.name})": q})

    def trace_names(self):
        return (f"q({self.name})",)
