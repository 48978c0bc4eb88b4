"""User-written laws: a whitelist parser from text to a sympy expression.

A scene (or a Python user) writes a law as text, e.g. ``k * sign(dp) * abs(dp)**1.5``. The text
is read by the small tokenizer and recursive-descent parser here, which builds the expression
from sympy's own constructors as it goes. Nothing is ever handed to ``eval``, to ``sympify`` or
``parse_expr`` of the raw text, or to ngspice: the back ends render the sympy expression with
their own printers, so only what this grammar admits can reach them.

Grammar (Python's precedence; ``**`` binds tighter than unary minus and is right-associative)::

    law    := sum
    sum    := term (("+" | "-") term)*
    term   := unary (("*" | "/") unary)*
    unary  := ("-" | "+") unary | power
    power  := atom ("**" unary)?
    atom   := NUMBER | NAME | NAME "(" sum ("," sum)* ")" | "(" sum ")"

NAME is one of the variables the caller allows (a flow element's ``dp``, ``pa``, ``pb``), one of
its parameters, ``pi``, or, before ``(``, a function of ``FUNCTIONS``. Everything else (other
names, attribute access, subscripts, strings, keywords, ``^``, ``;``, a trailing operator) is
refused with a ParameterError naming the offending token.

Domain rule: every back end must compute the same number. ngspice's ``pow(x, y)`` and ``**``
are |x|^y, its ``sqrt`` of a negative argument stops the run and its ``ln`` of a negative one
gives 1e99, where scipy's ``math`` raises. So a non-integer power (``sqrt`` included) must have
a base that is >= 0 by construction (``abs(...)``, ``exp(...)``, a square, a positive
parameter...) and ``log`` an argument > 0 by construction; otherwise the law is refused with
the way to write it (``sign(dp) * abs(dp)**0.5``, ``ssqrt(dp)``).

Exponents: ngspice differentiates ``pow(x, y)`` itself and stops on x = 0 when 0 < y < 1
("out of range for pwr"), so a non-integer exponent of a base that holds a variable is a number,
either a root (1/2, 1/4, which are written with ``sqrt``) or of magnitude above 1;
``abs(dp)**0.7`` is refused with that reason. A base of parameters alone (``k**(1/3)``, k > 0) is
a constant: ngspice never differentiates it, so any rational exponent is fine there.

Refusals quote the user's text of the refused part (the parser keeps each power's, root's and
logarithm's text), not sympy's rewriting of it.

Derivatives: the Jacobians drop the impulse of ``sign`` and write the step of ``min``/``max``
with ``sign`` (``model/derivative``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping

import sympy as sp

from analog.model import physics as ph
from analog.model.params import ParameterError, ValveParams

#: kPa: the regularisation scale of ``ssqrt(x)`` with one argument, the valve's default
SSQRT_EPS_KPA = ValveParams.__dataclass_fields__["sqrt_eps_kpa"].default


def _ssqrt(x, eps=None):
    if eps is not None and not (eps.is_Number and eps > 0):
        # a zero or symbolic scale makes x / sqrt|x| = 0/0 at x = 0
        raise ValueError("ssqrt: its second argument, the scale eps in kPa, must be a number > 0")
    return ph.signed_sqrt(x, sp.Float(SSQRT_EPS_KPA) if eps is None else eps)


#: name -> (sympy constructor, smallest and largest number of arguments, what it is)
FUNCTIONS: dict[str, tuple[Callable, int, int, str]] = {
    "sqrt": (sp.sqrt, 1, 1, "square root; its argument must be >= 0 by construction"),
    "exp": (sp.exp, 1, 1, "exponential"),
    "log": (sp.log, 1, 1, "natural logarithm; its argument must be > 0 by construction"),
    "tanh": (sp.tanh, 1, 1, "hyperbolic tangent"),
    "atan": (sp.atan, 1, 1, "arc tangent, rad"),
    "abs": (sp.Abs, 1, 1, "absolute value"),
    "sign": (sp.sign, 1, 1, "-1, 0 or 1"),
    "min": (sp.Min, 2, 8, "smallest argument"),
    "max": (sp.Max, 2, 8, "largest argument"),
    "ssqrt": (
        _ssqrt,
        1,
        2,
        f"signed regularised root x / (x^2 + eps^2)^(1/4), eps = {SSQRT_EPS_KPA} kPa "
        "unless given as a second argument (the valve's and the orifice's root)",
    ),
}
#: names with a fixed value
CONSTANTS = {"pi": sp.pi}
#: what a parameter may be called: a plain identifier, not a function, constant or variable
PARAM_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,23}$")
#: the longest text a law may be (a law, not a program)
MAX_TEXT = 2000

_TOKEN = re.compile(
    r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<attr>\.[A-Za-z_]\w*)
  | (?P<name>[A-Za-z_]\w*)
  | (?P<op>\*\*|[-+*/(),])
  | (?P<string>'[^']*'?|"[^"]*"?)
  | (?P<other>.)
""",
    re.VERBOSE | re.DOTALL,
)

