"""Restrictions between two nodes: a fixed orifice, a tube, a time-varying pinch.

An orifice (also a ``round_orifice``) takes a gas law (``gas``): ``incompressible``, the
analogue's law at the atmosphere's density (the default), ``mean_density`` or ``choked``
(ISO 6358 with critical pressure ratio ``critical_ratio``), from ``model/compressible``. Tubes
and pinches keep their laws (docs/model.md, "Compressibility").
"""

from __future__ import annotations

from dataclasses import dataclass

from typing import Any, cast

from analog.circuit.elements.base import Element, Flow, Laws, node_field, param, set_number, two_nodes
from analog.circuit.profiles import Profile
from analog.model.checks import ATMOSPHERE, check_number
from analog.model.law_constants import B_IDEAL_NOZZLE, ORIFICE_GAS_LAWS
from analog.model.params import ParameterError, ValveParams

#: kPa; the orifice uses the valve's default regularisation scale (one number, one place)
#: (a field with a default: never dataclasses.MISSING)
DEFAULT_SQEPS = cast(float, ValveParams.__dataclass_fields__["sqrt_eps_kpa"].default)


# The two fields an orifice kind adds for its gas law (``Orifice``, ``geometric.RoundOrifice``),
# declared here once: each kind writes ``gas: str = gas_field()`` and
# ``critical_ratio: float = critical_ratio_field()`` as its last two fields.


def gas_field() -> Any:
    """The ``gas`` field of an orifice kind: its gas law (``check_gas``)."""
    return param(
        "incompressible",
        role="choice",
        help=f"gas law, one of {ORIFICE_GAS_LAWS}: atmosphere's density, "
        "density at the mean pressure, or choked (ISO 6358)",
    )


def critical_ratio_field() -> Any:
    """The ``critical_ratio`` field of an orifice kind: b of the choked law (``check_gas``)."""
    return param(
        B_IDEAL_NOZZLE,
        help="critical pressure ratio b of the choked law (0.528: ideal nozzle); only the choked law uses it",
    )


def check_gas(element) -> None:
    """Validate an orifice's ``gas`` and ``critical_ratio`` in place (0 <= b < 1)."""
    if element.gas not in ORIFICE_GAS_LAWS:
        raise ParameterError(f"{element.name}.gas: expected one of {ORIFICE_GAS_LAWS}, got {element.gas!r}")
    b = check_number(f"{element.name}.critical_ratio", element.critical_ratio, nonneg=True)
    if not b < 1.0:
        raise ParameterError(
            f"{element.name}.critical_ratio: a critical pressure ratio must be below 1 (0 <= b < 1), got {b}"
        )
    object.__setattr__(element, "critical_ratio", b)


def orifice_rate(element, s, r, sqeps):
    """The flow (SLPM, a -> b) of an orifice ``element`` by its gas law, on the symbols ``r``
    (kPa/SLPM^2) and ``sqeps`` (kPa) its kind made: c = 1/sqrt(r)."""
    import sympy as sp

    from analog.model import compressible
    from analog.model import laws as lw

    pa, pb = s.pressure(element.a), s.pressure(element.b)
    if element.gas == "incompressible":  # the analogue's own law, as it always was
        return lw.orifice_flow().xreplace({lw.dp: pa - pb, lw.r: r, lw.sqeps: sqeps})
    values = {compressible.pa: pa, compressible.pb: pb, compressible.c: 1 / sp.sqrt(r), compressible.sqeps: sqeps}
    if element.gas == "choked":
        values[compressible.b_crit] = s.constant(element.critical_ratio, f"{element.name}.critical_ratio")
    return compressible.orifice_gas_flow(element.gas).xreplace(values)


