"""Restrictions between two nodes: a fixed orifice, a tube, a time-varying pinch."""

from __future__ import annotations

from dataclasses import dataclass

from analog.circuit.elements.base import Element, FieldSpec, Flow, Laws, two_nodes
from analog.circuit.profiles import Profile
from analog.model import laws as lw
from analog.model.checks import ATMOSPHERE, check_number
from analog.model.params import ParameterError, ValveParams

#: kPa; the orifice uses the valve's default regularisation scale (one number, one place)
DEFAULT_SQEPS = ValveParams.__dataclass_fields__["sqrt_eps_kpa"].default


@dataclass(frozen=True)
class Orifice(Element):
    """A fixed orifice from ``a`` to ``b``: Delta p = r Q^2 (r in kPa/SLPM^2), signed and
    regularised by ``sqrt_eps_kpa`` like the valve."""

    KIND = "orifice"
    SUMMARY = "fixed orifice, Delta p = r Q^2 (signed, regularised root)"
    FIELDS = (FieldSpec("a", "node", "upstream node"), FieldSpec("b", "node", "downstream node"),
              FieldSpec("r", "kPa/SLPM^2", "restriction"),
              FieldSpec("sqrt_eps_kpa", "kPa", "regularisation scale of the root", DEFAULT_SQEPS))
    NODE_ROLES = ("a", "b")

    name: str
    a: str
    b: str
    r: float
    sqrt_eps_kpa: float = DEFAULT_SQEPS

    def __post_init__(self) -> None:
        two_nodes(self, "orifice")
        object.__setattr__(self, "r", check_number(f"{self.name}.r", self.r, positive=True))
        object.__setattr__(self, "sqrt_eps_kpa", check_number(f"{self.name}.sqrt_eps_kpa", self.sqrt_eps_kpa, positive=True))

    def laws(self, s):
        q = lw.orifice_flow().xreplace({lw.dp: s.pressure(self.a) - s.pressure(self.b),
                                        lw.r: s.constant(self.r), lw.sqeps: s.constant(self.sqrt_eps_kpa)})
        return Laws(flows=(Flow(self.a, self.b, q),), traces={f"q({self.name})": q})

    def trace_names(self):
        return (f"q({self.name})",)


@dataclass(frozen=True)
class Tube(Element):
    """A tube from ``a`` to ``b``: linear resistance ``r`` (kPa/SLPM), optionally with its own
    volume ``c`` (SLPM s/kPa), lumped half at each end."""

    KIND = "tube"
    SUMMARY = "tube: linear resistance r, optionally with its own volume c (half at each end)"
    FIELDS = (FieldSpec("a", "node", "one end"), FieldSpec("b", "node", "other end"),
              FieldSpec("r", "kPa/SLPM", "linear resistance"),
              FieldSpec("c", "SLPM s/kPa", "volume of the tube as capacitance", 0.0))
    NODE_ROLES = ("a", "b")

    name: str
    a: str
    b: str
    r: float
    c: float = 0.0

    def __post_init__(self) -> None:
        two_nodes(self, "tube")
        object.__setattr__(self, "r", check_number(f"{self.name}.r", self.r, positive=True))
        object.__setattr__(self, "c", check_number(f"{self.name}.c", self.c, nonneg=True))

    def laws(self, s):
        q = lw.linear_flow().xreplace({lw.dp: s.pressure(self.a) - s.pressure(self.b), lw.r: s.constant(self.r)})
        caps = tuple((n, s.constant(self.c / 2)) for n in (self.a, self.b) if self.c > 0 and n != ATMOSPHERE)
        return Laws(flows=(Flow(self.a, self.b, q),), capacitances=caps, traces={f"q({self.name})": q})

    def trace_names(self):
        return (f"q({self.name})",)


PINCH_LAWS = ("linear", "orifice")


@dataclass(frozen=True)
class Pinch(Element):
    """A time-varying restriction from ``a`` to ``b`` (a pinched tube): r(t) follows
    ``r_schedule``, kPa/SLPM for the ``linear`` law, kPa/SLPM^2 for the ``orifice`` law."""

    KIND = "pinch"
    SUMMARY = "time-varying restriction (a pinched tube), linear or orifice law"
    FIELDS = (FieldSpec("a", "node", "one end"), FieldSpec("b", "node", "other end"),
              FieldSpec("r_schedule", "kPa/SLPM or kPa/SLPM^2 profile", "restriction over time (scene key r)"),
              FieldSpec("law", "", f"flow law, one of {PINCH_LAWS}", "linear"),
              FieldSpec("sqrt_eps_kpa", "kPa", "regularisation scale (orifice law)", DEFAULT_SQEPS))
    NODE_ROLES = ("a", "b")

    name: str
    a: str
    b: str
    r_schedule: Profile
    law: str = "linear"
    sqrt_eps_kpa: float = DEFAULT_SQEPS

    def __post_init__(self) -> None:
        two_nodes(self, "pinch")
        if self.law not in PINCH_LAWS:
            raise ParameterError(f"{self.name}.law: expected one of {PINCH_LAWS}, got {self.law!r}")
        if not isinstance(self.r_schedule, Profile):
            raise ParameterError(f"{self.name}.r: expected a Profile")
        if min(v for _, v in self.r_schedule.points) <= 0:
            raise ParameterError(f"{self.name}.r: the restriction must stay > 0 at every point")
        object.__setattr__(self, "sqrt_eps_kpa", check_number(f"{self.name}.sqrt_eps_kpa", self.sqrt_eps_kpa, positive=True))

    def laws(self, s):
        r = s.profile(self.r_schedule)
        subs = {lw.dp: s.pressure(self.a) - s.pressure(self.b), lw.r: r}
        if self.law == "orifice":
            q = lw.orifice_flow().xreplace({**subs, lw.sqeps: s.constant(self.sqrt_eps_kpa)})
        else:
            q = lw.linear_flow().xreplace(subs)
        return Laws(flows=(Flow(self.a, self.b, q),), traces={f"q({self.name})": q, f"r({self.name})": r})

    def trace_names(self):
        return (f"q({self.name})", f"r({self.name})")