#: why a token of another kind is refused
_REFUSED = {
    "attr": "attribute access (or a SPICE dot command) is not part of a law",
    "string": "text in quotes is not part of a law",
}
_REFUSED_CHARS = {
    "[": "subscripts are not part of a law",
    "^": "'^' is not a power here; write '**'",
    ":": "':' is not part of a law (no lambda, no slices)",
    ";": "';' is not part of a law",
    "=": "'=' is not part of a law",
}


def _tokens(text: str) -> list[tuple[str, str, int, int]]:
    """(kind, text, column, end) of every token (column 1-based, end the 0-based index after
    it); the kinds of ``_REFUSED`` and ``other`` are kept so that the parser refuses the first
    offending token in reading order."""
    # every match is one named alternative, so lastgroup is always set
    return [
        (m.lastgroup or "", m.group(), m.start() + 1, m.end()) for m in _TOKEN.finditer(text) if m.lastgroup != "space"
    ]


def _refusal(token: tuple[str, str, int, int]) -> str | None:
    kind, value = token[0], token[1]
    if kind in _REFUSED:
        return _REFUSED[kind]
    if kind == "other":
        return _REFUSED_CHARS.get(value, "not part of a law (numbers, names, + - * / **, parentheses, commas)")
    return None


#: deepest nesting of parentheses, signs and powers a law may have (a law, not a program; Python's
#: recursion limit would otherwise end a deep text with a traceback)
MAX_DEPTH = 60
#: largest magnitude of a number and of an integer exponent in a law: beyond these a law would
#: overflow a float or expand into a product of that many factors in the netlist
MAX_NUMBER = 1e300
MAX_INTEGER_EXPONENT = 16


class _Parser:
    """The grammar of the module docstring. ``spans`` maps each power, root and logarithm it
    builds to the user's text of it, so that the domain rule quotes what the user wrote
    (``abs(dp)**0.7``), not sympy's rewriting of it (``Abs(dp)**(7/10)``)."""

    def __init__(self, tokens, names: Mapping[str, sp.Expr], where: str, text: str = "") -> None:
        self.tokens, self.names, self.where, self.i = tokens, names, where, 0
        self.depth = 0
        self.text = text
        self.spans: dict[sp.Expr, str] = {}

    def span(self, first: int, expr: sp.Expr) -> sp.Expr:
        """Remember the text from token ``first`` to the last one taken as ``expr``'s."""
        if first < self.i:
            self.spans.setdefault(expr, self.text[self.tokens[first][2] - 1 : self.tokens[self.i - 1][3]])
        return expr

    def deeper(self):
        self.depth += 1
        if self.depth > MAX_DEPTH:
            self.fail(f"the law nests deeper than {MAX_DEPTH} levels")

    def fail(self, why: str, token=None):
        token = token or (self.tokens[self.i] if self.i < len(self.tokens) else None)
        if token is None:
            prev = self.tokens[-1][1] if self.tokens else ""
            raise ParameterError(f"{self.where}: the text ends after {prev!r}: {why}")
        raise ParameterError(f"{self.where}: {token[1]!r} at column {token[2]}: {_refusal(token) or why}")

    def peek(self) -> str | None:
        return self.tokens[self.i][1] if self.i < len(self.tokens) else None

    def take(self, value: str | None = None):
        if self.i >= len(self.tokens):
            self.fail(f"expected {value!r}" if value else "expected a number, a name or '('")
        tok = self.tokens[self.i]
        if _refusal(tok) or (value is not None and tok[1] != value):
            self.fail(f"expected {value!r}")
        self.i += 1
        return tok

    def law(self) -> sp.Expr:
        out = self.sum()
        if self.i < len(self.tokens):
            self.fail("expected an operator or the end of the law")
        return out

    def sum(self) -> sp.Expr:
        out = self.term()
        while self.peek() in ("+", "-"):
            op = self.take()[1]
            rhs = self.term()
            out = out + rhs if op == "+" else out - rhs
        return out

    def term(self) -> sp.Expr:
        out = self.unary()
        while self.peek() in ("*", "/"):
            op = self.take()[1]
            rhs = self.unary()
            out = out * rhs if op == "*" else out / rhs
        return out

    def unary(self) -> sp.Expr:
        if self.peek() in ("-", "+"):
            op = self.take()[1]
            self.deeper()
            out = -self.unary() if op == "-" else self.unary()
            self.depth -= 1
            return out
        return self.power()

    def power(self) -> sp.Expr:
        first = self.i
        base = self.atom()
        if self.peek() == "**":
            tok = self.take()
            self.deeper()
            exponent = self.unary()
            self.depth -= 1
            if exponent.is_Number and exponent.is_Integer and abs(int(exponent)) > MAX_INTEGER_EXPONENT:
                self.fail(f"an integer exponent may be at most {MAX_INTEGER_EXPONENT} in magnitude", tok)
            if base.is_Number and exponent.is_Number:  # a constant: its value must stay a float
                try:
                    value = abs(float(base)) ** float(exponent)
                except (OverflowError, ZeroDivisionError):
                    value = math.inf
                if not (math.isfinite(value) and value <= MAX_NUMBER):
                    self.fail("the power of these numbers is out of range", tok)
            return self.span(first, base**exponent)
        return base

    def atom(self) -> sp.Expr:
        tok = self.take()
        kind, value = tok[0], tok[1]
        if kind == "number":
            # the range first: Rational("1e999999999") would build that integer
            if not (math.isfinite(float(value)) and abs(float(value)) <= MAX_NUMBER):
                self.fail("the number is out of range", tok)
            return sp.Rational(value)  # exact: 1.5 is 3/2, so abs(dp)**1.5 is a root, not a pow()
        if value == "(":
            self.deeper()
            out = self.sum()
            self.take(")")
            self.depth -= 1
            return out
        if kind != "name":
            self.fail("expected a number, a name or '('", tok)
        if self.peek() == "(":
            if value not in FUNCTIONS:
                self.fail(f"unknown function; known: {', '.join(sorted(FUNCTIONS))}", tok)
            return self.call(tok)
        if value in FUNCTIONS:
            self.fail("a function needs its argument in parentheses", tok)
        if value not in self.names:
            self.fail(f"unknown name; known: {', '.join(sorted(self.names))}", tok)
        return self.names[value]

    def call(self, tok) -> sp.Expr:
        first = self.i - 1
        fn, low, high, _ = FUNCTIONS[tok[1]]
        self.take("(")
        args = [self.sum()]
        while self.peek() == ",":
            self.take()
            args.append(self.sum())
        self.take(")")
        if not low <= len(args) <= high:
            count = str(low) if low == high else f"{low} to {high}"
            self.fail(f"takes {count} argument(s), got {len(args)}", tok)
        try:
            return self.span(first, fn(*args))
        except ValueError as exc:
            self.fail(str(exc), tok)