@dataclass(frozen=True)
class Orifice(Element):
    """A fixed orifice from ``a`` to ``b``: Delta p = r Q^2 (r in kPa/SLPM^2), signed and
    regularised by ``sqrt_eps_kpa`` like the valve; r holds at the atmosphere's density, and
    ``gas`` chooses how the flow follows the density (``model/compressible``)."""

    KIND = "orifice"
    SUMMARY = "fixed orifice, Delta p = r Q^2 (signed, regularised root)"

    name: str
    a: str = node_field(help="upstream node")
    b: str = node_field(help="downstream node")
    r: float = param(unit="kPa/SLPM^2", help="restriction")
    sqrt_eps_kpa: float = param(DEFAULT_SQEPS, unit="kPa", help="regularisation scale of the root")
    gas: str = gas_field()
    critical_ratio: float = critical_ratio_field()

    def __post_init__(self) -> None:
        two_nodes(self, "orifice")
        set_number(self, "r", positive=True)
        set_number(self, "sqrt_eps_kpa", positive=True)
        check_gas(self)

    def laws(self, s):
        q = orifice_rate(self, s, s.constant(self.r), s.constant(self.sqrt_eps_kpa))
        return Laws(flows=(Flow(self.a, self.b, q),), traces={f"q({self.name})": q})

    def trace_names(self):
        return (f"q({self.name})",)


@dataclass(frozen=True)
class Tube(Element):
    """A tube from ``a`` to ``b``: linear resistance ``r`` (kPa/SLPM), optionally with its own
    volume ``c`` (SLPM s/kPa), lumped half at each end."""

    KIND = "tube"
    SUMMARY = "tube: linear resistance r, optionally with its own volume c (half at each end)"

    name: str
    a: str = node_field(help="one end")
    b: str = node_field(help="other end")
    r: float = param(unit="kPa/SLPM", help="linear resistance")
    c: float = param(0.0, unit="SLPM s/kPa", help="volume of the tube as capacitance")

    def __post_init__(self) -> None:
        two_nodes(self, "tube")
        object.__setattr__(self, "r", check_number(f"{self.name}.r", self.r, positive=True))
        object.__setattr__(self, "c", check_number(f"{self.name}.c", self.c, nonneg=True))

    def capacitance_nodes(self):
        """Both ends but the atmosphere, when the tube has a volume (half of it at each)."""
        return tuple(n for n in (self.a, self.b) if self.c > 0 and n != ATMOSPHERE)

    def laws(self, s):
        from analog.model import laws as lw

        q = lw.linear_flow().xreplace({lw.dp: s.pressure(self.a) - s.pressure(self.b), lw.r: s.constant(self.r)})
        caps = tuple((n, s.constant(self.c / 2)) for n in self.capacitance_nodes())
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

    name: str
    a: str = node_field(help="one end")
    b: str = node_field(help="other end")
    r_schedule: Profile = param(unit="kPa/SLPM or kPa/SLPM^2 profile", help="restriction over time (scene key r)")
    law: str = param("linear", role="choice", help=f"flow law, one of {PINCH_LAWS}")
    sqrt_eps_kpa: float = param(DEFAULT_SQEPS, unit="kPa", help="regularisation scale (orifice law)")

    def __post_init__(self) -> None:
        two_nodes(self, "pinch")
        if self.law not in PINCH_LAWS:
            raise ParameterError(f"{self.name}.law: expected one of {PINCH_LAWS}, got {self.law!r}")
        if not isinstance(self.r_schedule, Profile):
            raise ParameterError(f"{self.name}.r: expected a Profile")
        if min(v for _, v in self.r_schedule.points) <= 0:
            raise ParameterError(f"{self.name}.r: the restriction must stay > 0 at every point")
        set_number(self, "sqrt_eps_kpa", positive=True)

    def laws(self, s):
        from analog.model import laws as lw

        r = s.profile(self.r_schedule)
        subs = {lw.dp: s.pressure(self.a) - s.pressure(self.b), lw.r: r}
        if self.law == "orifice":
            q = lw.orifice_flow().xreplace({**subs, lw.sqeps: s.constant(self.sqrt_eps_kpa)})
        else:
            q = lw.linear_flow().xreplace(subs)
        return Laws(flows=(Flow(self.a, self.b, q),), traces={f"q({self.name})": q, f"r({self.name})": r})

    def trace_names(self):
        return (f"q({self.name})", f"r({self.name})")
