"""Elements in physical units: a round tube from its diameter and length, a
round orifice from its bore and Cd (or K), a check valve from its cracking pressure. Each law
against a hand calculation from the textbook formula and the stated air properties; the three
back ends on one small circuit; bad parameters refused with one line; a scene in every back end
and its netlist in plain ngspice."""

import math
import re

import numpy as np
import pytest
import sympy as sp

from analog.backends.simulate import simulate
from analog.backends.spice.netlist import circuit_netlist
from analog.circuit import KINDS, Chamber, Circuit, FlowSource, Profile
from analog.circuit.elements.check_valve import CheckValve
from analog.circuit.elements.geometric import RoundOrifice, RoundTube
from analog.cli.main import main
from analog.model import air
from analog.model import laws as lw
from analog.model.params import ParameterError
from analog.scenes.scene import parse_scene
from analog.studies.equivalence import TOLERANCES

#: air at 20 °C and 1 atm as the docstring of model/air.py states them (tables: 1.81e-5, 1.204)
MU, RHO = 1.8133e-5, 1.2041  # Pa s, kg/m^3
M3S = 1e-3 / 60  # m^3/s per SLPM at the standard state (101.325 kPa, 20 °C)


def _flow(element, dp_kpa: float) -> float:
    """The element's flow law at a pressure difference a - b, SLPM."""
    a, b, rate = _flow_law(element)
    return float(rate.subs({a: dp_kpa, b: 0.0}))


def _flow_law(element):
    """(a, b, the element's flow a -> b as a sympy expression in its node pressures, SLPM)."""
    a, b = sp.symbols("a b", real=True)

    class Symbols:
        def pressure(self, node):
            return {element.a: a, element.b: b}[node]

        def constant(self, value, label=""):
            return sp.Float(value)

    (fl,) = element.laws(Symbols()).flows
    return a, b, fl.rate


def test_the_registry_holds_the_kinds_and_the_r_forms_are_unchanged():
    assert KINDS["round_tube"] is RoundTube and KINDS["round_orifice"] is RoundOrifice
    assert KINDS["check_valve"] is CheckValve
    assert [f.name for f in KINDS["tube"].FIELDS] == ["a", "b", "r", "c"]
    # the gas law (compressibility) adds two fields after them, defaulting to the analogue's law
    assert [f.name for f in KINDS["orifice"].FIELDS] == ["a", "b", "r", "sqrt_eps_kpa", "gas", "critical_ratio"]
    assert KINDS["orifice"]("o", "n", "atm", 1.0).gas == "incompressible"


def test_air_properties_at_20_c():
    assert air.viscosity_pa_s(20.0) == pytest.approx(MU, rel=1e-4)
    assert air.density_kg_m3(20.0) == pytest.approx(RHO, rel=1e-4)
    assert air.viscosity_pa_s(100.0) == pytest.approx(2.17e-5, rel=0.01)  # tables: 2.17e-5 Pa s at 100 °C


def test_hagen_poiseuille_for_a_2_mm_by_1_m_tube_at_low_flow():
    d, length, q = 2e-3, 1.0, 0.05  # m, m, SLPM (Re 35)
    r_si = 128 * MU * length / (math.pi * d**4)  # Pa s/m^3
    dp_kpa = r_si * q * M3S / 1e3  # 0.03848 kPa
    tube = RoundTube("t", "n", "atm", 2.0, 1000.0)
    assert tube.laminar_resistance == pytest.approx(0.76960, rel=1e-4)  # kPa/SLPM
    assert dp_kpa == pytest.approx(0.03848, rel=1e-3)
    assert _flow(tube, dp_kpa) == pytest.approx(q, rel=3e-4)  # the law is laminar here to 1e-12
    assert tube.reynolds(q) == pytest.approx(4 * RHO * q * M3S / (math.pi * d * MU), rel=1e-4)


