"""The expression printer: the simplest text of an expression (subtraction, one division,
parentheses only where ngspice's precedence needs them), the same value as sympy's in ngspice,
and the rearrangements it makes (a shared root, gathered constants) the same expression."""

import numpy as np
import pytest
import sympy as sp

from analog.backends.spice.render import Constants, render, render_operand, share_roots, valve_sources
from analog.backends.spice.runner import NgspiceSession
from analog.model import physics as ph

x, y, c = sp.symbols("x y c", real=True)
STATES = {x: "V(x)", y: "V(y)"}


@pytest.mark.parametrize(
    "expr, text",
    [
        (x - y, "V(x) - V(y)"),
        (-x, "-V(x)"),
        (-x - y, "-V(x) - V(y)"),
        (x - x * (y + 1), "V(x) - V(x)*(1 + V(y))"),
        (1 - sp.exp(-x), "1 - exp(-V(x))"),
        (x / (y * (1 + x)), "V(x)/(V(y)*(1 + V(x)))"),
        (2 * x / (1 + y) ** 2, "2*V(x)/((1 + V(y))*(1 + V(y)))"),
        (1 / sp.sqrt(1 + x**2), "1/sqrt(1 + V(x)*V(x))"),
        (x * (1 + y**2) ** sp.Rational(3, 2), "V(x)*(1 + V(y)*V(y))*sqrt(1 + V(y)*V(y))"),
        (x / (1 + y**2) ** sp.Rational(1, 4), "V(x)/sqrt(sqrt(1 + V(y)*V(y)))"),
        (sp.Piecewise((x, x < 1), (y - x, x < 2), (0, True)), "V(x) < 1 ? V(x) : V(x) < 2 ? V(y) - V(x) : 0"),
        (x * sp.Piecewise((x, x < 1), (1, True)), "V(x)*(V(x) < 1 ? V(x) : 1)"),
        (sp.Piecewise((x + 1, x - 1 < y), (y, True)), "V(y) > V(x) - 1 ? 1 + V(x) : V(y)"),
    ],
    ids=lambda v: str(v) if isinstance(v, str) else "",
)
def test_the_printer_writes_the_simplest_text(expr, text):
    assert render(expr, STATES) == text


def test_a_negative_constant_written_as_its_value_is_subtracted():
    # the netlist writer's generic form writes a circuit's constants as numbers
    names = {**STATES, c: "-2.5"}
    assert render(x + c * y, names) == "V(x) - 2.5*V(y)"
    assert render(x - c * y, names) == "V(x) + 2.5*V(y)"
    assert render(c * y, names) == "-2.5*V(y)"
    assert render(x - y / c, names) == "V(x) + V(y)/2.5"


def test_an_operand_is_parenthesised_only_when_it_needs_to_be():
    assert render_operand(x * y, STATES) == "V(x)*V(y)"
    assert render_operand(x + y, STATES) == "(V(x) + V(y))"
    assert render_operand(sp.Piecewise((x, x < 1), (y, True)), STATES) == "(V(x) < 1 ? V(x) : V(y))"


def test_the_spring_law_computes_its_root_once():
    # sqrt(b0^2 + x^2) twice in the law as written (physics), once as printed
    e = ph.branch_expressions(False, ph.OPEN).dome_velocity
    root_argument = ph.P["b0_mm"] ** 2 + ph.x**2
    assert e.count(root_argument) == 2
    assert share_roots(e).count(root_argument) == 1
    assert sp.simplify(share_roots(e) - e) == 0
    src = valve_sources(False)
    assert src.dome_velocity.count("sqrt(") == 1 and "-1" not in src.dome_velocity
    assert "sqrt(sqrt(" in src.flow


def test_the_orifice_law_gathers_its_constants_into_one_name():
    consts = Constants()
    law = ph.branch_expressions(False, ph.OPEN).flow
    text = render(law, {ph.x: "V(dome)", ph.dp: "V(p)"}, consts)
    defs = dict(consts.definitions())
    # ci*rho + ci*(1 - rho)*(1 - exp(.)) + sinf*(x - xopen): one constant, one product by exp
    assert text.count("exp(") == 1 and text.count(" + ") + text.count(" - ") == 4, text
    gathered = [name for name, d in defs.items() if "rho" in d and "xopen" in d]
    assert len(gathered) == 1, defs


#: expressions whose printed text leans on ngspice's precedence (subtraction of sums and
#: products, divisions by products, signs before products and functions, ternaries inside a
#: product and nested in each other, negative constants written as numbers)
TRAPS = [
    x - (y - x * y),
    x - (y + 2) / (x * y + 3),
    -(x * y) / (3 + x) - y,
    -sp.exp(-x * y) + 1 / (x * (y + 1) * (x + 3)),
    x * sp.Piecewise((1 - y, x < y - 1), (y / (x + 2), x <= 4), (-x, True)) - 2,
    sp.sqrt(x**2 + 1) ** 3 / (1 + y**2) ** sp.Rational(1, 4) - x**2 * y**3,
    c * (x - c) - y / c + c**2,
    (x - 1) * (y - 2) / ((x + c) * (1 - y)),
    x / y**2 - 1 / (x * x) + y**3,
    x / (c + c * x**2) - 2 / (3 + 2 * y * y),
]


def test_a_divisors_common_constant_coefficient_joins_the_products_constant():
    k = sp.Symbol("k", positive=True)
    consts = Constants()
    assert render(x / (k + k * x**2), STATES, consts) == "k1*V(x)/(1 + V(x)*V(x))"
    assert consts.definitions() == [("k1", "1/k")]
    # a negative coefficient would only move a sign: left as it is
    assert render(y / (1 - k * x) ** 2, STATES, Constants()) == "V(y)/((1 - k*V(x))*(1 - k*V(x)))"
    # the tube law's 1 + x^2/b0^2 under kr/b0: the root's argument b0^2 + x^2, kr*b0 above
    src = valve_sources(False)
    assert src.dome_velocity.count("(k7 + V(dome)*V(dome))") == 2 and ".param k8={b0*kr}" in src.constants, src


@pytest.mark.spice
def test_ngspice_evaluates_the_printed_text_as_sympy_does():
    # c written as its value (the generic form), and as a parameter with the constants named
    points = [(0.7, -1.3), (-2.0, 0.4), (3.5, 2.25), (5.0, -0.5)]
    consts = Constants()
    lines = ["* printer precedence check", ".param c=-2.5"]
    body, expected, vectors = [], [], []
    for i, (vx, vy) in enumerate(points):
        body += [f"Vx{i} x{i} 0 DC {vx}", f"Vy{i} y{i} 0 DC {vy}"]
        probes = {x: f"V(x{i})", y: f"V(y{i})"}
        for j, e in enumerate(TRAPS):
            for form, text in (("n", render(e, {**probes, c: "-2.5"})), ("k", render(e, probes, consts))):
                body += [f"B{i}_{j}{form} 0 o{i}_{j}{form} I = {text}", f"R{i}_{j}{form} o{i}_{j}{form} 0 1"]
                expected.append(float(e.subs({x: vx, y: vy, c: -2.5})))
                vectors.append(f"v(o{i}_{j}{form})")
    lines += consts.param_lines() + body + [".op", ".end"]
    data, _ = NgspiceSession.get().run("\n".join(lines) + "\n", vectors)
    np.testing.assert_allclose([data[v][0] for v in vectors], expected, rtol=1e-12, atol=1e-12)
