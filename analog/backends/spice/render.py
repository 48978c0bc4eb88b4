"""Render the symbolic physics as ngspice behavioural-source expressions.

A deliberately small printer over sympy's expression tree: it knows the handful of operations
the valve laws use (``+``, ``*``, integer and rational powers, atan, exp, pi), and the few more a
user's law may hold (``model/law_text``: abs, sign, tanh, log, min, max, powers above 1 of a
base >= 0) and the Piecewise of a measured curve (``elements/actuator``: nested ternaries on
comparisons), and refuses anything else, so a change in ``physics`` that ngspice could not
evaluate fails here, loudly.

Two ngspice facts shape it (docs/model.md): ``pow(a, b)`` is only safe for a > 0, so integer powers
are written as products and the only rational powers (of x^2 + b0^2 and dp^2 + eps^2) use
``sqrt``; and ``sqrt`` of a negative argument aborts the run, which the signed square root of
``physics.signed_sqrt`` avoids by construction.

Constant subexpressions: ngspice evaluates a behavioural source's expression tree, and one
derivative tree per controlling voltage, at every Newton iteration, and it does not fold
``kr/b0`` or ``atan(h0/b0)`` into numbers. Half of its analysis time on the valve is spent there
(docs/benchmarks/spice_speed.md). With a ``Constants`` table the printer writes each maximal
subexpression free of states (the constant factors of a product, the constant terms of a sum,
a constant argument) as one name, ``k1``, ``k2``, ...; the table's ``.param`` lines define the
names from the parameters, so ngspice computes them once per instance at expansion and the
subcircuit stays readable. The expression itself, and so the model, is unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import sympy as sp

from analog.model import physics as ph
from analog.model.checks import number_text


class UnsupportedExpression(TypeError):
    """The expression holds an operation this printer does not render."""


def _number(value: sp.Expr) -> str:
    return repr(float(value))


class Constants:
    """Names for the constant subexpressions of rendered laws, shared by the laws of one subcircuit.

    ``text(e)`` of an expression free of states: a number for a number, the parameter's name for
    a parameter, else a name ``k<n>`` (the same name for the same expression).
    """

    def __init__(self) -> None:
        self._names: dict[sp.Expr, str] = {}

    def text(self, e: sp.Expr) -> str:
        if e.is_Number or e is sp.pi or e is sp.E:
            return _number(e)
        if e.is_Symbol:
            return e.name
        if e not in self._names:
            self._names[e] = f"k{len(self._names) + 1}"
        return self._names[e]

    def definitions(self) -> list[tuple[str, str]]:
        """(name, ngspice text of its expression in the parameters), in order of first use."""
        return [(name, render(e, {})) for e, name in self._names.items()]

    def param_lines(self) -> list[str]:
        """``.param`` lines defining the names, for the body of a subcircuit."""
        return [f".param {name}={{{text}}}" for name, text in self.definitions()]


def render(expr: sp.Expr, states: Mapping[sp.Symbol, str], constants: Constants | None = None) -> str:
    """ngspice text of ``expr``; ``states`` maps state symbols to SPICE probes (``V(dome)``).

    Parameter symbols render as their names (subcircuit parameters); numbers as floats. With
    ``constants``, every maximal subexpression free of ``states`` is written as its name there.
    """
    return _render(sp.sympify(expr), states, constants)


def _constant(e: sp.Expr, states: Mapping[sp.Symbol, str]) -> bool:
    return not any(s in states for s in e.free_symbols)


def _fixed(e: sp.Expr, states: Mapping[sp.Symbol, str]) -> bool:
    """True when ``e`` holds no probe: only parameters and symbols that ``states`` writes as
    numbers (the netlist writer's generic form writes a circuit's constants so)."""
    def number(text: str) -> bool:
        try:
            float(text)
        except ValueError:
            return False
        return True
    return all(s not in states or number(states[s]) for s in e.free_symbols)


def _render(e: sp.Expr, states: Mapping[sp.Symbol, str], consts: Constants | None = None) -> str:
    if e in states:
        return states[e]
    if consts is not None and _constant(e, states):
        return consts.text(e)
    if e.is_Symbol:
        return e.name
    if e is sp.pi or e is sp.E:
        return _number(e)
    if e.is_Number:
        return _number(e)
    args, lead = e.args, []
    if consts is not None and (e.is_Add or e.is_Mul):
        # the constant terms of a sum, or factors of a product, as one name, written first
        fixed = [a for a in args if _constant(a, states)]
        args = tuple(a for a in args if not _constant(a, states))
        if fixed and not (e.is_Mul and e.func(*fixed) == 1):
            lead = [consts.text(e.func(*fixed))]
    if e.is_Add:
        return "(" + " + ".join(lead + [_render(a, states, consts) for a in args]) + ")"
    if e.is_Mul:
        num, den = list(lead), []
        for factor in args:
            if factor.is_Pow and factor.exp.is_Number and factor.exp < 0:
                den.append(_render(sp.Pow(factor.base, -factor.exp), states, consts))
            else:
                num.append(_render(factor, states, consts))
        text = "*".join(num) if num else "1.0"
        return f"({text}/({'*'.join(den)}))" if den else f"({text})"
    if e.is_Pow:
        return _render_pow(e.base, e.exp, states, consts)
    if isinstance(e, sp.atan):
        return f"atan({_render(e.args[0], states, consts)})"
    if isinstance(e, sp.exp):
        return f"exp({_render(e.args[0], states, consts)})"
    if type(e) in _FUNCTIONS:
        return f"{_FUNCTIONS[type(e)]}({_render(e.args[0], states, consts)})"
    if isinstance(e, (sp.Max, sp.Min)):
        # ngspice's min and max take two arguments: nest them
        name, (first, *rest) = ("max" if isinstance(e, sp.Max) else "min"), e.args
        text = _render(first, states, consts)
        for a in rest:
            text = f"{name}({text}, {_render(a, states, consts)})"
        return text
    if isinstance(e, sp.Piecewise):
        return _render_piecewise(e, states, consts)
    raise UnsupportedExpression(f"cannot render {type(e).__name__}: {e}")


#: the comparisons a Piecewise's conditions may hold, and their ngspice operators
_RELATIONS = {sp.StrictLessThan: "<", sp.LessThan: "<=", sp.StrictGreaterThan: ">", sp.GreaterThan: ">="}


def _render_piecewise(e: sp.Piecewise, states: Mapping[sp.Symbol, str], consts: Constants | None) -> str:
    """A Piecewise as nested ternaries ``(c1) ? e1 : ((c2) ? e2 : e3)``, the first true
    condition winning as in sympy; the last pair's condition must be True (an expression that
    is defined everywhere). Conditions: one comparison each (``_RELATIONS``)."""
    *pairs, (last, otherwise) = e.args
    if otherwise is not sp.true:
        raise UnsupportedExpression(f"cannot render a Piecewise without an otherwise-branch: {e}")
    text = _render(last, states, consts)
    for expr, cond in reversed(pairs):
        if type(cond) not in _RELATIONS:
            raise UnsupportedExpression(f"cannot render the condition {cond} of a Piecewise")
        lhs, rhs = (_render(a, states, consts) for a in cond.args)
        text = f"(({lhs} {_RELATIONS[type(cond)]} {rhs}) ? {_render(expr, states, consts)} : {text})"
    return text


#: one-argument functions of a user's law and their ngspice names (ngspice's log is ln)
_FUNCTIONS = {sp.Abs: "abs", sp.sign: "sgn", sp.tanh: "tanh", sp.log: "ln"}


def _render_pow(base: sp.Expr, exponent: sp.Expr, states: Mapping[sp.Symbol, str],
                consts: Constants | None = None) -> str:
    b = _render(base, states, consts)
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
        if base.is_positive:
            # a base sympy proves > 0 (as 1 + x^2 in the tube law): pow and its derivative are
            # finite for any exponent
            power = f"pow({b}, {_number(abs(exponent))})"
            return power if exponent > 0 else f"(1.0/{power})"
        if _fixed(base, states):
            # a power of a constant (a user's k**(1/3), k > 0 by ``law_text``'s domain rule):
            # ngspice evaluates it without a derivative in the node voltages, so pow's trouble
            # at 0 never arises, and pow(x, y) = |x|^y is x^y for the positive base
            power = f"pow({b}, {_number(abs(exponent))})"
            return power if exponent > 0 else f"(1.0/{power})"
        if base.is_nonnegative and abs(exponent) > 1:
            # ngspice's pow(x, y) is |x|^y: right for a base >= 0; an exponent above 1 keeps its
            # derivative, which ngspice forms itself, finite at x = 0
            power = f"pow({b}, {_number(abs(exponent))})"
            return power if exponent > 0 else f"(1.0/{power})"
    raise UnsupportedExpression(f"cannot render power {base}**{exponent}")


def fmt(value: float) -> str:
    """A number as ngspice text (shortest round-trip float; ``checks.number_text``)."""
    return number_text(value)


class ValveSources(NamedTuple):
    """ngspice text of the valve's two behavioural currents and the constants they name.

    ``flow``: orifice flow Q_out, SLPM (A), from inlet to outlet.
    ``dome_velocity``: dx/dt, mm/s, charging the 1 F dome capacitor (1 V = 1 mm).
    ``constants``: the ``.param`` lines defining the names ``k<n>`` the two use.
    """

    flow: str
    dome_velocity: str
    constants: tuple[str, ...]


def valve_sources(piecewise: bool, dome: str = "V(dome)", dp: str = "V(inlet,outlet)",
                  damping: str | None = None) -> ValveSources:
    """ngspice expressions of the valve's two behavioural currents, their constant
    subexpressions named (``Constants``).

    ``dp``: text of Delta p; ``V(inlet)`` for a valve whose outlet is the atmosphere, which
    spares ngspice the derivative trees with respect to ground that ``V(inlet,outlet)`` costs.
    ``damping``: text that stands for the damping b instead of the parameter ``bdamp`` (a
    control port ``V(bctl)`` for a damping schedule): the symbol is rendered as that text.
    b is never folded into a constant, so the variant with the port is the same text with the
    port in the place of ``bdamp``.

    The branch is chosen by the ternary ``V(dome) <= xopen``, matching the scipy events.
    """
    damping_symbol = ph.P["damping"]
    states = {ph.x: dome, ph.dp: dp, damping_symbol: damping if damping is not None else damping_symbol.name}
    consts = Constants()
    out = {}
    for quantity in ("flow", "dome_velocity"):
        closed = getattr(ph.branch_expressions(piecewise, ph.CLOSED), quantity)
        opened = getattr(ph.branch_expressions(piecewise, ph.OPEN), quantity)
        if closed == opened:
            out[quantity] = render(opened, states, consts)   # no jump at x_open: one expression
        else:
            cond = f"{dome} <= {ph.P['x_open_mm'].name}"
            out[quantity] = f"({cond}) ? {render(closed, states, consts)} : {render(opened, states, consts)}"
    return ValveSources(out["flow"], out["dome_velocity"], tuple(consts.param_lines()))