def test_blasius_at_high_reynolds_number():
    d, length, q = 4e-3, 1.0, 30.0  # m, m, SLPM
    v = q * M3S / (math.pi * d**2 / 4)  # 39.79 m/s
    re_ = RHO * v * d / MU  # 10570
    f = 0.3164 * re_**-0.25
    dp_kpa = f * length / d * RHO * v**2 / 2 / 1e3  # 7.44 kPa
    assert re_ == pytest.approx(1.057e4, rel=1e-3) and dp_kpa == pytest.approx(7.44, rel=2e-3)
    tube = RoundTube("t", "n", "atm", 4.0, 1000.0)
    assert _flow(tube, dp_kpa) == pytest.approx(q, rel=1e-3)  # the law is Blasius here to 1e-6
    assert tube.blasius_coefficient * q**1.75 == pytest.approx(dp_kpa, rel=1e-4)


@pytest.mark.parametrize("minor_losses", [False, True])
def test_the_tube_law_is_odd_increasing_and_leaves_the_laminar_law_at_re_2242(minor_losses):
    tube = RoundTube("t", "n", "atm", 3.0, 500.0, minor_losses=minor_losses)
    dps = np.linspace(-60.0, 60.0, 2001)
    a, b, rate = _flow_law(tube)
    # in floating point, as every back end evaluates it (2001 exact substitutions took minutes)
    law = sp.lambdify(a, rate.subs(b, 0.0), "math")
    q = np.array([law(float(x)) for x in dps])
    assert np.all(np.diff(q) > 0) and np.allclose(q, -q[::-1])
    assert tube.reynolds(tube.transition_kpa / tube.laminar_resistance) == pytest.approx(2242, rel=1e-3)


def test_the_tube_volume_is_its_isothermal_capacitance():
    v_litre = math.pi * 1e-3**2 * 1.0 * 1e3  # 2 mm x 1 m: 3.1416 mL
    tube = RoundTube("t", "n1", "n2", 2.0, 1000.0, volume=True)
    assert tube.capacitance == pytest.approx(60 * v_litre / 101.325, rel=1e-9)  # 1.8603e-3 SLPM s/kPa
    # the chamber convention of docs/model.md: C0 = 0.06 SLPM s/kPa = 1 mL/kPa is 101.3 mL rigid
    assert air.isothermal_capacitance(101.325e-6) == pytest.approx(0.06, rel=1e-12)
    assert RoundTube("t", "n1", "n2", 2.0, 1000.0).capacitance == 0.0


def test_the_orifice_against_cd_and_the_bore():
    d, cd, q = 1e-3, 0.61, 5.0  # m, -, SLPM
    area = math.pi * d**2 / 4
    dp_kpa = RHO * (q * M3S) ** 2 / (2 * cd**2 * area**2) / 1e3  # 18.21 kPa
    o = RoundOrifice("o", "n", "atm", 1.0, cd=cd)
    assert dp_kpa == pytest.approx(18.21, rel=1e-3)
    assert o.r * q**2 == pytest.approx(dp_kpa, rel=1e-4)
    assert _flow(o, dp_kpa) == pytest.approx(q, rel=2e-5)  # the hand's rho has 5 digits
    assert _flow(o, -dp_kpa) == pytest.approx(-q, rel=2e-5)
    assert RoundOrifice("o", "n", "atm", 1.0, loss_k=1 / cd**2).r == pytest.approx(o.r, rel=1e-12)


def test_the_check_valve_is_shut_below_cracking_and_open_above():
    g, crack, width = 0.5, 5.0, 0.2  # SLPM/kPa, kPa, kPa
    cv = CheckValve("cv", "n", "atm", cracking_kpa=crack, g=g, width_kpa=width)
    assert _flow(cv, 0.0) == 0.0 and -1e-20 < _flow(cv, -20.0) <= 0.0  # no backflow
    below, above = crack - 10 * width, crack + 13 * width  # 3 and 7.6 kPa
    assert 0.0 < _flow(cv, below) < 1e-10 * g * below  # shut: 10 widths below, 2e-11 open
    assert _flow(cv, crack) == pytest.approx(g * crack * lw.CRACK_OPENING, rel=1e-12)  # flow starts at cracking
    assert _flow(cv, above) == pytest.approx(g * above, rel=1e-8)  # open
    orifice = CheckValve("cv", "n", "atm", crack, 2.0, law="orifice")
    assert _flow(orifice, 16.0) == pytest.approx(2.0 * 4.0, rel=1e-8)  # g sqrt(dp) once open