def check_param_names(params: Mapping[str, float], variables, where: str) -> None:
    """Refuse parameter names that are not plain identifiers or that are taken by a variable,
    a function or a constant."""
    for name in params:
        if not isinstance(name, str) or not PARAM_NAME.fullmatch(name):
            raise ParameterError(
                f"{where}: parameter {name!r} is not a plain name (a letter, then letters, "
                "digits and underscores, at most 24 characters)"
            )
        if name in variables or name in FUNCTIONS or name in CONSTANTS:
            taken = "a variable" if name in variables else "a function" if name in FUNCTIONS else "a constant"
            raise ParameterError(f"{where}: parameter {name!r} is the name of {taken} of the law; call it otherwise")


def _domain(
    expr: sp.Expr,
    signed: Mapping[sp.Symbol, sp.Symbol],
    variables,
    where: str,
    spans: Mapping[sp.Expr, str] | None = None,
) -> None:
    """The domain rule of the module docstring on the built expression, each parameter given
    the sign of its value by ``signed``. A refusal quotes the user's text of the offending part
    (``spans``, from the parser) or, for a sympy expression given as such, sympy's."""
    spans = spans or {}
    variables = set(variables)
    for original in sp.preorder_traversal(expr):
        quote = repr(spans.get(original, sp.sstr(original)))
        node = original.xreplace(signed)
        if node.is_Pow and not node.exp.is_integer and not node.exp.is_Rational:
            raise ParameterError(f"{where}: {quote}: the exponent of a non-integer power must be a number")
        if (
            node.is_Pow
            and not node.exp.is_integer
            and abs(node.exp) < 1
            and node.exp not in ROOTS
            and node.base.free_symbols & variables
        ):
            # only a base that moves with the pressures: ngspice differentiates pow() in the node
            # voltages, and a power of a constant (k**(1/3), k > 0) has no such derivative
            raise ParameterError(
                f"{where}: {quote}: an exponent between -1 and 1 other than a root "
                "(1/2, 1/4): ngspice's pow() fails at 0 there; use sqrt or an exponent above 1"
            )
        if node.is_Pow and not node.exp.is_integer and not node.base.is_nonnegative:
            raise ParameterError(
                f"{where}: {quote}: a root or non-integer power of something that may be negative "
                "(ngspice computes |x|^y, scipy fails); write it of abs(...), e.g. sign(dp)*abs(dp)**0.5, or ssqrt(dp)"
            )
        if isinstance(node, sp.log) and not node.args[0].is_positive:
            raise ParameterError(
                f"{where}: {quote}: the logarithm of something that may be <= 0; "
                "write it of a positive expression, e.g. log(1 + abs(dp))"
            )


