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
(conductance: SLPM/kPa, or SLPM/sqrt(kPa) for an orifice-law check valve), ``inv_dpt`` (1 /
the pressure drop where the tube's laminar range ends, 1/kPa), ``beta_root`` (the square root
of the tube's turbulent share there), ``r_minor_root`` (the root of its entrance and exit
losses' restriction, kPa^0.5/SLPM), ``p_crack`` and ``width``
(kPa) of a check valve.
"""

from __future__ import annotations

import sympy as sp

from analog.model import physics as ph
from analog.model.law_constants import CRACK_OPENING, CRACK_SHIFT  # noqa: F401 -- the check valve's step

dp, p, r, sqeps, c0, c1 = sp.symbols("dp p r sqeps c0 c1", real=True)
x, gain, target = sp.symbols("x gain target", real=True)
vol, p0 = sp.symbols("vol p0", real=True)
g, inv_dpt, p_crack, width = sp.symbols("g inv_dpt p_crack width", real=True)
#: written as squares of their roots, so that sympy (and the printer) see 1 + beta z^6 > 0 and
#: u >= 0 whatever sign the circuit's constant symbols might take
beta_root, r_minor_root = sp.symbols("beta_root r_minor_root", real=True)

#: exponent n of the tube law's smooth minimum and maximum of the flows of its three regimes,
#: Q^-n = Q_lam^-n + (Q_trans^n + Q_turb^n)^-1: the one that makes every power of dp in it even
#: (Q_lam / Q_trans)^n = z^14 and (Q_lam / Q_turb)^n = z^8 / beta, with z = dp / dp_t
TUBE_BLEND = sp.Rational(56, 3)


def orifice_flow():
    """Q (SLPM) through a fixed orifice, Delta p = R Q^2 (Eq. 3) signed and regularised."""
    return ph.signed_sqrt(dp, sqeps) / sp.sqrt(r)


def linear_flow():
    """Q (SLPM) through a linear restriction (a tube): Q = Delta p / R."""
    return dp / r


def _tube_regimes():
    """1 + (Q_lam / Q)^n of the tube law (n = ``TUBE_BLEND``), a polynomial ratio in z = dp/dp_t."""
    z = dp * inv_dpt
    return 1 + z**14 / (1 + beta_root**2 * z**6)


def tube_friction_flow():
    """Q (SLPM) through a round tube by wall friction: laminar (Hagen-Poiseuille) up to
    Re 2242, then Churchill's (1977) transition and the Blasius-turbulent law,

        Q = g dp (1 + z^14 / (1 + beta z^6))^(-3/56),   z = dp / dp_t,  beta = beta_root^2,

    g the Hagen-Poiseuille conductance, dp_t the drop where the laminar flow reaches Re 2242
    (``ducts.transition_kpa``) and beta = (Q_Blasius / Q_lam)^(56/3) there
    (``ducts.turbulent_share``).

    Why this form: Churchill's friction factor is f = max(f_lam, min(f_trans, f_turb)), made
    smooth; its branches f_i Re^2 are increasing in Re, and at one pressure drop (one f Re^2)
    the inverse of a max of increasing functions is the min of their inverses, so the flow is
    Q = min(Q_lam, max(Q_trans, Q_turb)), with Q_lam ~ dp, Q_trans ~ dp^(1/4), Q_turb ~ dp^(4/7).
    Made smooth with one exponent n = 56/3 (``TUBE_BLEND``), every power of dp is even: the law
    is odd in dp, analytic (ngspice's pow sees a base >= 1) and increasing. Its flow is within
    0.02 % of Hagen-Poiseuille's up to Re 1500 and 0.9 % at Re 2000, and within 2.4 % of
    Churchill's correlation from Re 1 to 1e5 (Blasius stands for its turbulent term, which has
    no power-law inverse; tests/test_element_meanings.py).
    """
    return g * dp * _tube_regimes() ** (-1 / TUBE_BLEND)


def tube_flow(minor: bool = False):
    """Q (SLPM) through a round tube: ``tube_friction_flow``, and with ``minor`` its entrance and
    exit losses in series, Delta p = dp_f(Q) + r_minor Q^2 (r_minor = r_minor_root^2). With Q_f
    the friction flow at the whole drop and u = r_minor Q_f^2 / |dp|, Q = 2 Q_f / (1 + sqrt(1 + 4 u)): the root of the
    quadratic dp = Q dp / Q_f + r_minor Q^2, exact while the friction is laminar (Q_f ~ dp),
    otherwise low, by at most 18 % (in the transition, Re 2200-2800) and 11 % in Blasius flow,
    where the friction drop equals the minor loss (the friction's conductance is taken at the
    whole drop, not at its share)."""
    q_f = tube_friction_flow()
    if not minor:
        return q_f
    # u = r_minor g^2 F^2 |dp|, F = Q_f / (g dp): written without dividing by dp
    u = (r_minor_root * g) ** 2 * sp.Abs(dp) * _tube_regimes() ** (-2 / TUBE_BLEND)
    return 2 * q_f / (1 + sp.sqrt(1 + 4 * u))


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
    return 2 * vol / (c0 + sp.sqrt(c0**2 + 2 * c1 * vol))


def finger_velocity():
    """Extra dome velocity (mm/s) while a finger pushes the dome towards ``target`` (mm) with
    ``gain`` (1/s; 0 when not pushing). It adds to the dome law of ``physics``; it does not
    change it: with gain g the dome settles within about A_v/(b g) mm per kPa of imbalance."""
    return gain * (target - x)
