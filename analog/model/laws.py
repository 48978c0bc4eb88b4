"""The laws of the passive elements, written once as sympy expressions (like ``physics``).

The element kinds (``circuit/elements``) build their laws on these; the ODE assembler compiles
them and the netlist writer renders them (``backends/spice/render.py``), so the orifice and the
restrictions, too, exist once.
The orifice reuses the valve's signed, regularised square root (``physics.signed_sqrt``):
Delta p = R Q^2 becomes Q = ssqrt(Delta p) / sqrt(R), odd in Delta p and smooth at 0.

Symbols: ``dp`` (pressure difference a -> b, kPa), ``p`` (node pressure, kPa),
``r`` (restriction: kPa/SLPM^2 for the orifice, kPa/SLPM for linear), ``sqeps`` (kPa),
``c0`` (SLPM s/kPa) and ``c1`` (SLPM s/kPa^2) of the bellows capacitance; ``x`` (dome
position, mm), ``gain`` (1/s) and ``target`` (mm) of a push on the dome; ``vol`` (stored
standard volume of a bellows, SLPM s) and ``p0`` (its initial pressure, kPa); ``g``
(conductance: SLPM/kPa, or SLPM/sqrt(kPa) for an orifice-law check valve), ``inv_dpx`` (1 /
the tube's laminar-turbulent crossover pressure, 1/kPa), ``p_crack`` and ``width`` (kPa) of a
check valve.
"""

from __future__ import annotations

import math

import sympy as sp

from analog.model import physics as ph

dp, p, r, sqeps, c0, c1 = sp.symbols("dp p r sqeps c0 c1", real=True)
x, gain, target = sp.symbols("x gain target", real=True)
vol, p0 = sp.symbols("vol p0", real=True)
g, inv_dpx, p_crack, width = sp.symbols("g inv_dpx p_crack width", real=True)

#: a check valve's opening at its cracking pressure: "cracking" is where flow starts (the
#: datasheet meaning), taken as 1 % of the open valve's conductance
CRACK_OPENING = 0.01
#: where the step is half open, in widths above the cracking pressure: tanh(-CRACK_SHIFT) =
#: 2 CRACK_OPENING - 1, i.e. atanh(0.98) = 2.298 widths
CRACK_SHIFT = math.atanh(1.0 - 2.0 * CRACK_OPENING)

#: exponent of the tube's blend: friction factors at one pressure drop add as f^(7/3)
TUBE_BLEND = sp.Rational(7, 3)


def orifice_flow():
    """Q (SLPM) through a fixed orifice, Delta p = R Q^2 (Eq. 3) signed and regularised."""
    return ph.signed_sqrt(dp, sqeps) / sp.sqrt(r)


def linear_flow():
    """Q (SLPM) through a linear restriction (a tube): Q = Delta p / R."""
    return dp / r


def tube_flow():
    """Q (SLPM) through a round tube, laminar at low flow and Blasius-turbulent at high flow:
    Q = g dp (1 + (dp / dp_x)^2)^(-3/14), g the Hagen-Poiseuille conductance, dp_x the pressure
    drop where the two laws give one flow (``ducts.crossover_kpa``, Re = 1188 there).

    It is the Churchill-Usagi blend Q^(-14/3) = Q_lam^(-14/3) + Q_turb^(-14/3) of the two laws'
    flows at one pressure drop, i.e. f^(7/3) = f_lam^(7/3) + f_Blasius^(7/3): the exponent is the
    one that makes (Q_lam / Q_turb)^n = (dp / dp_x)^2 a polynomial, so the law is odd in dp,
    analytic (no |dp|, no root of 0: ngspice's pow sees a base >= 1) and increasing for every dp.
    At one pressure drop its flow is within 0.2 % of Hagen-Poiseuille's below Re 100 and 0.3 %
    of Blasius's above Re 4000; at Re 1188 it is 14 % below either (the transition is spread
    smoothly around the crossing of the laws, not a jump of f at Re 2300).
    """
    exponent = -1 / (2 * TUBE_BLEND)   # -3/14: Q ~ (f)^(-1/2) at one pressure drop
    return g * dp * (1 + (dp * inv_dpx) ** 2) ** exponent


def check_valve_opening():
    """Opening of a check valve, 0 (shut) to 1 (open): a smooth step that starts at the cracking
    pressure, s = (1 + tanh((dp - p_crack) / width - CRACK_SHIFT)) / 2: s = CRACK_OPENING (1 %)
    at dp = p_crack, half open CRACK_SHIFT (2.30) widths above it, open to 1 - 2e-9 at 12.3
    widths above; below cracking it falls as exp(2 (dp - p_crack) / width) (2e-11 at 10 widths
    under)."""
    return (1 + sp.tanh((dp - p_crack) / width - sp.Float(CRACK_SHIFT))) / 2


def check_valve_flow(orifice: bool = False):
    """Q (SLPM) through a check valve: its conductance g, switched on by ``check_valve_opening``,
    times dp (linear) or the signed root of dp (``orifice``). The flow has the sign of dp (the
    valve never pumps), and with dp < 0 the opening shuts it: backflow is blocked."""
    drive = ph.signed_sqrt(dp, sqeps) if orifice else dp
    return g * check_valve_opening() * drive


def bellows_capacitance():
    """Capacitance of a bellows actuator, C(p) = c0 + c1 p (SLPM s/kPa): the volume grows
    with pressure, so the capacitance may rise with it (c1 = 0: a rigid-like chamber)."""
    return c0 + c1 * p


def bellows_charge():
    """Standard volume stored in the bellows at gauge pressure p, SLPM s: the integral of C(p)
    from 0 to p (c0 p + c1 p^2 / 2)."""
    s = sp.Dummy("s", real=True)
    return sp.expand(sp.integrate(bellows_capacitance().subs(p, s), (s, 0, p)))


def bellows_pressure():
    """The inverse of ``bellows_charge``: pressure (kPa) at stored volume ``vol`` (SLPM s), in
    the form 2 vol / (c0 + sqrt(c0^2 + 2 c1 vol)) that stays exact as c1 -> 0 (a test checks
    that it inverts ``bellows_charge``). ngspice integrates ``vol`` on a 1 F capacitor and sets
    the node pressure from it, so the nonlinear capacitance needs neither ``ddt()`` nor a
    nonlinear capacitor (both failed beside a valve: "timestep too small")."""
    return 2 * vol / (c0 + sp.sqrt(c0 ** 2 + 2 * c1 * vol))


def finger_velocity():
    """Extra dome velocity (mm/s) while a finger pushes the dome towards ``target`` (mm) with
    ``gain`` (1/s; 0 when not pushing). It adds to the dome law of ``physics``; it does not
    change it: with gain g the dome settles within about A_v/(b g) mm per kPa of imbalance."""
    return gain * (target - x)
