"""Compressible gas laws of an orifice, and a rigid chamber's capacitance, written once (sympy).

The analogue's orifice law (``laws.orifice_flow``, Q = c ssqrt(Delta p), c = 1/sqrt(r)) takes
the density of the atmosphere. Flows here are standard flows (SLPM is a mass flow, ``air``),
and gauge pressures are turned absolute with ``air.P_ATM_KPA``. The gas is taken isothermal at
the temperature the orifice's c was calibrated at (a round orifice's ``temperature_c``): the
temperature then only enters through c.

**Density at the mean pressure** (``mean_density_orifice_flow``). The mass flow of a bore is
m = Cd A sqrt(2 rho Delta p) and Q_std = m / rho_std. With rho at the mean absolute pressure
p_m = p_atm + (p_a + p_b)/2 instead of at p_atm, rho = rho_atm p_m / p_atm (same temperature),
so Q = c ssqrt(Delta p) sqrt(p_m / p_atm): the law of ``laws.orifice_flow`` times that factor.

**Choked flow, ISO 6358** (``choked_orifice_flow``). With absolute pressures P_u = max(P_a, P_b)
upstream, P_d = min downstream and ratio pr = P_d / P_u, sonic conductance C_s and critical
ratio b (0.528 for an ideal nozzle of air, gamma = 1.4):

    Q = C_s P_u sqrt(1 - ((pr - b)/(1 - b))^2)   for pr > b (subsonic),
    Q = C_s P_u                                   for pr <= b (choked).

Since 1 - ((pr - b)/(1 - b))^2 = (1 - pr)(1 - 2b + pr)/(1 - b)^2 and P_u (1 - pr) = |Delta p|,
the subsonic branch is Q = C_s/(1 - b) sign(Delta p) sqrt(|Delta p|) sqrt((1 - 2b) P_u + P_d),
and with P_d = P_u - |Delta p| the last root is sqrt(2 (1 - b) P_u - |Delta p|), P_u = p_m +
|Delta p|/2: no division by P_u, no 0/0 as pr -> 1, and the signed root
is the package's regularised one (``physics.signed_sqrt``), so Delta p -> 0 stays smooth. The
choked plateau is the same expression with Delta p clamped to +-(1 - b) P_u (where pr = b): it
then reads C_s/(1 - b) sqrt((1 - b) P_u) sqrt((1 - b) P_u) = C_s P_u. The subsonic branch has
zero slope in Delta p at the clamp (the top of the ellipse), so the flow is C1 there: no kink
for ngspice's Newton iteration.

C_s is mapped from the orifice's c so that the small-Delta p flow at p = 0 gauge is the
incompressible law's: there pr -> 1 and Q -> C_s/(1 - b) sqrt(2 (1 - b) p_atm) sqrt(Delta p),
hence C_s = c sqrt((1 - b) / (2 p_atm)) (SLPM/kPa). Near any mean pressure the choked law
falls to the mean-density law at small Delta p (both are c sqrt(Delta p) sqrt(p_m / p_atm)).

Absolute pressures below ``P_ABS_FLOOR_KPA`` cannot occur in a physical circuit (gauge below
-101 kPa); the mean pressure is floored there so that a solver's trial step into them finds a
finite, real flow instead of the root of a negative number (which aborts ngspice).

**Rigid chamber** (``chamber_capacitance``). It stores the standard volume V p_abs / p_atm
(isothermal, at the standard temperature), so C = dV_std/dp = V / p_atm at every pressure: the
paper's constant C0 already is the isothermal ideal gas in standard-flow units. Filled fast
from a supply at the standard temperature with no heat exchange, the energy balance of the
chamber gives V/(gamma - 1) dp/dt = gamma/(gamma - 1) R T_s m, i.e. C = V / (gamma p_atm), again
constant (``adiabatic``). Venting adiabatically cools the gas and raises C while it empties;
that needs a temperature state and is not modelled: ``adiabatic`` is the fast-filling limit.
"""

from __future__ import annotations

import sympy as sp

from analog.model import physics as ph
from analog.model.air import P_ATM_KPA

# the names and the ideal nozzle's ratio: defined where element declarations read them without sympy
from analog.model.law_constants import B_IDEAL_NOZZLE, CHAMBER_PROCESSES, ORIFICE_GAS_LAWS  # noqa: F401

