"""Restrictions given by their geometry in mm, for air at a stated temperature: a round tube
(laminar to turbulent) and a round orifice (diameter and discharge coefficient or loss factor).

They are kinds of their own beside ``tube`` and ``orifice``, whose r-parameter forms stay as
they are: the geometry is what the user gives, and the coefficients of the laws (``model/ducts``,
``model/air``) are derived from it where the element is made.
"""

from __future__ import annotations

from dataclasses import dataclass

from analog.circuit.elements.base import Element, Flow, Laws, node_field, param, set_number, two_nodes
from analog.circuit.elements.restrictions import DEFAULT_SQEPS, check_gas, critical_ratio_field, gas_field, orifice_rate
from analog.model import air, ducts
from analog.model.checks import ATMOSPHERE, check_number
from analog.model.params import ParameterError

#: mm: bores below 0.05 mm or above 100 mm, tubes beyond 100 m, are refused as slips of unit
MAX_D_MM, MIN_D_MM, MAX_LENGTH_MM = 100.0, 0.05, 1e5


def _diameter(element, field: str = "d_mm") -> None:
    d = check_number(f"{element.name}.{field}", getattr(element, field), positive=True)
    if not MIN_D_MM <= d <= MAX_D_MM:
        raise ParameterError(f"{element.name}.{field}: expected a bore between {MIN_D_MM} and {MAX_D_MM} mm, got {d}")
    object.__setattr__(element, field, d)


def _temperature(element) -> None:
    object.__setattr__(
        element, "temperature_c", air.check_temperature(f"{element.name}.temperature_c", element.temperature_c)
    )


@dataclass(frozen=True)
class RoundTube(Element):
    """A round tube from ``a`` to ``b``, inner diameter ``d_mm`` and length ``length_mm``, of air
    at ``temperature_c``: laminar (Hagen-Poiseuille) up to Re 2242, then Churchill's (1977)
    transition and Blasius-turbulent flow (``laws.tube_flow``). With ``volume`` its inner volume
    is a capacitance (``air.isothermal_capacitance``), half at each end as ``tube``'s.

    Fully developed flow in a smooth tube; with ``minor_losses`` an entrance and an exit loss,
    K = 1.5 on the mean velocity (``ducts.ENTRANCE_EXIT_K``), in series. Bends and fittings are
    not counted.
    """

    KIND = "round_tube"
    SUMMARY = "tube from its inner diameter and length (mm): laminar to turbulent air flow, optional own volume"

    name: str
    a: str = node_field(help="one end")
    b: str = node_field(help="other end")
    d_mm: float = param(unit="mm", help="inner diameter")
    length_mm: float = param(unit="mm", help="length")
    temperature_c: float = param(air.T_DEFAULT_C, unit="°C", help="temperature of the air")
    volume: bool = param(False, unit="true/false", help="add the tube's inner volume as capacitance, half at each end")
    minor_losses: bool = param(
        False, unit="true/false", help="add entrance and exit losses, K = 1.5 on the mean velocity (docs/model.md)"
    )

    def __post_init__(self) -> None:
        two_nodes(self, "tube")
        _diameter(self)
        length = check_number(f"{self.name}.length_mm", self.length_mm, positive=True)
        if length > MAX_LENGTH_MM:
            raise ParameterError(f"{self.name}.length_mm: expected at most {MAX_LENGTH_MM:g} mm, got {length}")
        object.__setattr__(self, "length_mm", length)
        _temperature(self)
        for flag in ("volume", "minor_losses"):
            if not isinstance(getattr(self, flag), bool):
                raise ParameterError(f"{self.name}.{flag}: expected true or false, got {getattr(self, flag)!r}")

    @property
    def laminar_resistance(self) -> float:
        """Hagen-Poiseuille resistance, kPa/SLPM."""
        return ducts.laminar_resistance(self.d_mm, self.length_mm, self.temperature_c)

    @property
    def blasius_coefficient(self) -> float:
        """Blasius coefficient, kPa/SLPM^(7/4)."""
        return ducts.blasius_coefficient(self.d_mm, self.length_mm, self.temperature_c)

    @property
    def transition_kpa(self) -> float:
        """Pressure drop where the laminar flow reaches Re 2242 and the transition begins, kPa."""
        return ducts.transition_kpa(self.laminar_resistance, self.d_mm, self.temperature_c)

    @property
    def turbulent_share(self) -> float:
        """beta of the tube law: (Q_Blasius / Q_laminar)^(56/3) at ``transition_kpa``."""
        return ducts.turbulent_share(self.laminar_resistance, self.blasius_coefficient, self.transition_kpa)

    @property
    def minor_restriction(self) -> float:
        """r (kPa/SLPM^2) of the entrance and exit losses, 0 without ``minor_losses``."""
        if not self.minor_losses:
            return 0.0
        return ducts.minor_restriction(self.d_mm, ducts.ENTRANCE_EXIT_K, self.temperature_c)

    @property
    def capacitance(self) -> float:
        """The tube's own capacitance, SLPM s/kPa (0 without ``volume``)."""
        if not self.volume:
            return 0.0
        return air.isothermal_capacitance(ducts.tube_volume_m3(self.d_mm, self.length_mm), self.temperature_c)

    def capacitance_nodes(self):
        """Both ends but the atmosphere, when the tube has a volume (half of it at each)."""
        return tuple(n for n in (self.a, self.b) if self.capacitance > 0 and n != ATMOSPHERE)

    def reynolds(self, q_slpm: float) -> float:
        """Reynolds number at the flow ``q_slpm``."""
        return ducts.reynolds(q_slpm, self.d_mm, self.temperature_c)

    def laws(self, s):
        from analog.model import laws as lw

        values = {
            lw.dp: s.pressure(self.a) - s.pressure(self.b),
            lw.g: s.constant(1.0 / self.laminar_resistance, f"{self.name}.g_lam"),
            lw.inv_dpt: s.constant(1.0 / self.transition_kpa, f"{self.name}.inv_dpt"),
            lw.beta_root: s.constant(self.turbulent_share**0.5, f"{self.name}.beta_root"),
        }
        if self.minor_losses:
            values[lw.r_minor_root] = s.constant(self.minor_restriction**0.5, f"{self.name}.r_minor_root")
        q = lw.tube_flow(self.minor_losses).xreplace(values)
        caps = tuple((n, s.constant(self.capacitance / 2, f"{self.name}.c")) for n in self.capacitance_nodes())
        return Laws(flows=(Flow(self.a, self.b, q),), capacitances=caps, traces={f"q({self.name})": q})

    def trace_names(self):
        return (f"q({self.name})",)