#: the small circuit of the back-end test and the scene: 10 SLPM into a chamber, a 3 mm x 1 m
#: round tube (with its volume) to a second chamber, a 2 mm orifice to a third and a check
#: valve to the atmosphere
Q_IN = 10.0
#: s: eight times the slowest time constant (0.46 s, all three chambers through the check valve)
DURATION_S = 8.0


def _circuit() -> Circuit:
    return Circuit(
        (
            FlowSource("pump", "n1", Profile.constant(Q_IN)),
            Chamber("c1", "n1", 0.06),
            RoundTube("hose", "n1", "n2", 3.0, 1000.0, volume=True),
            Chamber("c2", "n2", 0.06),
            RoundOrifice("jet", "n2", "n3", 2.0, cd=0.61),
            Chamber("c3", "n3", 0.06),
            CheckValve("cv", "n3", "atm", 5.0, 0.5),
        ),
        title="physical elements",
    )


#: Pressures on a common grid of 801 points: the equivalence suite's smooth-circuit tolerance
#: (0.01 kPa + 1e-3 relative). Measured (2026-12-17), of 29 kPa: spice/scipy 1.6e-3 kPa,
#: compiled/scipy 8e-4 kPa, both set by the linear interpolation of each run's own time points
#: during the first 0.3 s of rise. At the end (steady state, no interpolation) they agree to 1e-7
#: kPa; the test holds them to 1e-5.
TRACE = TOLERANCES["trace_kpa"]
END_KPA = 1e-5
PAIRS = (("spice", "scipy"), ("compiled", "scipy"))


@pytest.fixture(scope="module")
def runs():
    circuit = _circuit()
    return {b: simulate(circuit, DURATION_S, b).raise_for_status() for b in ("scipy", "spice", "compiled")}


@pytest.mark.compiled
@pytest.mark.spice
@pytest.mark.parametrize("pair", PAIRS, ids=lambda p: "-".join(p))
def test_the_three_back_ends_agree_on_a_circuit_of_the_new_elements(runs, pair):
    a, b = runs[pair[0]], runs[pair[1]]
    grid = np.linspace(0.0, DURATION_S, 801)
    for n in ("p(n1)", "p(n2)", "p(n3)"):
        pa, pb = np.interp(grid, a.t_s, a.traces[n]), np.interp(grid, b.t_s, b.traces[n])
        assert all(TRACE.holds(x, y) for x, y in zip(pa, pb)), (n, np.max(np.abs(pa - pb)))
        assert abs(a.traces[n][-1] - b.traces[n][-1]) < END_KPA, (n, a.traces[n][-1], b.traces[n][-1])


@pytest.mark.spice
def test_the_steady_state_is_the_hand_calculation(runs):
    end = {n: runs["scipy"].traces[n][-1] for n in ("p(n1)", "p(n2)", "p(n3)")}
    # check valve fully open: 10 = 0.5 p3; orifice: r Q^2; tube: Blasius at Re 4700 (0.3 % off)
    r_jet = RHO * (Q_IN * M3S) ** 2 / (2 * 0.61**2 * (math.pi * 2e-3**2 / 4) ** 2) / 1e3
    v = Q_IN * M3S / (math.pi * 3e-3**2 / 4)
    dp_hose = 0.3164 * (RHO * v * 3e-3 / MU) ** -0.25 * 1.0 / 3e-3 * RHO * v**2 / 2 / 1e3
    assert end["p(n3)"] == pytest.approx(Q_IN / 0.5, rel=1e-6)
    assert end["p(n2)"] - end["p(n3)"] == pytest.approx(r_jet, rel=1e-4)
    assert end["p(n1)"] - end["p(n2)"] == pytest.approx(dp_hose, rel=5e-3)


