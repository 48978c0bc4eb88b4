"""User-defined elements: a flow law written as text in a scene or in Python,
read by the whitelist parser (analog/model/law_text.py), runs in every back end from the one
sympy expression; anything outside the whitelist is refused naming the element and the token."""

import json

import numpy as np
import pytest
import sympy as sp

from analog.backends.simulate import simulate
from analog.backends.spice.netlist import circuit_netlist
from analog.circuit import KINDS, Chamber, Circuit, Custom
from analog.cli.main import main
from analog.model.params import ParameterError
from analog.scenes.scene import parse_scene

C, P0 = 0.05, 50.0  # SLPM s/kPa, kPa: a chamber emptying to the atmosphere from 50 kPa

#: law -> (k, closed form p(t) of C dp/dt = -Q(p), duration s)
LAWS = {
    "k * dp": (0.1, lambda t, k: P0 * np.exp(-k * t / C), 2.0),
    # C dp/dt = -k p^1.5: p^-1/2 grows linearly
    "k * sign(dp) * abs(dp)**1.5": (0.02, lambda t, k: (P0**-0.5 + k * t / (2 * C)) ** -2, 2.0),
    # C dp/dt = -k sqrt(p): sqrt(p) falls linearly and reaches 0 at t* = 2 C sqrt(P0) / k; run to 0.8 t*,
    # clear of the infinite slope of the root at 0
    "k * sign(dp) * sqrt(abs(dp))": (
        0.05,
        lambda t, k: (np.sqrt(P0) - k * t / (2 * C)) ** 2,
        0.8 * 2 * C * np.sqrt(P0) / 0.05,
    ),
}
#: Largest difference from the closed form, kPa (of 50), per back end at its default settings.
#: Measured (2026-12-16) over the three laws: scipy (LSODA rtol 1e-8) 2e-7-1.2e-6, compiled
#: (Dormand-Prince rtol 1e-8) 2-4e-8, ngspice (gear-2, TMAX 1 ms) 2e-7-5e-5.
TOLERANCE_KPA = {"scipy": 2e-5, "compiled": 2e-5, "spice": 2e-4}


def _emptying(law: str, k: float) -> Circuit:
    return Circuit((Chamber("tank", "n", C), Custom("nozzle", "n", "atm", law, {"k": k})), {"n": P0})


def test_registry_finds_the_kind():
    assert KINDS["custom"] is Custom


def _law_backends():
    # each law is its own circuit structure: ~25 s of numba compiling in a fresh cache, so CI's
    # short form runs the compiled back end on the first law only (all three under -m slow)
    for i, law in enumerate(LAWS):
        for backend in ("scipy", "compiled", "spice"):
            marks = [pytest.mark.slow] if backend == "compiled" and i > 0 else []
            yield pytest.param(law, backend, marks=marks, id=f"{law}-{backend}")


@pytest.mark.parametrize("law, backend", list(_law_backends()))
def test_a_chamber_emptying_through_a_custom_law_matches_the_closed_form(law, backend):
    k, exact, duration = LAWS[law]
    r = simulate(_emptying(law, k), duration, backend, saves=["p(n)", "q(nozzle)"]).raise_for_status()
    p = r.traces["p(n)"]
    err = np.max(np.abs(p - exact(r.t_s, k)))
    assert err < TOLERANCE_KPA[backend], f"{backend}: {err:.3g} kPa from the closed form"
    dp = sp.Symbol("dp", real=True)
    q = sp.lambdify(dp, Custom("x", "n", "atm", law, {"k": k}).law.xreplace({sp.Symbol("k", real=True): k}), "numpy")(p)
    assert np.allclose(r.traces["q(nozzle)"], q, rtol=1e-6, atol=1e-9)  # q(...) is the law's flow


def test_the_netlist_holds_the_law_rendered_by_the_printer_not_the_users_text():
    text = circuit_netlist(_emptying("k * sign(dp) * abs(dp)**1.5", 0.02), 1.0)
    line = next(ln for ln in text.splitlines() if ln.startswith("Bnozzle"))
    assert line == "Bnozzle_0 n 0 I = 0.02*abs(V(n))*sqrt(abs(V(n)))*sgn(V(n))"


