"""Render the symbolic physics as ngspice behavioural-source expressions.

A deliberately small printer over sympy's expression tree: it knows the handful of operations
the valve laws use (+, *, integer and rational powers, atan, exp, pi) and refuses anything
else, so a change in ``physics`` that ngspice could not evaluate fails here, loudly.

Two ngspice facts shape it (docs/model.md): ``pow(a, b)`` is only safe for a > 0, so integer powers
are written as products and the only rational powers (of x^2 + b0^2 and dp^2 + eps^2) use
``sqrt``; and ``sqrt`` of a negative argument aborts the run, which the signed square root of
``physics.signed_sqrt`` avoids by construction.
"""

from __future__ import annotations

from typing import Mapping

import sympy as sp

from analog.model import physics as ph
from analog.model.checks import number_text


class UnsupportedExpression(TypeError):
    """The expression holds an operation this printer does not render."""


def _number(value: sp.Expr) -> str:
    return repr(float(value))


def render(expr: sp.Expr, states: Mapping[sp.Symbol, str]) -> str:
    """ngspice text of ``expr``; ``states`` maps state symbols to SPICE probes (``V(dome)``).

    Parameter symbols render as their names (subcircuit parameters); numbers as floats.
    """
    return _render(sp.sympify(expr), states)


def _render(e: sp.Expr, states: Mapping[sp.Symbol, str]) -> str:
    if e in states:
        return states[e]
    if e.is_Symbol:
        return e.name
    if e is sp.pi:
        return _number(sp.pi)
    if e.is_Number:
        return _number(e)
    if e.is_Add:
        return "(" + " + ".join(_render(a, states) for a in e.args) + ")"
    if e.is_Mul:
        num, den = [], []
        for factor in e.args:
            if factor.is_Pow and factor.exp.is_Number and factor.exp < 0:
                den.append(_render(sp.Pow(factor.base, -factor.exp), states))
            else:
                num.append(_render(factor, states))
        text = "*".join(num) if num else "1.0"
        return f"({text}/({'*'.join(den)}))" if den else f"({text})"
    if e.is_Pow:
        return _render_pow(e.base, e.exp, states)
    if isinstance(e, sp.atan):
        return f"atan({_render(e.args[0], states)})"
    if isinstance(e, sp.exp):
        return f"exp({_render(e.args[0], states)})"
    raise UnsupportedExpression(f"cannot render {type(e).__name__}: {e}")


def _render_pow(base: sp.Expr, exponent: sp.Expr, states: Mapping[sp.Symbol, str]) -> str:
    b = _render(base, states)
    if exponent.is_Integer:
        n = int(exponent)
        if n == 0:
            return "1.0"
        product = "*".join([b] * abs(n))
        return f"({product})" if n > 0 else f"(1.0/({product}))"
    if exponent.is_Rational:
        # Only roots of a positive base appear in the physics; keep them as sqrt chains.
        roots = {sp.Rational(1, 2): f"sqrt({b})",
                 sp.Rational(-1, 2): f"(1.0/sqrt({b}))",
                 sp.Rational(3, 2): f"({b}*sqrt({b}))",
                 sp.Rational(-3, 2): f"(1.0/({b}*sqrt({b})))",
                 sp.Rational(1, 4): f"sqrt(sqrt({b}))",
                 sp.Rational(-1, 4): f"(1.0/sqrt(sqrt({b})))"}
        if exponent in roots:
            return roots[exponent]
    raise UnsupportedExpression(f"cannot render power {base}**{exponent}")


def fmt(value: float) -> str:
    """A number as ngspice text (shortest round-trip float; ``checks.number_text``)."""
    return number_text(value)


def valve_sources(piecewise: bool, dome: str = "V(dome)", dp: str = "V(inlet,outlet)",
                  damping: str | None = None) -> dict[str, str]:
    """ngspice expressions of the valve's two behavioural currents.

    ``damping``: text that stands for the damping b instead of the parameter ``bdamp`` (a
    control port ``V(bctl)`` for a damping schedule): the symbol is rendered as that text.

    ``flow``: orifice flow Q_out, SLPM (A), from inlet to outlet.
    ``dome_velocity``: dx/dt, mm/s, charging the 1 F dome capacitor (1 V = 1 mm).
    The branch is chosen by the ternary ``V(dome) <= xopen``, matching the scipy events.
    """
    states = {ph.x: dome, ph.dp: dp}
    if damping is not None:
        states[ph.P["damping"]] = damping
    out = {}
    for quantity in ("flow", "dome_velocity"):
        closed = getattr(ph.branch_expressions(piecewise, ph.CLOSED), quantity)
        opened = getattr(ph.branch_expressions(piecewise, ph.OPEN), quantity)
        if closed == opened:
            out[quantity] = render(opened, states)   # no jump at x_open: one expression
        else:
            cond = f"{dome} <= {ph.P['x_open_mm'].name}"
            out[quantity] = f"({cond}) ? {render(closed, states)} : {render(opened, states)}"
    return out