def test_the_netlist_writes_the_tube_and_the_valve_from_their_laws_and_the_orifice_as_the_library_one():
    text = circuit_netlist(_circuit(), 1.0)
    assert re.search(r"^Bhose_0 n1 n2 I = .*pow\(", text, re.M)
    assert re.search(r"^Chose_0 n1 0 \S+ ic=0$", text, re.M) and re.search(r"^Chose_1 n2 0 ", text, re.M)
    assert re.search(r"^Xjet n2 n3 orifice r=\S+ sqeps=0.001$", text, re.M)
    assert re.search(r"^Bcv_0 n3 0 I = .*tanh\(", text, re.M)


def test_a_round_orifice_reads_back_as_the_library_orifice_with_its_r():
    from pathlib import Path

    from analog.circuit.elements.restrictions import Orifice
    from analog.scenes.reader import read_netlist

    jet = RoundOrifice("jet", "n", "atm", 1.0, cd=0.61)
    circuit = Circuit((FlowSource("pump", "n", Profile.constant(2.0)), Chamber("c", "n", 0.06), jet))
    folder = Path(__file__).resolve().parent.parent / "netlists"
    text = circuit_netlist(circuit, 1.0, include=["elements.lib"])
    bare = "\n".join(ln for ln in text.splitlines() if not ln.startswith("* analog element"))
    back, _, _ = read_netlist(bare, folder=folder)
    assert back.element("jet") == Orifice("jet", "n", "atm", jet.r)
    # its '* analog element' line gives the round orifice itself back
    assert read_netlist(text, folder=folder)[0].element("jet") == jet


@pytest.mark.spice
def test_a_tube_volume_beside_a_pressure_dependent_bellows_is_folded_into_it():
    from analog.circuit import Bellows

    circuit = Circuit(
        (
            FlowSource("pump", "n1", Profile.constant(2.0)),
            Chamber("c1", "n1", 0.06),
            RoundTube("hose", "n1", "n2", 2.0, 1000.0, volume=True),
            Bellows("b", "n2", 0.05, 0.001),
        )
    )
    text = circuit_netlist(circuit, 1.0)
    assert re.search(r"^\* Chose_1: \S+ folded into bellows b$", text, re.M), text
    runs = {b: simulate(circuit, 2.0, b).raise_for_status() for b in ("spice", "scipy")}
    assert abs(runs["spice"].traces["p(n2)"][-1] - runs["scipy"].traces["p(n2)"][-1]) < 1e-3


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: RoundTube("t", "n", "atm", -2.0, 1000.0), "t.d_mm: must be > 0"),
        (lambda: RoundTube("t", "n", "atm", 2000.0, 1000.0), "t.d_mm: expected a bore between"),
        (lambda: RoundTube("t", "n", "atm", 2.0, 0.0), "t.length_mm: must be > 0"),
        (lambda: RoundTube("t", "n", "atm", 2.0, 1000.0, temperature_c=500.0), "t.temperature_c: must be <= 200"),
        (lambda: RoundTube("t", "n", "atm", 2.0, 1000.0, volume="yes"), "t.volume: expected true or false"),
        (lambda: RoundOrifice("o", "n", "atm", 1.0), "o: give one of cd"),
        (lambda: RoundOrifice("o", "n", "atm", 1.0, cd=0.6, loss_k=2.0), "o: give one of cd"),
        (lambda: RoundOrifice("o", "n", "atm", 1.0, cd=1.5), "o.cd: a discharge coefficient is at most 1"),
        (lambda: RoundOrifice("o", "n", "atm", 1.0, loss_k=-1.0), "o.loss_k: must be > 0"),
        (lambda: CheckValve("cv", "n", "atm", -1.0, 0.5), "cv.cracking_kpa: must be >= 0"),
        (lambda: CheckValve("cv", "n", "atm", 5.0, 0.0), "cv.g: must be > 0"),
        (lambda: CheckValve("cv", "n", "atm", 5.0, 0.5, width_kpa=0.0), "cv.width_kpa: must be > 0"),
        (lambda: CheckValve("cv", "n", "atm", 5.0, 0.5, law="sqrt"), "cv.law: expected one of"),
        (lambda: CheckValve("cv", "n", "n", 5.0, 0.5), "cv: a check valve needs two different nodes"),
        (
            lambda: CheckValve("cv", "n", "atm", 0.3, 0.5),
            "cv.cracking_kpa: must be at least 0.70 x width_kpa",
        ),  # would leak back
        (lambda: RoundOrifice("o", "n", "atm", 1.0, loss_k=0.5), "o.loss_k: a loss factor is at least 1"),  # Cd > 1
    ],
)
def test_bad_parameters_are_refused_with_one_line(make, words):
    with pytest.raises(ParameterError) as info:
        make()
    assert words in str(info.value) and "\n" not in str(info.value), str(info.value)


