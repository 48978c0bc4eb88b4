"""Air at atmospheric pressure, and the analogue's standard flow in SI units.

The analogue (docs/model.md) is incompressible: gauge pressures in kPa, flows in SLPM, the gas
density that of the atmosphere. The physical elements (a tube or an orifice from its geometry)
need the viscosity and density of air and the actual volume flow of one SLPM; they live here,
as plain functions, so each number has one source.

- **Standard state** of SLPM: 101.325 kPa and 20 °C (293.15 K). SLPM is a mass flow written as a
  volume flow at a standard state, and instruments differ (0 °C per DIN 1343, 20 °C, 25 °C);
  this package takes 20 °C so that a gas at the default temperature has one standard litre per
  litre at the atmosphere: C = V / p_atm for a rigid volume (``isothermal_capacitance``).
- **Atmosphere**: 101.325 kPa absolute, the gauge zero. The analogue evaluates the density at
  the atmosphere, whatever the gauge pressure (compressibility is not modelled).
- **Viscosity**: Sutherland's law mu = mu0 (T/T0)^(3/2) (T0 + S)/(T + S) with mu0 = 1.716e-5 Pa s,
  T0 = 273.15 K, S = 110.4 K (F. M. White, *Viscous Fluid Flow*, 3rd ed., Table 1-2): 1.8133e-5 Pa s
  at 20 °C (tables give 1.81e-5).
- **Density**: ideal gas rho = p / (R T), R = 287.05 J/(kg K) for dry air (ISO 2533, the standard
  atmosphere): 1.2041 kg/m^3 at 20 °C and 101.325 kPa (tables give 1.204).
"""

from __future__ import annotations

from analog.model.params import P_ATM_KPA, check_number

#: kPa, absolute pressure of the atmosphere and of the standard state (gauge 0): ``P_ATM_KPA``,
#: defined in ``params`` beside the gauge-pressure bound it sets
#: K, temperature of the standard state of SLPM, and the default gas temperature (20 °C)
T_STD_K = 293.15
#: degrees C, the default temperature of the air in a physical element
T_DEFAULT_C = 20.0
#: J/(kg K), specific gas constant of dry air (ISO 2533)
R_AIR = 287.05
#: Sutherland's law for air (White, Viscous Fluid Flow, Table 1-2): Pa s, K, K
SUTHERLAND_MU0, SUTHERLAND_T0, SUTHERLAND_S = 1.716e-5, 273.15, 110.4
#: m^3/s in one standard litre per minute
M3S_PER_SLPM = 1e-3 / 60.0


def kelvin(temperature_c: float) -> float:
    """Absolute temperature, K."""
    return temperature_c + 273.15


def viscosity_pa_s(temperature_c: float = T_DEFAULT_C) -> float:
    """Dynamic viscosity of air, Pa s (Sutherland's law; independent of pressure)."""
    t = kelvin(temperature_c)
    return SUTHERLAND_MU0 * (t / SUTHERLAND_T0) ** 1.5 * (SUTHERLAND_T0 + SUTHERLAND_S) / (t + SUTHERLAND_S)


def density_kg_m3(temperature_c: float = T_DEFAULT_C, p_abs_kpa: float = P_ATM_KPA) -> float:
    """Density of air, kg/m^3 (ideal gas), by default at the atmosphere."""
    return p_abs_kpa * 1e3 / (R_AIR * kelvin(temperature_c))


def actual_m3s_per_slpm(temperature_c: float = T_DEFAULT_C) -> float:
    """Volume flow (m^3/s) of one SLPM of air at the atmosphere and ``temperature_c``: the
    standard litre expands by T / T_std (the pressure is the standard one)."""
    return M3S_PER_SLPM * kelvin(temperature_c) / T_STD_K


def isothermal_capacitance(volume_m3: float, temperature_c: float = T_DEFAULT_C) -> float:
    """Capacitance (SLPM s/kPa) of a rigid volume of isothermal ideal gas.

    The stored standard volume is V_std = p_abs V T_std / (p_std T), so dV_std/dp = V T_std /
    (p_std T): at 20 °C it is V / p_atm (in SL/kPa; times 60 in SLPM s/kPa, 1 SLPM s = 1/60 SL).
    The chamber convention of docs/model.md reads the same way: C0 = 0.06 SLPM s/kPa = 1 mL/kPa
    is a rigid volume of 101.3 mL.
    """
    litres = volume_m3 * 1e3
    return 60.0 * litres * T_STD_K / (P_ATM_KPA * kelvin(temperature_c))


def check_temperature(what: str, temperature_c: float) -> float:
    """A gas temperature in °C between -50 and 200 (where the laws above are good to ~1 %)."""
    return check_number(what, temperature_c, lo=-50.0, hi=200.0)
