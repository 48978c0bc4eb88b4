"""The compiled back end's printer writes powers as products and square roots: the text has no
``pow`` for the powers it knows, and its values agree with ``pow`` where it has none."""

import math

import numba as nb
import numpy as np
import pytest
import sympy as sp

from analog.backends.compiled.codegen import KernelPrinter

X, Y = sp.Symbol("x"), sp.Symbol("y")
#: the rational powers written with square roots, and two that stay ``pow``
ROOTS = [sp.Rational(p, q) for q in (2, 4) for p in range(-4 * q, 4 * q + 1) if p % q and math.gcd(p, q) == 1]
KEPT = [sp.Rational(1, 3), sp.Rational(9, 2)]
#: each power inside a larger expression, where missing brackets around its text would bind wrongly
EMBEDDED = [
    lambda w: Y / w,
    lambda w: Y * w,
    lambda w: -w,
    lambda w: 2**w,
    lambda w: w**2,
    lambda w: w**Y,
    lambda w: Y - w,
    lambda w: 1 / (1 + w),
]


def _text(exponent) -> str:
    return _print(sp.Pow(X, exponent, evaluate=False))


def _print(expr) -> str:
    return KernelPrinter({"fully_qualified_modules": True}).doprint(expr)


def test_rational_powers_have_no_pow():
    for e in ROOTS:
        text = _text(e)
        assert "**" not in text and "pow" not in text, (e, text)
        assert text.count("math.sqrt") == {2: 1, 4: 2}[e.q] + (1 if e.q == 4 and abs(e.p) % 4 == 3 else 0), (e, text)
    for e in KEPT:
        assert "**" in _text(e)


@pytest.mark.compiled
def test_rational_powers_equal_pow():
    """Each rendered power, compiled by numba as the kernel compiles it (IEEE arithmetic), against
    numpy's ``power`` over 0, below 0, inf and many magnitudes: within 4 units in the last place,
    NaN where ``pow`` is NaN, the same infinities. Not at -0.0: IEEE's square root keeps the sign
    of a zero (sqrt(-0) = -0, so 1 / sqrt(-0) = -inf where pow gives inf), as the square roots
    written before these powers did; the laws' roots are of sums like x^2 + b0^2 with b0 > 0."""
    exponents = ROOTS
    body = "\n".join(f"    out[{i}] = {_text(e)}" for i, e in enumerate(exponents))
    source = f"def powers(x, out):\n{body}\n"
    scope = {"math": math}
    exec(source, scope)
    powers = nb.njit(error_model="numpy")(scope["powers"])
    xs = np.concatenate([[0.0, -1.0, -2.5, math.inf], np.geomspace(1e-12, 1e12, 301)])
    out = np.empty(len(exponents))
    for x in xs:
        powers(x, out)
        with np.errstate(all="ignore"):
            want = np.power(x, np.array([float(e) for e in exponents]))
        for e, got, ref in zip(exponents, out, want):
            if math.isnan(ref):
                assert math.isnan(got), (x, e, got)
            elif math.isinf(ref) or ref == 0.0:
                assert got == ref, (x, e, got, ref)
            else:
                assert abs(got - ref) <= 4 * np.spacing(abs(ref)), (x, e, got, ref)


def test_embedded_powers_keep_their_meaning():
    """A rendered power inside a quotient, product, negation, power and sum evaluates as sympy's
    expression does (at positive x, y, where every form is defined): the text brings its own
    brackets."""
    at = {X: sp.Rational(7, 3), Y: sp.Rational(5, 4)}
    for e in ROOTS:
        for embed in EMBEDDED:
            expr = embed(sp.Pow(X, e, evaluate=False))
            text = _print(expr)
            got = eval(text, {"math": math, "x": float(at[X]), "y": float(at[Y])})
            want = float(expr.subs(at))
            assert math.isclose(got, want, rel_tol=1e-12), (e, text, got, want)
