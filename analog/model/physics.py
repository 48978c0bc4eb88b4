"""The valve physics, written once, as symbolic expressions.

Everything else is rendered from here: ``numeric.py`` turns these expressions into numpy/math
functions (and their exact derivatives), the valve element (``circuit/elements/valve.py``)
builds its laws on them for the ODE assembler, and ``backends/spice/render.py`` renders the very
same expressions as ngspice behavioural-source text. Nothing else in the package writes the
spring law, the conductance law or the orifice law again.

State symbols: ``x`` (dome position, mm) and ``dp`` (pressure difference over the valve, kPa).
Parameter symbols carry the ngspice subcircuit parameter names of ``SPICE_NAMES``.

Branches: the valve is *closed* for x <= x_open (c_v = 0, stiff spring) and *open* for
x > x_open (Eq. 13/37 conductance; for the modified model the soft spring shifted by x_shift,
Eq. 36). The scipy back end integrates one branch at a time and switches at the x_open event;
ngspice evaluates the piecewise form.
"""

from __future__ import annotations

from dataclasses import fields
from functools import cache
from typing import NamedTuple

import sympy as sp

from analog.model.law_constants import BRANCHES, CLOSED, OPEN  # noqa: F401 -- the branches, by name
from analog.model.params import ValveParams

#: ValveParams field -> ngspice subcircuit parameter name (short, SPICE-safe, unique).
SPICE_NAMES: dict[str, str] = {
    "b0_mm": "b0",
    "h0_mm": "h0",
    "k_s": "ks",
    "k_r": "kr",
    "x_open_mm": "xopen",
    "psi_per_mm": "psi",
    "c_i": "ci",
    "s_inf": "sinf",
    "damping": "bdamp",
    "rho": "rho",
    "k_s_soft": "kssoft",
    "k_r_soft": "krsoft",
    "x_shift_mm": "xshift",
    "sqrt_eps_kpa": "sqeps",
}
assert set(SPICE_NAMES) == {f.name for f in fields(ValveParams)}

x, dp = sp.symbols("x dp", real=True)
P = {field: sp.Symbol(name, real=True) for field, name in SPICE_NAMES.items()}


def spring_force_n(xx, b0, h0, ks, kr):
    """Spring reaction force F_S(x) of Eq. 8, in N (x, b0, h0 in mm; ks N/mm; kr N mm/rad)."""
    length = sp.sqrt(xx**2 + b0**2)
    stretch = -ks * (sp.sqrt(h0**2 + b0**2) - length) / length * xx
    bend = kr * (sp.atan(h0 / b0) + sp.atan(xx / b0)) / (b0 * (xx**2 / b0**2 + 1))
    return stretch + bend


def spring_pressure_kpa(xx, b0, h0, ks, kr):
    """Spring pressure p_S = F_S / A_v (Eq. 10), in kPa.

    With the spring constants as printed in Tables 1 and 2, F_S / A_v comes out numerically in
    Pa (checked against the paper's snap pressures in docs/model.md), hence the 1/1000.
    """
    return spring_force_n(xx, b0, h0, ks, kr) / (sp.pi * b0**2) / 1000


def open_conductance(xx, xopen, psi, ci, sinf, rho):
    """c_v(x) for x > x_open, Eq. 37 (Eq. 13 when rho = 0), in SLPM/sqrt(kPa)."""
    return rho * ci + (1 - rho) * ci * (1 - sp.exp(psi * (xopen - xx))) + sinf * (xx - xopen)


def signed_sqrt(v, eps):
    """Signed, regularised square root v / (v^2 + eps^2)^(1/4), for v and eps in kPa.

    Odd in v, smooth at v = 0 (slope 1/sqrt(eps)) and within a relative eps^2/(4 v^2) of
    sign(v) sqrt(|v|) elsewhere; it lets Delta p = 0 and backflow through the orifice law
    without the sqrt domain error that ngspice aborts on.
    """
    return v * (v**2 + eps**2) ** sp.Rational(-1, 4)


class ValveExpressions(NamedTuple):
    """Symbolic laws of one branch: spring pressure (kPa), conductance (SLPM/sqrt kPa),
    orifice flow Q_out (SLPM) and dome velocity dx/dt (mm/s)."""

    spring_pressure: sp.Expr
    conductance: sp.Expr
    flow: sp.Expr
    dome_velocity: sp.Expr


@cache
def branch_expressions(piecewise: bool, branch: str) -> ValveExpressions:
    """The valve's laws on one side of x_open, for the initial (``piecewise=False``) or the
    modified (``piecewise=True``) mechanics."""
    if branch not in BRANCHES:
        raise ValueError(f"branch must be one of {BRANCHES}, got {branch!r}")
    b0, h0 = P["b0_mm"], P["h0_mm"]
    if branch == CLOSED or not piecewise:
        p_s = spring_pressure_kpa(x, b0, h0, P["k_s"], P["k_r"])
    else:
        p_s = spring_pressure_kpa(x - P["x_shift_mm"], b0, h0, P["k_s_soft"], P["k_r_soft"])
    if branch == CLOSED:
        c_v = sp.Integer(0)
    else:
        c_v = open_conductance(x, P["x_open_mm"], P["psi_per_mm"], P["c_i"], P["s_inf"], P["rho"])
    flow = c_v * signed_sqrt(dp, P["sqrt_eps_kpa"])
    velocity = sp.pi * b0**2 / P["damping"] * (dp - p_s)
    return ValveExpressions(p_s, c_v, flow, velocity)


@cache  # called on every ValveFunctions.args; the sympy walk is slow
def parameter_fields(piecewise: bool) -> tuple[tuple[str, sp.Symbol], ...]:
    """(ValveParams field, its symbol) of each parameter a model uses, in field order (cached:
    every circuit with a valve asks for them)."""
    used = set()
    for branch in BRANCHES:
        for expr in branch_expressions(piecewise, branch):
            used |= expr.free_symbols
    return tuple((f.name, P[f.name]) for f in fields(ValveParams) if P[f.name] in used)


def parameter_symbols(piecewise: bool) -> tuple[sp.Symbol, ...]:
    """The parameter symbols a model uses, in ValveParams field order."""
    return tuple(sym for _, sym in parameter_fields(piecewise))


def parameter_values(valve: ValveParams) -> tuple[float, ...]:
    """Numeric values matching ``parameter_symbols(valve.piecewise)``."""
    # the fields by name, in the symbols' order: a dict of every field per call was most of a
    # map's equilibrium start (each point asks for them a few times)
    return tuple(float(getattr(valve, name)) for name, _ in parameter_fields(valve.piecewise))