@dataclass(frozen=True)
class RoundOrifice(Element):
    """A round orifice from ``a`` to ``b``, bore ``d_mm``, of air at ``temperature_c``, with a
    discharge coefficient ``cd`` or a loss factor ``loss_k`` on the bore's velocity (one of the
    two; K = 1/Cd^2): Delta p = rho Q^2 / (2 Cd^2 A^2), the ``orifice`` law with that r
    (``ducts.orifice_restriction``), signed and regularised by ``sqrt_eps_kpa``.

    By default the density is the atmosphere's: good while Delta p is small against 101 kPa.
    ``gas`` takes it at the mean pressure, or lets the orifice choke (ISO 6358, near 90 kPa gauge
    upstream against the atmosphere), isothermal at ``temperature_c`` (``model/compressible``).
    """

    KIND = "round_orifice"
    SUMMARY = "orifice from its bore (mm) and discharge coefficient Cd or loss factor K, for air"

    name: str
    a: str = node_field(help="upstream node")
    b: str = node_field(help="downstream node")
    d_mm: float = param(unit="mm", help="bore diameter")
    cd: float | None = param(None, help="discharge coefficient (0.61 for a sharp edge); give cd or loss_k")
    loss_k: float | None = param(None, help="loss factor on the bore's velocity, K = 1/Cd^2; give cd or loss_k")
    temperature_c: float = param(air.T_DEFAULT_C, unit="°C", help="temperature of the air")
    sqrt_eps_kpa: float = param(DEFAULT_SQEPS, unit="kPa", help="regularisation scale of the root")
    gas: str = gas_field()
    critical_ratio: float = critical_ratio_field()

    def __post_init__(self) -> None:
        two_nodes(self, "orifice")
        _diameter(self)
        if (self.cd is None) == (self.loss_k is None):
            raise ParameterError(f"{self.name}: give one of cd (discharge coefficient) or loss_k (loss factor)")
        if self.cd is not None:
            cd = check_number(f"{self.name}.cd", self.cd, positive=True)
            if cd > 1.0:
                raise ParameterError(f"{self.name}.cd: a discharge coefficient is at most 1, got {cd}")
            object.__setattr__(self, "cd", cd)
        else:
            k = check_number(f"{self.name}.loss_k", self.loss_k, positive=True)
            if k < 1.0:  # K = 1/Cd^2: K < 1 would be a discharge coefficient above 1
                raise ParameterError(f"{self.name}.loss_k: a loss factor is at least 1 (K = 1/Cd^2), got {k}")
            object.__setattr__(self, "loss_k", k)
        _temperature(self)
        set_number(self, "sqrt_eps_kpa", positive=True)
        check_gas(self)

    @property
    def discharge_coefficient(self) -> float:
        """Cd, given or 1/sqrt(K)."""
        if self.cd is not None:
            return self.cd
        assert self.loss_k is not None  # one of the two, checked where the orifice is made
        return self.loss_k**-0.5

    @property
    def r(self) -> float:
        """The orifice law's restriction, kPa/SLPM^2."""
        return ducts.orifice_restriction(self.d_mm, self.discharge_coefficient, self.temperature_c)

    def laws(self, s):
        q = orifice_rate(
            self, s, s.constant(self.r, f"{self.name}.r"), s.constant(self.sqrt_eps_kpa, f"{self.name}.sqrt_eps_kpa")
        )
        return Laws(flows=(Flow(self.a, self.b, q),), traces={f"q({self.name})": q})

    def trace_names(self):
        return (f"q({self.name})",)
