"""Resistances of a round tube and a round orifice from their geometry, in the analogue's units.

Plain functions of the geometry (mm) and the air temperature (°C) that give the coefficients of
the laws in ``laws`` (kPa, SLPM). The air and the standard flow are those of ``air``: the
density is that of the atmosphere, and Q_actual = Q [SLPM] * ``air.actual_m3s_per_slpm``.

Tube, inner diameter d and length L, fully developed flow in a smooth tube:

- laminar, Hagen-Poiseuille: Delta p = 128 mu L Q / (pi d^4), i.e. Darcy friction f = 64/Re;
- transition, the rising term of Churchill's correlation (``churchill_friction``):
  f = 8 (Re / 37530)^2; it meets the laminar law at Re = (8 * 37530^2)^(1/3) = 2242
  (``RE_TRANSITION``), where the laminar range ends;
- turbulent, Blasius (smooth tube, Re up to ~1e5): f = 0.3164 Re^(-1/4), so
  Delta p = 0.1582 (4/pi)^(7/4) mu^(1/4) rho^(3/4) L d^(-19/4) Q^(7/4);
- Re = 4 rho Q / (pi d mu).

The tube law (``laws.tube_flow``) joins the three from these coefficients; optional entrance
and exit losses add Delta p = K rho v^2 / 2 with K = ``ENTRANCE_EXIT_K`` (``minor_restriction``).

Orifice, bore d, discharge coefficient Cd: Delta p = rho Q^2 / (2 Cd^2 A^2), A = pi d^2 / 4; a
loss factor K on the velocity in the bore is the same law with K = 1 / Cd^2.
"""

from __future__ import annotations

import math

from analog.model import air

#: Darcy friction: laminar f = LAMINAR_F / Re, Blasius f = BLASIUS_F * Re^(-1/4)
LAMINAR_F, BLASIUS_F = 64.0, 0.3164
#: Churchill (1977)'s transition term: f = 8 (Re / CHURCHILL_B)^2
CHURCHILL_B = 37530.0
#: Reynolds number where the laminar law meets Churchill's transition term, 64/Re = 8 (Re/37530)^2:
#: the laminar range ends there (2242)
RE_TRANSITION = (LAMINAR_F / 8.0 * CHURCHILL_B**2) ** (1.0 / 3.0)
#: loss factors on the tube's mean velocity: a sharp-edged entrance from a large volume (0.5) and
#: the exit into one, which loses the whole kinetic energy (1.0); textbook values (e.g. White,
#: Fluid Mechanics, Sec. 6.9)
ENTRANCE_K, EXIT_K = 0.5, 1.0
ENTRANCE_EXIT_K = ENTRANCE_K + EXIT_K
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
    r_si = 128.0 * air.viscosity_pa_s(temperature_c) * length / (math.pi * d**4)  # Pa s/m^3
    return r_si * air.actual_m3s_per_slpm(temperature_c) / _PA_PER_KPA


def blasius_coefficient(d_mm: float, length_mm: float, temperature_c: float = air.T_DEFAULT_C) -> float:
    """Blasius coefficient of a tube, kPa/SLPM^(7/4): Delta p = k |Q|^(7/4)."""
    d, length = d_mm * 1e-3, length_mm * 1e-3
    mu, rho = air.viscosity_pa_s(temperature_c), air.density_kg_m3(temperature_c)
    k_si = BLASIUS_F / 2.0 * (4.0 / math.pi) ** 1.75 * mu**0.25 * rho**0.75 * length * d**-4.75
    return k_si * air.actual_m3s_per_slpm(temperature_c) ** 1.75 / _PA_PER_KPA


def churchill_friction(re: float, relative_roughness: float = 0.0) -> float:
    """Darcy friction factor of Churchill's correlation, one formula for laminar, transition and
    turbulent flow (S. W. Churchill, "Friction-factor equation spans all fluid-flow regimes",
    Chem. Eng. 84 (24), 91-92, 1977): f = 8 ((8/Re)^12 + (A + B)^(-3/2))^(1/12),
    A = (2.457 ln(1 / ((7/Re)^0.9 + 0.27 eps/d)))^16, B = (37530/Re)^16. The reference the tube
    law is tested against (it cannot be solved for Q explicitly, so it is not the law itself)."""
    a = (2.457 * math.log(1.0 / ((7.0 / re) ** 0.9 + 0.27 * relative_roughness))) ** 16
    b = (CHURCHILL_B / re) ** 16
    return 8.0 * ((8.0 / re) ** 12 + (a + b) ** -1.5) ** (1.0 / 12.0)


def transition_kpa(laminar_r: float, d_mm: float, temperature_c: float = air.T_DEFAULT_C) -> float:
    """Pressure drop (kPa) at which the laminar flow reaches ``RE_TRANSITION``: R Q_t, Q_t the
    flow (SLPM) at Re 2242 in a bore ``d_mm``."""
    return laminar_r * RE_TRANSITION / reynolds(1.0, d_mm, temperature_c)


def turbulent_share(laminar_r: float, blasius_k: float, dp_t_kpa: float) -> float:
    """beta = (Q_Blasius / Q_laminar)^(56/3) at the pressure drop ``dp_t_kpa``: how far the
    turbulent law lies below the laminar one where the laminar range ends (``laws.tube_flow``)."""
    q_lam, q_blasius = dp_t_kpa / laminar_r, (dp_t_kpa / blasius_k) ** (4.0 / 7.0)
    return (q_blasius / q_lam) ** (56.0 / 3.0)


def minor_restriction(d_mm: float, loss_k: float = ENTRANCE_EXIT_K, temperature_c: float = air.T_DEFAULT_C) -> float:
    """r (kPa/SLPM^2) of the loss Delta p = K rho v^2 / 2 on a bore's mean velocity,
    Delta p = r Q^2: an orifice of discharge coefficient 1/sqrt(K)."""
    return orifice_restriction(d_mm, loss_k**-0.5, temperature_c)


def orifice_restriction(d_mm: float, cd: float, temperature_c: float = air.T_DEFAULT_C) -> float:
    """The orifice law's r (kPa/SLPM^2, Delta p = r Q^2) of a bore ``d_mm`` with discharge
    coefficient ``cd``: r = rho / (2 Cd^2 A^2), Q converted to m^3/s."""
    rho, a = air.density_kg_m3(temperature_c), area_m2(d_mm)
    return rho / (2.0 * cd**2 * a**2) * air.actual_m3s_per_slpm(temperature_c) ** 2 / _PA_PER_KPA
