"""Derivatives of the laws as the solvers use them: almost everywhere.

A user's law (``law_text``) may hold ``sign(x)``, whose derivative sympy writes as
``2 DiracDelta(x)``, and ``max``/``min``, whose derivative is ``Heaviside(x)``. The impulse is
of no use to a Newton iteration and no printer renders either, so the back ends' Jacobians take
d sign(x)/dx = 0 wherever it exists (as ngspice does with ``sgn``) and write the step as
(1 + sign(x)) / 2, equal to sympy's Heaviside everywhere, its value 1/2 at 0 included. Laws
without these functions are differentiated exactly as before.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp


def derivative(expr: sp.Expr, var: sp.Symbol) -> sp.Expr:
    """d expr / d var, with the impulses of ``sign`` (DiracDelta) dropped and the steps of
    ``max``/``min`` (Heaviside) written with ``sign``."""
    d = sp.diff(expr, var)
    if d.has(sp.DiracDelta):
        d = d.replace(sp.DiracDelta, lambda *args: sp.S.Zero)
    if d.has(sp.Heaviside):
        d = d.replace(sp.Heaviside, lambda x, *_: (1 + sp.sign(x)) / 2)
    return d


def jacobian(exprs: Sequence[sp.Expr], variables: Sequence[sp.Symbol]) -> list[list[sp.Expr]]:
    """The rows d exprs[i] / d variables[j] of ``derivative``."""
    return [[derivative(e, v) for v in variables] for e in exprs]
