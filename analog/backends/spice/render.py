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

The simplest text, for the same reason (every node of the text is evaluated, with its
derivative, at every iteration): a negative term subtracted and a negative coefficient a sign,
never ``-1.0*x``; the factors with negative exponents under one division; parentheses only where
ngspice's precedence needs them; rearrangements exact in real arithmetic, done on the sympy tree
before or while printing, never on the text: ``share_roots`` (the spring law's root computed
once), ``_gathered`` (the constant parts of a sum's terms in its one constant) and
``_monic_divisors`` (a divisor's common constant coefficient moved to the product's constant).
The fourth root stays ``sqrt(sqrt(u))``, measured cheaper than ``pow(u, 0.25)``, ``u^0.25`` and
``u**0.25``; a ``.func`` shares nothing (ngspice expands it in place: the same run, step for
step). docs/benchmarks/spice_expressions.md has the numbers.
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
    return number_text(float(value))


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

    Parameter symbols render as their names (subcircuit parameters); numbers as numbers
    (``checks.number_text``). With ``constants``, every maximal subexpression free of ``states``
    is written as its name there. The text is a whole expression: parenthesised only where
    ngspice's precedence needs it, so an operand of a larger text needs ``render_operand``.
    """
    return _print(share_roots(sp.sympify(expr)), states, constants).text


def render_operand(expr: sp.Expr, states: Mapping[sp.Symbol, str], constants: Constants | None = None) -> str:
    """``render``'s text fit as an operand of ``*`` in a larger text (``i(E1) * <text>``):
    parenthesised unless it is one factor or a product of factors."""
    return _paren(_print(share_roots(sp.sympify(expr)), states, constants), _FACTORS)


def share_roots(e: sp.Expr) -> sp.Expr:
    """``e`` with each root shared by rearrangement where a product divides a sum by a root
    that is one of the sum's terms: ``c x (a - r)/r`` becomes ``c x (a/r - 1)``, the
    coefficient ``c`` distributed too (``-x (a - r)/r`` is ``x (1 - a/r)``).

    Why: ngspice evaluates every occurrence of a subexpression, and the derivative tree of each,
    at every Newton iteration; the spring law's sqrt(b0^2 + x^2) appears twice so. The same
    value in exact arithmetic (r > 0: it divides), one root and one division fewer.
    """
    if e.is_Atom or not e.args:
        return e
    e = e.func(*[share_roots(a) for a in e.args])
    if not e.is_Mul:
        return e
    coeff, factors = e.as_coeff_mul()
    for root in (f for f in factors if f.is_Pow and f.exp.is_Rational and not f.exp.is_Integer and f.exp < 0):
        shared = 1 / root
        for total in (f for f in factors if f.is_Add):
            if any(t == shared or (t.is_Mul and shared in t.args) for t in total.args):
                rest = [f for f in factors if f is not root and f is not total]
                return sp.Mul(*rest, sp.Add(*[coeff * t * root for t in total.args]), evaluate=True)
    return e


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


#: ngspice's operator precedence, loosest first (its expression grammar, inpptree-parser.y):
#: the ternary ``c ? a : b`` (nesting to the right), comparisons, ``+ -``, ``* /``; a product
#: of factors without a division or a sign is tighter than a product with one (it may be a
#: factor or a divisor's factor unparenthesised); functions, names and numbers bind tightest.
#: Measured on ngspice 39: ``-V(x)^2`` is -(x^2) and ``2^3^2`` is 64, so the printer writes no
#: ``^`` (integer powers are products) and never puts a sign or a division under a power.
_TERNARY, _COMPARISON, _SUM, _PRODUCT, _FACTORS, _ATOM = range(6)


class _Text(NamedTuple):
    text: str
    precedence: int


def _paren(t: _Text, least: int) -> str:
    """``t``'s text as an operand that needs at least precedence ``least``."""
    return t.text if t.precedence >= least else f"({t.text})"


def _leaf(text: str) -> _Text:
    # a negative number (a constant the netlist writer writes as its value) carries a sign
    return _Text(text, _PRODUCT if text.startswith("-") else _ATOM)


def _unsigned(t: _Text) -> tuple[bool, _Text]:
    """(negative, magnitude) of a printed term: a negative number (a constant that ``states``
    writes as its value) is its magnitude subtracted, as a negative coefficient is."""
    value = _value(t)
    if value is not None and value < 0:
        return True, _Text(number_text(-value), _ATOM)
    return False, t


def _value(t: _Text) -> float | None:
    """The number a printed leaf is, else None."""
    try:
        return float(t.text)
    except ValueError:
        return None


def _negated(t: _Text) -> _Text:
    return _Text("-" + _paren(t, _FACTORS if t.text.startswith("-") else _PRODUCT), _PRODUCT)


def _sign(e: sp.Expr) -> tuple[bool, sp.Expr]:
    """(negative, magnitude): a number or a product with a negative numeric coefficient is
    ``-magnitude``, printed as a subtraction or a leading ``-``."""
    if e.is_Number and e.is_negative:
        return True, -e
    if e.is_Mul and e.as_coeff_Mul()[0].is_negative:
        return True, -e
    return False, e


def _print(e: sp.Expr, states: Mapping[sp.Symbol, str], consts: Constants | None = None) -> _Text:
    if e in states:
        return _leaf(states[e])
    if consts is not None and _constant(e, states):
        negative, magnitude = _sign(e)
        if negative:
            return _negated(_leaf(consts.text(magnitude)))
        return _leaf(consts.text(e))
    if e.is_Symbol:
        return _Text(e.name, _ATOM)
    if e is sp.pi or e is sp.E or e.is_Number:
        return _leaf(_number(e))
    if e.is_Add:
        return _print_sum(e, states, consts)
    if e.is_Mul:
        negative, t = _signed(e, states, consts)
        return _negated(t) if negative else t
    if e.is_Pow:
        return _print_pow(e.base, e.exp, states, consts)
    if isinstance(e, sp.atan):
        return _Text(f"atan({_print(e.args[0], states, consts).text})", _ATOM)
    if isinstance(e, sp.exp):
        return _Text(f"exp({_print(e.args[0], states, consts).text})", _ATOM)
    if type(e) in _FUNCTIONS:
        return _Text(f"{_FUNCTIONS[type(e)]}({_print(e.args[0], states, consts).text})", _ATOM)
    if isinstance(e, (sp.Max, sp.Min)):
        # ngspice's min and max take two arguments: nest them
        name, (first, *rest) = ("max" if isinstance(e, sp.Max) else "min"), e.args
        text = _print(first, states, consts).text
        for a in rest:
            text = f"{name}({text}, {_print(a, states, consts).text})"
        return _Text(text, _ATOM)
    if isinstance(e, sp.Piecewise):
        return _print_piecewise(e, states, consts)
    raise UnsupportedExpression(f"cannot render {type(e).__name__}: {e}")


def _print_sum(e: sp.Add, states: Mapping[sp.Symbol, str], consts: Constants | None) -> _Text:
    """Terms added, the negative ones subtracted: ``a + b - c``; the constant terms as one name
    (first when positive, last when subtracted)."""
    terms, lead = list(e.args), []
    if consts is not None:
        terms = _gathered(terms, states)
        fixed = [a for a in terms if _constant(a, states)]
        terms = [a for a in terms if not _constant(a, states)]
        lead = [sp.Add(*fixed)] if fixed else []
    added: list[_Text] = []
    subtracted: list[_Text] = []
    for term in lead + terms:
        negative, t = _signed(term, states, consts)
        if _value(t) != 0.0:  # a constant that ``states`` writes as 0 adds nothing
            (subtracted if negative else added).append(t)
    if not added and not subtracted:
        return _Text("0", _ATOM)
    if len(added) == 1 and not subtracted:
        return added[0]
    if lead and subtracted and _sign(lead[0])[0]:
        subtracted.append(subtracted.pop(0))  # a subtracted constant last: x - xopen
    text = " + ".join(_paren(t, _SUM) for t in added) if added else _negated(subtracted.pop(0)).text
    for t in subtracted:
        text += " - " + _paren(t, _PRODUCT)
    return _Text(text, _SUM)


def _spread(term: sp.Expr, states: Mapping[sp.Symbol, str]) -> tuple[sp.Expr, sp.Expr] | None:
    """(c*a, c*n) for a term c*(a + n) of a constant c and a sum whose part a is constant and
    part n is not; None for any other term."""
    if not term.is_Mul or _constant(term, states):
        return None
    sums = [f for f in term.args if not _constant(f, states)]
    if len(sums) != 1 or not sums[0].is_Add:
        return None
    (total,) = sums
    fixed = [a for a in total.args if _constant(a, states)]
    if not fixed:
        return None
    c = sp.Mul(*[f for f in term.args if f is not total])
    return c * sp.Add(*fixed), c * sp.Add(*[a for a in total.args if not _constant(a, states)])


def _gathered(terms: list[sp.Expr], states: Mapping[sp.Symbol, str]) -> list[sp.Expr]:
    """The terms of a sum with the constant parts of its terms c*(a + n) gathered into the sum's
    own constant: ``k2 + sinf*(x - xopen) + k3*(1 - e)`` is ``k - k3*e + sinf*x``, one constant
    name for the three. Done where it saves operations (ngspice evaluates each at every Newton
    iteration, with its derivative): two such terms, or one and a constant term already there;
    the same sum in exact arithmetic."""
    spread = {i: parts for i, t in enumerate(terms) if (parts := _spread(t, states)) is not None}
    if not spread or len(spread) == 1 and not any(_constant(t, states) for t in terms):
        return terms
    out: list[sp.Expr] = []
    for i, t in enumerate(terms):
        out += list(spread[i]) if i in spread else [t]
    return out


def _monic_divisors(factors: list[sp.Expr], states: Mapping[sp.Symbol, str]) -> list[sp.Expr]:
    """The factors of a product with each divisor (a + c*n)^k, c constant and the same in every
    term n that holds a state, written (a/c + n)^k with c^-k a factor beside it, which joins
    the product's constant: ``kr/b0/(1 + x^2/b0^2)`` is ``kr*b0/(b0^2 + x^2)``, one
    multiplication fewer at every evaluation. The same product in exact arithmetic (c != 0)."""
    out: list[sp.Expr] = []
    for f in factors:
        if f.is_Pow and f.base.is_Add and f.exp.is_Integer and f.exp < 0:
            varying = [a for a in f.base.args if not _constant(a, states)]
            scales = {a.as_independent(*states, as_Add=False)[0] for a in varying}
            # a negative c would only move a sign: no operation saved
            if len(scales) == 1 and (c := scales.pop()) != 1 and not c.could_extract_minus_sign():
                out += [sp.Pow(sp.Add(*[a / c for a in f.base.args]), f.exp), c**f.exp]
                continue
        out.append(f)
    return out


def _signed(e: sp.Expr, states: Mapping[sp.Symbol, str], consts: Constants | None) -> tuple[bool, _Text]:
    """(negative, text of the magnitude) of ``e``: what a sum subtracts, or a product negates."""
    negative, magnitude = _sign(e)
    if magnitude.is_Mul and not (consts is not None and _constant(magnitude, states)):
        flipped, t = _print_product(magnitude, states, consts)
    else:
        flipped, t = _unsigned(_print(magnitude, states, consts))
    return negative != flipped, t


def _print_product(e: sp.Mul, states: Mapping[sp.Symbol, str], consts: Constants | None) -> tuple[bool, _Text]:
    """(negative, text of the magnitude) of a product whose numeric coefficient is positive:
    factors multiplied, those with a negative exponent gathered under one division,
    ``a*b/(c*d)``; the constant factors as one name; negative if an odd number of factors is a
    negative number (a constant that ``states`` writes as its value)."""
    negative, factors, lead = False, list(e.args), []
    if consts is not None:
        factors = _monic_divisors(factors, states)
        fixed = [a for a in factors if _constant(a, states)]
        factors = [a for a in factors if not _constant(a, states)]
        if fixed and sp.Mul(*fixed) != 1:
            lead = [sp.Mul(*fixed)]
    num: list[_Text] = []
    den: list[_Text] = []
    for factor in lead + factors:
        below = factor.is_Pow and factor.exp.is_Number and factor.exp < 0 and factor not in lead
        flipped, t = _unsigned(_print(sp.Pow(factor.base, -factor.exp) if below else factor, states, consts))
        negative = negative != flipped
        if _value(t) != 1.0:  # a constant that ``states`` writes as 1 multiplies by nothing
            (den if below else num).append(t)
    if not num and not den:
        return negative, _Text("1", _ATOM)
    if not den:
        text = num[0] if len(num) == 1 else _Text("*".join(_paren(t, _FACTORS) for t in num), _FACTORS)
    else:
        top = "*".join(_paren(t, _FACTORS) for t in num) if num else "1"
        bottom = _paren(den[0], _ATOM) if len(den) == 1 else "(" + "*".join(_paren(t, _FACTORS) for t in den) + ")"
        text = _Text(f"{top}/{bottom}", _PRODUCT)
    return negative, text


#: the comparisons a Piecewise's conditions may hold, and their ngspice operators
_RELATIONS = {sp.StrictLessThan: "<", sp.LessThan: "<=", sp.StrictGreaterThan: ">", sp.GreaterThan: ">="}


def _print_piecewise(e: sp.Piecewise, states: Mapping[sp.Symbol, str], consts: Constants | None) -> _Text:
    """A Piecewise as nested ternaries ``c1 ? e1 : c2 ? e2 : e3`` (ngspice's ternary nests to
    the right), the first true condition winning as in sympy; the last pair's condition must be
    True (an expression that is defined everywhere). Conditions: one comparison each
    (``_RELATIONS``)."""
    *pairs, (last, otherwise) = e.args
    if otherwise is not sp.true:
        raise UnsupportedExpression(f"cannot render a Piecewise without an otherwise-branch: {e}")
    parts = []  # in reading order, so that the constants are named in that order too
    for expr, cond in pairs:
        if type(cond) not in _RELATIONS:
            raise UnsupportedExpression(f"cannot render the condition {cond} of a Piecewise")
        lhs, rhs = (_paren(_print(a, states, consts), _SUM) for a in cond.args)
        branch = _paren(_print(expr, states, consts), _COMPARISON)
        parts.append(f"{lhs} {_RELATIONS[type(cond)]} {rhs} ? {branch} : ")
    return _Text("".join(parts) + _print(last, states, consts).text, _TERNARY)


#: one-argument functions of a user's law and their ngspice names (ngspice's log is ln)
_FUNCTIONS = {sp.Abs: "abs", sp.sign: "sgn", sp.tanh: "tanh", sp.log: "ln"}


def _print_pow(
    base: sp.Expr, exponent: sp.Expr, states: Mapping[sp.Symbol, str], consts: Constants | None = None
) -> _Text:
    printed = _print(base, states, consts)
    arg, b = printed.text, _paren(printed, _ATOM)  # as a function's argument, as a factor
    if exponent.is_Integer:
        n = int(exponent)
        if n == 0:
            return _Text("1", _ATOM)
        product = _Text("*".join([b] * abs(n)), _FACTORS if abs(n) > 1 else _ATOM)
        return product if n > 0 else _Text(f"1/{_paren(product, _ATOM)}", _PRODUCT)
    if exponent.is_Rational:
        # Only roots of a positive base appear in the physics; keep them as sqrt chains.
        roots = {
            sp.Rational(1, 2): _Text(f"sqrt({arg})", _ATOM),
            sp.Rational(3, 2): _Text(f"{b}*sqrt({arg})", _FACTORS),
            sp.Rational(1, 4): _Text(QUARTER_ROOT.format(arg), _ATOM),
        }
        if abs(exponent) in roots:
            root = roots[abs(exponent)]
            return root if exponent > 0 else _Text(f"1/{_paren(root, _ATOM)}", _PRODUCT)
        if base.is_positive or _fixed(base, states) or base.is_nonnegative and abs(exponent) > 1:
            # a base sympy proves > 0 (as 1 + x^2 in the tube law): pow and its derivative are
            # finite for any exponent; a power of a constant (a user's k**(1/3), k > 0 by
            # ``law_text``'s domain rule): ngspice evaluates it without a derivative in the node
            # voltages, so pow's trouble at 0 never arises, and pow(x, y) = |x|^y is x^y for the
            # positive base; a base >= 0 with an exponent above 1: pow is right, and its
            # derivative, which ngspice forms itself, finite at x = 0
            power = _Text(f"pow({arg}, {_number(abs(exponent))})", _ATOM)
            return power if exponent > 0 else _Text(f"1/{power.text}", _PRODUCT)
    raise UnsupportedExpression(f"cannot render power {base}**{exponent}")


#: the fourth root's text, ``{}`` its argument: the cheapest of the equivalent forms measured
#: in ngspice (docs/benchmarks/spice_expressions.md)
QUARTER_ROOT = "sqrt(sqrt({}))"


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


def valve_sources(
    piecewise: bool, dome: str = "V(dome)", dp: str = "V(inlet,outlet)", damping: str | None = None
) -> ValveSources:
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
        # no jump at x_open: one expression (sympy's Piecewise of equal branches is that one)
        law = sp.Piecewise((closed, ph.x <= ph.P["x_open_mm"]), (opened, True))
        out[quantity] = render(law, states, consts)
    return ValveSources(out["flow"], out["dome_velocity"], tuple(consts.param_lines()))
