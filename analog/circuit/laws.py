"""The laws of the passive elements, written once as sympy expressions (like ``physics``).

Rendered to ngspice text with ``spice_expr.render`` (in ``library.py``) and to numeric
functions with ``lambdify`` (here), so the orifice and the restrictions, too, exist once.
The orifice reuses the valve's signed, regularised square root (``physics.signed_sqrt``):
Delta p = R Q^2 becomes Q = ssqrt(Delta p) / sqrt(R), odd in Delta p and smooth at 0.

Symbols: ``dp`` (pressure difference a -> b, kPa), ``p`` (node pressure, kPa),
``r`` (restriction: kPa/SLPM^2 for the orifice, kPa/SLPM for linear), ``sqeps`` (kPa),
``c0`` (SLPM s/kPa) and ``c1`` (SLPM s/kPa^2) of the bellows capacitance; ``x`` (dome
position, mm), ``gain`` (1/s) and ``target`` (mm) of a push on the dome.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Callable

import sympy as sp

from .. import physics as ph

dp, p, r, sqeps, c0, c1 = sp.symbols("dp p r sqeps c0 c1", real=True)
x, gain, target = sp.symbols("x gain target", real=True)


def orifice_flow():
    """Q (SLPM) through a fixed orifice, Delta p = R Q^2 (Eq. 3) signed and regularised."""
    return ph.signed_sqrt(dp, sqeps) / sp.sqrt(r)


def linear_flow():
    """Q (SLPM) through a linear restriction (a tube): Q = Delta p / R."""
    return dp / r


def bellows_capacitance():
    """Capacitance of a bellows actuator, C(p) = c0 + c1 p (SLPM s/kPa): the volume grows
    with pressure, so the capacitance may rise with it (c1 = 0: a rigid-like chamber)."""
    return c0 + c1 * p


def bellows_excess_charge():
    """The part of the bellows' stored volume beyond a linear capacitor c0 (SLPM s):
    the integral of C(p) from 0 to p, minus c0 p. ngspice gets it as ``ddt(...)`` beside a
    plain capacitor c0, which keeps the capacitor's truncation-error control (its nonlinear
    ``C='expr'`` capacitor failed with "timestep too small" on the example netlist)."""
    s = sp.Dummy("s", real=True)
    charge = sp.integrate(bellows_capacitance().subs(p, s), (s, 0, p))
    return sp.expand(charge - c0 * p)


def finger_velocity():
    """Extra dome velocity (mm/s) while a finger pushes the dome towards ``target`` (mm) with
    ``gain`` (1/s; 0 when not pushing). It adds to the dome law of ``physics``; it does not
    change it: with gain g the dome settles within about A_v/(b g) mm per kPa of imbalance."""
    return gain * (target - x)


LAWS = {"orifice": orifice_flow, "linear": linear_flow, "bellows": bellows_capacitance,
        "finger": finger_velocity}


@lru_cache(maxsize=None)
def compiled(name: str, flavour: str = "math") -> Callable:
    """A function of the law ``name`` (``math`` for scalars, ``numpy`` for arrays); arguments
    in the order of ``law_arguments(name)``."""
    expr = LAWS[name]()
    return sp.lambdify(law_arguments(name), expr, flavour)


def law_arguments(name: str) -> tuple[sp.Symbol, ...]:
    """Argument symbols of a law, in call order."""
    return {"orifice": (dp, r, sqeps), "linear": (dp, r), "bellows": (p, c0, c1),
            "finger": (x, gain, target)}[name]