SCENE = """\
name = "physical-elements"
title = "a pump through a round tube, a round orifice and a check valve"
duration_s = 8.0

[[elements]]
kind = "flow_source"
name = "pump"
node = "n1"
q_slpm = 10.0

[[elements]]
kind = "chamber"
name = "c1"
node = "n1"
c = 0.06

[[elements]]
kind = "round_tube"
name = "hose"
a = "n1"
b = "n2"
d_mm = 3.0
length_mm = 1000.0
volume = true

[[elements]]
kind = "chamber"
name = "c2"
node = "n2"
c = 0.06

[[elements]]
kind = "round_orifice"
name = "jet"
a = "n2"
b = "n3"
d_mm = {d_mm}
cd = 0.61

[[elements]]
kind = "chamber"
name = "c3"
node = "n3"
c = 0.06

[[elements]]
kind = "check_valve"
name = "cv"
a = "n3"
b = "atm"
cracking_kpa = 5.0
g = 0.5

[outputs]
save = ["p(n1)", "p(n2)", "p(n3)", "q(hose)", "q(jet)", "q(cv)"]
"""


@pytest.mark.spice
def test_a_scene_of_the_new_elements_runs_in_every_back_end_and_its_netlist_in_plain_ngspice(
    tmp_path, capsys, plain_ngspice
):
    path = tmp_path / "physical.toml"
    path.write_text(SCENE.format(d_mm=2.0))
    import tomllib

    assert parse_scene(tomllib.loads(path.read_text())).circuit.elements == _circuit().elements
    assert main(["simulate", str(path), "--backend", "all", "--out", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert all(f"{b}: ok" in out for b in ("spice", "scipy", "compiled")), out
    plain_ngspice(tmp_path / "run" / "netlist.cir")


def test_the_cli_refuses_a_bad_diameter_with_exit_2_and_one_line(tmp_path, capsys):
    path = tmp_path / "physical.toml"
    path.write_text(SCENE.format(d_mm=-2.0))
    assert main(["simulate", str(path)]) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert out == "" and len(lines) == 1 and "Traceback" not in err, err
    assert "jet.d_mm: must be > 0" in lines[0], lines[0]


def test_analog_elements_lists_them_and_the_docs_hold_them(capsys):
    from pathlib import Path

    assert main(["elements", "round_tube"]) == 0
    out = capsys.readouterr().out
    assert "round_tube:" in out and "d_mm [mm], required" in out and "length_mm [mm], required" in out
    docs = Path(__file__).resolve().parent.parent / "docs"
    text = (docs / "elements.md").read_text()
    assert all(f"## `{k}`" in text for k in ("round_tube", "round_orifice", "check_valve"))
    assert 'kind = "round_tube"' in (docs / "scenes.md").read_text()


def test_the_tube_law_is_the_one_the_elements_use():
    assert lw.tube_flow().subs({lw.inv_dpt: 0}) == lw.g * lw.dp  # no turbulence: Hagen-Poiseuille
