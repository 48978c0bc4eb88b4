"""Resistances of a round tube and a round orifice from their geometry, in the analogue's units.

Plain functions of the geometry (mm) and the air temperature (°C) that give the coefficients of
the laws in ``laws`` (kPa, SLPM). The air and the standard flow are those of ``air``: the
density is that of the atmosphere, and Q_actual = Q [SLPM] * ``air.actual_m3s_per_slpm``.

Tube, inner diameter d and length L, fully developed flow (entrance and fittings not counted):

- laminar, Hagen-Poiseuille: Delta p = 128 mu L Q / (pi d^4), i.e. Darcy friction f = 64/Re;
- turbulent, Blasius (smooth tube, Re up to ~1e5): f = 0.3164 Re^(-1/4), so
  Delta p = 0.1582 (4/pi)^(7/4) mu^(1/4) rho^(3/4) L d^(-19/4) Q^(7/4);
- Re = 4 rho Q / (pi d mu).

Orifice, bore d, discharge coefficient Cd: Delta p = rho Q^2 / (2 Cd^2 A^2), A = pi d^2 / 4; a
loss factor K on the velocity in the bore is the same law with K = 1 / Cd^2.
"""

from __future__ import annotations

import math

from analog.model import air

#: Darcy friction: laminar f = LAMINAR_F / Re, Blasius f = BLASIUS_F * Re^(-1/4)
LAMINAR_F, BLASIUS_F = 64.0, 0.3164
#: Reynolds number where the two friction laws are equal, (64 / 0.3164)^(4/3) = 1188: the tube
#: law (``laws.tube_flow``) passes from one to the other there
RE_CROSSOVER = (LAMINAR_F / BLASIUS_F) ** (4.0 / 3.0)
_PA_PER_KPA = 1e3


def area_m2(d_mm: float) -> float:
    """Cross-section of a round bore, m^2."""
    return math.pi * (d_mm * 1e-3) ** 2 / 4.0


def tube_volume_m3(d_mm: float, length_mm: float) -> float:
    """Inner volume of a tube, m^3."""
    return area_m2(d_mm) * length_mm * 1e-3


def reynolds(q_slpm: float, d_mm: float, temperature_c: float = air.T_DEFAULT_C) -> float:
    """Reynolds number of a flow ``q_slpm`` in a bore of diameter ``d_mm``."""
    q = abs(q_slpm) * air.actual_m3s_per_slpm(temperature_c)
    return 4.0 * air.density_kg_m3(temperature_c) * q / (math.pi * d_mm * 1e-3 * air.viscosity_pa_s(temperature_c))


def laminar_resistance(d_mm: float, length_mm: float, temperature_c: float = air.T_DEFAULT_C) -> float:
    """Hagen-Poiseuille resistance of a tube, kPa/SLPM: Delta p = R Q."""
    d, length = d_mm * 1e-3, length_mm * 1e-3
    r_si = 128.0 * air.viscosity_pa_s(temperature_c) * length / (math.pi * d ** 4)   # Pa s/m^3
    return r_si * air.actual_m3s_per_slpm(temperature_c) / _PA_PER_KPA


def blasius_coefficient(d_mm: float, length_mm: float, temperature_c: float = air.T_DEFAULT_C) -> float:
    """Blasius coefficient of a tube, kPa/SLPM^(7/4): Delta p = k |Q|^(7/4)."""
    d, length = d_mm * 1e-3, length_mm * 1e-3
    mu, rho = air.viscosity_pa_s(temperature_c), air.density_kg_m3(temperature_c)
    k_si = BLASIUS_F / 2.0 * (4.0 / math.pi) ** 1.75 * mu ** 0.25 * rho ** 0.75 * length * d ** -4.75
    return k_si * air.actual_m3s_per_slpm(temperature_c) ** 1.75 / _PA_PER_KPA


def crossover_kpa(laminar_r: float, blasius_k: float) -> float:
    """Pressure drop (kPa) at which the laminar and the Blasius law give the same flow:
    dp / R = (dp / k)^(4/7), so dp = R^(7/3) / k^(4/3) (the tube's flow is then at Re 1188)."""
    return laminar_r ** (7.0 / 3.0) / blasius_k ** (4.0 / 3.0)


def orifice_restriction(d_mm: float, cd: float, temperature_c: float = air.T_DEFAULT_C) -> float:
    """The orifice law's r (kPa/SLPM^2, Delta p = r Q^2) of a bore ``d_mm`` with discharge
    coefficient ``cd``: r = rho / (2 Cd^2 A^2), Q converted to m^3/s."""
    rho, a = air.density_kg_m3(temperature_c), area_m2(d_mm)
    return rho / (2.0 * cd ** 2 * a ** 2) * air.actual_m3s_per_slpm(temperature_c) ** 2 / _PA_PER_KPA