def parse_law(text: str, variables: Mapping[str, sp.Symbol], params: Mapping[str, float], where: str) -> sp.Expr:
    """The sympy expression of the law ``text``.

    ``variables``: name -> symbol (a flow element's ``dp``, ``pa``, ``pb``, kPa); ``params``:
    name -> value, each standing as the real symbol ``param_symbol(name)``. The domain rule is
    checked with each parameter given the sign of its value; the expression itself assumes no
    sign, so it stays right for any value a sweep gives it. ``where`` (``element.field``) leads
    every message. Raises ParameterError naming the offending token.
    """
    if not isinstance(text, str):
        raise ParameterError(f"{where}: expected the law as text, got {type(text).__name__}")
    if not text.strip():
        raise ParameterError(f"{where}: the law is empty")
    if len(text) > MAX_TEXT:
        raise ParameterError(f"{where}: the law is {len(text)} characters long; at most {MAX_TEXT}")
    check_param_names(params, variables, where)
    names = {**CONSTANTS, **variables, **{k: param_symbol(k) for k in params}}
    parser = _Parser(_tokens(text), names, where, text)
    expr = parser.law()
    return check_law(expr, variables, params, where, parser.spans)


#: the sympy node types a law given as an expression may hold (those the parser builds)
_EXPRESSION_TYPES = (
    sp.Add,
    sp.Mul,
    sp.Pow,
    sp.Abs,
    sp.sign,
    sp.exp,
    sp.log,
    sp.tanh,
    sp.atan,
    sp.Max,
    sp.Min,
    sp.Symbol,
    sp.Number,
)
#: the non-integer exponents below 1 in magnitude that every back end takes at a base of 0
ROOTS = (sp.Rational(1, 2), sp.Rational(1, 4), sp.Rational(-1, 2), sp.Rational(-1, 4))


def check_law(
    expr,
    variables: Mapping[str, sp.Symbol],
    params: Mapping[str, float],
    where: str,
    spans: Mapping[sp.Expr, str] | None = None,
) -> sp.Expr:
    """A law given as a sympy expression (the Python API), held to what ``parse_law`` admits:
    the same node types, symbols named like a variable or a parameter (whatever their
    assumptions) and the same domain and exponent rules. ``spans`` (from the parser): the
    user's text of each power, root and logarithm, quoted when one is refused."""
    if not isinstance(expr, sp.Expr):
        raise ParameterError(f"{where}: expected the law as text or a sympy expression, got {type(expr).__name__}")
    check_param_names(params, variables, where)
    names = {**variables, **{k: param_symbol(k) for k in params}}
    unknown = sorted(s.name for s in expr.free_symbols if s.name not in names)
    if unknown:
        raise ParameterError(f"{where}: unknown name {unknown[0]!r}; known: {', '.join(sorted(names))}")
    expr = expr.xreplace({s: names[s.name] for s in expr.free_symbols})
    if expr.has(sp.zoo, sp.oo, -sp.oo, sp.nan, sp.I):  # e.g. 1/0, or a huge power of a number
        raise ParameterError(f"{where}: the law is not a finite real expression ({sp.sstr(expr)!r})")
    for node in sp.preorder_traversal(expr):
        if not (isinstance(node, _EXPRESSION_TYPES) or node in (sp.pi, sp.E)):
            raise ParameterError(
                f"{where}: {type(node).__name__} ({sp.sstr(node)!r}) is not part of a law; "
                f"write the law as text with the functions {', '.join(sorted(FUNCTIONS))}"
            )
        if isinstance(node, sp.Number) and not (math.isfinite(float(node)) and abs(float(node)) <= MAX_NUMBER):
            # every back end writes the number as a float: 1e300*1e300 would become inf
            raise ParameterError(f"{where}: the number {sp.sstr(node)[:40]} is out of range (at most {MAX_NUMBER:g})")
        if isinstance(node, sp.Pow) and node.exp.is_Integer and abs(int(node.exp)) > MAX_INTEGER_EXPONENT:
            raise ParameterError(f"{where}: an integer exponent may be at most {MAX_INTEGER_EXPONENT} in magnitude")
    signed = {
        param_symbol(k): sp.Symbol(k, real=True, positive=float(v) > 0 or None, negative=float(v) < 0 or None)
        for k, v in params.items()
    }
    _domain(expr, signed, set(names[k] for k in variables), where, spans)
    return expr


def param_symbol(name: str) -> sp.Symbol:
    """The symbol a parameter stands as in a parsed law (real)."""
    return sp.Symbol(name, real=True)