def test_a_law_from_python_may_be_a_sympy_expression():
    dp, k = sp.symbols("dp k")
    e = Custom("nozzle", "n", "atm", k * sp.Max(dp, 0) ** sp.Rational(3, 2), {"k": 0.02})
    assert e.law == sp.Symbol("k", real=True) * sp.Max(0, sp.Symbol("dp", real=True)) ** sp.Rational(3, 2)
    with pytest.raises(ParameterError, match=r"nozzle\.flow: sin .*not part of a law"):
        Custom("nozzle", "n", "atm", sp.sin(dp), {})
    with pytest.raises(ParameterError, match=r"nozzle\.flow: unknown name 'q'"):
        Custom("nozzle", "n", "atm", k * sp.Symbol("q"), {"k": 1.0})


@pytest.mark.parametrize("backend", ["spice", pytest.param("compiled", marks=pytest.mark.slow)])
def test_every_function_of_the_whitelist_runs_in_every_back_end(backend):
    # compiled under -m slow only: one more structure to compile (~25 s in a fresh cache)
    law = (
        "k * tanh(dp / 10) + k * atan(pa / 10) + 1e-3 * max(dp, 0) - 1e-3 * min(dp, 0) + k * ssqrt(dp)"
        " + 1e-4 * log(1 + abs(dp)) * exp(-pb) + 1e-5 * abs(dp)**1.7 * sign(dp) + 1e-6 * pi * dp"
    )
    c = Circuit((Chamber("tank", "n", C), Custom("nozzle", "n", "atm", law, {"k": 0.05})), {"n": P0})
    end = {b: simulate(c, 1.0, b, saves=["p(n)"]).raise_for_status().traces["p(n)"][-1] for b in ("scipy", backend)}
    assert end["scipy"] < 0.9 * P0  # it empties
    # the end values (the compiled run samples its own few steps)
    assert abs(end[backend] - end["scipy"]) < TOLERANCE_KPA[backend], (backend, end)


#: (law, the token its refusal must name)
REFUSED = [
    ("__import__('os')", "__import__"),
    ("__import__('os').system('ls')", "__import__"),
    ("dp.real", ".real"),
    ("x[0]", "x"),
    ("dp[0]", "["),
    ("lambda: 1", "lambda"),
    ("'a'", "'a'"),
    (".control", ".control"),
    ("dp\n.control\nshell ls\n.endc", ".control"),
    ("foo(dp)", "foo"),
    ("q", "q"),
    ("k * q", "q"),
    ("dp **", "**"),
    ("dp ^ 2", "^"),
    ("sqrt", "sqrt"),
    ("min(dp)", "min"),
    ("dp dp", "dp"),
    ("(dp", ")"),
    ("1e999 * dp", "1e999"),
    ("k = 1", "="),
]


@pytest.mark.parametrize("text, token", REFUSED, ids=[t for t, _ in REFUSED])
def test_text_outside_the_whitelist_is_refused_naming_the_element_and_the_token(text, token):
    with pytest.raises(ParameterError) as info:
        Custom("nozzle", "n", "atm", text, {"k": 0.02})
    message = str(info.value)
    assert message.startswith("nozzle.flow: ") and repr(token) in message and "\n" not in message, message


@pytest.mark.parametrize(
    "text, words",
    [
        ("", "empty"),
        ("   ", "empty"),
        ("sqrt(dp)", "may be negative"),
        ("dp**0.5", "may be negative"),
        ("log(dp)", "logarithm"),
        ("abs(dp)**0.7", "exponent between -1 and 1"),
        ("abs(dp)**k", "must be a number"),
        ("k / 0", "not a finite real"),
    ],
)
def test_laws_the_back_ends_would_compute_differently_are_refused(text, words):
    with pytest.raises(ParameterError, match=rf"^nozzle\.flow: .*{words}"):
        Custom("nozzle", "n", "atm", text, {"k": 0.02})


@pytest.mark.parametrize(
    "text, words",
    [
        ("1e999999999*dp", "out of range"),  # Rational() would build that integer first
        ("9**9**9*dp", "integer exponent"),
        ("dp**100000000", "integer exponent"),  # a huge power or product
        ("10**400*dp", "integer exponent"),
        ("((2**16)**16)**16*dp", "out of range"),
        ("1e300*1e300*dp", "out of range"),
        ("(" * 400 + "dp" + ")" * 400, "nests deeper"),
        ("-" * 1500 + "dp", "nests deeper"),  # not a RecursionError
        ("ssqrt(dp, 0)", "must be a number > 0"),
        ("ssqrt(dp, k)", "must be a number > 0"),  # 0/0 at dp = 0
    ],
)
def test_laws_that_would_hang_overflow_or_crash_are_refused_in_one_line(text, words):
    with pytest.raises(ParameterError, match=rf"^nozzle\.flow: .*{words}"):
        Custom("nozzle", "n", "atm", text, {"k": 0.02})