#: symbols: gauge pressures at the two ends (kPa), the incompressible orifice's c (SLPM/sqrt kPa),
#: the critical pressure ratio b and the root's regularisation scale (kPa)
pa, pb, c, b_crit, sqeps = sp.symbols("pa pb c b_crit sqeps", real=True)
#: intermediate symbols of the choked law: upstream absolute pressure and clamped Delta p, kPa
#: (ngspice computes them once on internal nodes of the subcircuit)
p_up, dp_eff = sp.symbols("p_up dp_eff", real=True)
#: symbols of the chamber: volume (L)
volume_l = sp.Symbol("volume_l", positive=True)
#: kPa: floor of the mean absolute pressure (see the module docstring)
P_ABS_FLOOR_KPA = 1.0
#: ratio of specific heats of air
GAMMA_AIR = 1.4
_P_ATM = sp.Float(P_ATM_KPA)


def mean_absolute_pressure():
    """Mean absolute pressure of the two ends, kPa, floored at ``P_ABS_FLOOR_KPA``."""
    return sp.Max(_P_ATM + (pa + pb) / 2, sp.Float(P_ABS_FLOOR_KPA))


def incompressible_orifice_flow():
    """Q (SLPM) from a to b at the atmosphere's density: c ssqrt(p_a - p_b) (``laws.orifice_flow``
    with c = 1/sqrt(r))."""
    return c * ph.signed_sqrt(pa - pb, sqeps)


def mean_density_orifice_flow():
    """Q (SLPM) from a to b with the gas density at the mean absolute pressure:
    c ssqrt(Delta p) sqrt(p_m / p_atm)."""
    return incompressible_orifice_flow() * sp.sqrt(mean_absolute_pressure() / _P_ATM)


def sonic_conductance():
    """ISO 6358 sonic conductance C_s (SLPM/kPa) that gives the orifice's c at small Delta p
    around the atmosphere: c sqrt((1 - b) / (2 p_atm))."""
    return c * sp.sqrt((1 - b_crit) / (2 * _P_ATM))


def upstream_absolute_pressure():
    """P_u = p_m + |Delta p| / 2, kPa (the larger of the two absolute pressures)."""
    return mean_absolute_pressure() + sp.Abs(pa - pb) / 2


def choked_clamp():
    """Delta p (kPa) clamped to +-(1 - b) P_u, where pr = b: the choked law's pressure drop, on
    the symbol ``p_up`` for P_u (``upstream_absolute_pressure``)."""
    reach = (1 - b_crit) * p_up
    return sp.Max(sp.Min(pa - pb, reach), -reach)


def choked_flow_of_clamped():
    """The choked law's flow (SLPM) on the symbols ``dp_eff`` (``choked_clamp``) and ``p_up``:
    C_s/(1 - b) ssqrt(dp_eff) sqrt((1 - 2b) P_u + P_d), P_d = P_u - |dp_eff|."""
    return (
        sonic_conductance()
        / (1 - b_crit)
        * ph.signed_sqrt(dp_eff, sqeps)
        * sp.sqrt(2 * (1 - b_crit) * p_up - sp.Abs(dp_eff))
    )


def choked_orifice_flow():
    """Q (SLPM) from a to b by ISO 6358 with critical ratio b: subsonic ellipse above b, sonic
    plateau C_s P_u at and below it (the module docstring derives the form)."""
    upstream = upstream_absolute_pressure()
    return choked_flow_of_clamped().xreplace({dp_eff: choked_clamp().xreplace({p_up: upstream}), p_up: upstream})


def orifice_gas_flow(law: str):
    """The orifice flow (SLPM, a -> b) of one of ``ORIFICE_GAS_LAWS``, in the symbols above."""
    if law not in ORIFICE_GAS_LAWS:
        raise ValueError(f"orifice gas law must be one of {ORIFICE_GAS_LAWS}, got {law!r}")
    return {
        "incompressible": incompressible_orifice_flow,
        "mean_density": mean_density_orifice_flow,
        "choked": choked_orifice_flow,
    }[law]()


def chamber_capacitance(process: str):
    """Capacitance (SLPM s/kPa) of a rigid chamber of ``volume_l`` litres at the standard
    temperature: 60 V / p_atm isothermal, 60 V / (gamma p_atm) adiabatic (60: SLPM s per SL)."""
    if process not in CHAMBER_PROCESSES:
        raise ValueError(f"chamber process must be one of {CHAMBER_PROCESSES}, got {process!r}")
    polytropic = 1 if process == "isothermal" else sp.Float(GAMMA_AIR)
    return 60 * volume_l / (polytropic * _P_ATM)