@pytest.mark.parametrize(
    "params, name",
    [
        ({"sqrt": 1.0}, "sqrt"),
        ({"dp": 1.0}, "dp"),
        ({"pa": 1.0}, "pa"),
        ({"pi": 3.0}, "pi"),
        ({"a b": 1.0}, "a b"),
        ({"_k": 1.0}, "_k"),
        ({"k": "0.02"}, "k"),
        ({"k": float("nan")}, "k"),
    ],
)
def test_bad_parameters_are_refused_naming_the_element_and_the_parameter(params, name):
    with pytest.raises(ParameterError) as info:
        Custom("nozzle", "n", "atm", "dp", params)
    assert str(info.value).startswith("nozzle.params") and name in str(info.value), str(info.value)


SCENE = """\
name = "nozzle-emptying"
title = "a chamber emptying through a user-defined nozzle"
duration_s = 2.0

[[elements]]
kind = "chamber"
name = "tank"
node = "tank"
c = 0.05

[[elements]]
kind = "custom"
name = "nozzle"
a = "tank"
b = "atm"
flow = {flow}
params = {{ k = 0.02 }}

[initial]
pressures_kpa = {{ tank = 50.0 }}

[outputs]
save = ["p(tank)", "q(nozzle)"]
"""


def _scene_file(tmp_path, flow: str):
    path = tmp_path / "nozzle.toml"
    path.write_text(SCENE.format(flow=json.dumps(flow)))  # a JSON string is a TOML basic string
    return path


@pytest.mark.spice
def test_a_scene_with_a_custom_element_runs_in_every_back_end_and_its_netlist_in_plain_ngspice(
    tmp_path, capsys, plain_ngspice
):
    path = _scene_file(tmp_path, "k * sign(dp) * abs(dp)**1.5")
    assert main(["simulate", str(path), "--backend", "all", "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert all(f"{b}: ok" in out for b in ("spice", "scipy", "compiled")), out
    plain_ngspice(tmp_path / "run" / "netlist.cir")
    assert main(["scenes", str(path)]) == 0
    assert "Bnozzle_0 tank 0 I = 0.02*abs(V(tank))*sqrt(abs(V(tank)))*sgn(V(tank))" in capsys.readouterr().out


@pytest.mark.parametrize(
    "text, token",
    [REFUSED[0], REFUSED[2], REFUSED[6], REFUSED[7], REFUSED[8], REFUSED[10], REFUSED[12]],
    ids=lambda v: str(v),
)
def test_the_cli_exits_2_with_one_line_naming_the_element_and_the_token(tmp_path, capsys, text, token):
    assert main(["simulate", str(_scene_file(tmp_path, text))]) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert out == "" and len(lines) == 1 and "Traceback" not in err, err
    assert "error: nozzle.flow:" in lines[0] and repr(token) in lines[0], lines[0]


def test_a_scene_refuses_an_unknown_key_and_a_bad_params_table():
    spec = {"kind": "custom", "name": "nozzle", "a": "n", "b": "atm", "flow": "k * dp"}
    base = {"name": "leaky", "duration_s": 1.0, "elements": [{"kind": "chamber", "name": "c", "node": "n", "c": C}]}
    scene = parse_scene({**base, "elements": base["elements"] + [{**spec, "params": {"k": 0.1}}]})
    assert scene.circuit.element("nozzle").parameters == {"k": 0.1}
    with pytest.raises(ParameterError, match="unknown key"):
        parse_scene({**base, "elements": base["elements"] + [{**spec, "law": "dp"}]})
    with pytest.raises(ParameterError, match=r"nozzle\.params: expected a table"):
        parse_scene({**base, "elements": base["elements"] + [{**spec, "params": 3}]})


def test_analog_elements_lists_it_and_the_docs_hold_it(capsys):
    from pathlib import Path

    assert main(["elements", "custom"]) == 0
    out = capsys.readouterr().out
    assert "custom:" in out and "flow [SLPM], required" in out and "params [table], default {}" in out
    docs = Path(__file__).resolve().parent.parent / "docs"
    assert "## `custom`" in (docs / "elements.md").read_text()
    assert 'flow = "k * sign(dp) * abs(dp)**1.5"' in (docs / "scenes.md").read_text()
