"""Compressibility, optional per scene : the orifice's density at the mean
pressure, choked flow (ISO 6358) and a chamber given by its volume with an isothermal or
adiabatic gas. Each law against a hand derivation; the elements and the scene table [gas] with
their refusals (exit 2, one line, through the CLI); the netlist forms read back; the study's
table. The three back ends are compared in tests/test_equivalence.py."""

import math
import re
import tomllib

import pytest
import sympy as sp

from analog.backends.spice.netlist import circuit_netlist
from analog.circuit import Chamber, Circuit, Profile
from analog.circuit.elements import Orifice, PressureSource
from analog.circuit.elements.geometric import RoundOrifice
from analog.cli.main import main
from analog.model import compressible as cg
from analog.model.params import ParameterError
from analog.scenes.reader import read_netlist
from analog.scenes.scene import builtin_scene_files, parse_scene

P_ATM = 101.325  # kPa
C = 1.3  # SLPM/sqrt(kPa): an orifice of r = 1/C^2
B = 0.528  # the ideal nozzle's critical ratio
EPS = 1e-9  # kPa: a regularisation far below every Delta p of the checks


def _law(name):
    f = sp.lambdify((cg.pa, cg.pb, cg.c, cg.b_crit, cg.sqeps), cg.orifice_gas_flow(name))
    return lambda p_a, p_b, b=B: float(f(p_a, p_b, C, b, EPS))


def _iso6358(p_a, p_b, b=B):
    """ISO 6358 as printed, absolute pressures, C_s = c sqrt((1 - b)/(2 p_atm))."""
    up, dn = P_ATM + max(p_a, p_b), P_ATM + min(p_a, p_b)
    ratio, cs = dn / up, C * math.sqrt((1 - b) / (2 * P_ATM))
    q = cs * up * (math.sqrt(1 - ((ratio - b) / (1 - b)) ** 2) if ratio > b else 1.0)
    return math.copysign(q, p_a - p_b)


def test_the_mean_density_law_is_the_orifice_law_times_the_root_of_the_mean_absolute_pressure():
    q = _law("mean_density")
    # m = Cd A sqrt(2 rho dp), rho = rho_atm p_m / p_atm: at 100 -> 0 kPa gauge, p_m = 151.325 kPa
    assert q(100.0, 0.0) == pytest.approx(C * 10.0 * math.sqrt(151.325 / P_ATM), rel=1e-12)
    assert q(0.0, 100.0) == pytest.approx(-q(100.0, 0.0), rel=1e-12)
    # around the atmosphere it is the incompressible law (p_m = p_atm at 0 gauge mean)
    assert q(0.5, -0.5) == pytest.approx(C * 1.0, rel=1e-12)


@pytest.mark.parametrize(
    "p_a, p_b",
    [(5.0, 3.0), (50.0, 0.0), (200.0, 0.0), (0.0, 200.0), (300.0, 100.0), (-60.0, 0.0), (250.0, 40.0), (40.0, 250.0)],
)
def test_the_choked_law_is_iso_6358_on_both_branches_and_in_both_directions(p_a, p_b):
    assert _law("choked")(p_a, p_b) == pytest.approx(_iso6358(p_a, p_b), rel=1e-10)


def test_the_two_branches_of_the_choked_law_meet_with_one_slope_at_the_critical_ratio():
    q = _law("choked")
    p_crit = P_ATM / B - P_ATM  # upstream gauge pressure where pr = b against the atmosphere: 90.58 kPa
    assert p_crit == pytest.approx(90.58, abs=0.01)
    cs = C * math.sqrt((1 - B) / (2 * P_ATM))
    assert q(p_crit, 0.0) == pytest.approx(cs * (P_ATM + p_crit), rel=1e-12)  # the plateau C_s P_u
    h = 1e-4
    left = (q(p_crit, 0.0) - q(p_crit - h, 0.0)) / h
    right = (q(p_crit + h, 0.0) - q(p_crit, 0.0)) / h
    # choked, the flow grows with P_u only (slope C_s); the ellipse's own slope in pr is 0 there
    assert left == pytest.approx(cs, rel=1e-3) and right == pytest.approx(cs, rel=1e-3)


def test_at_small_delta_p_the_choked_law_is_the_incompressible_one_at_the_atmosphere():
    q = _law("choked")
    for dp in (1e-2, 1e-1):
        assert q(dp, 0.0) == pytest.approx(C * math.sqrt(dp), rel=1e-3 * dp)
    # the sonic conductance that makes it so: C_s = c sqrt((1 - b) / (2 p_atm))
    cs = float(cg.sonic_conductance().subs({cg.c: C, cg.b_crit: B}))
    assert cs == pytest.approx(C * math.sqrt(0.472 / 202.65), rel=1e-12)
    # subsonic, it is the mean-density law times sqrt(1 - b |dp| / (2 (1 - b) p_m)) (the docstring's
    # 2 (1 - b) P_u - |dp| = 2 (1 - b) p_m - b |dp|): the two meet at small dp at any mean pressure
    for p_a, p_b in ((150.05, 149.95), (60.0, 20.0)):
        p_m = P_ATM + (p_a + p_b) / 2
        factor = math.sqrt(1 - B * abs(p_a - p_b) / (2 * (1 - B) * p_m))
        assert q(p_a, p_b) == pytest.approx(_law("mean_density")(p_a, p_b) * factor, rel=1e-12)


def test_the_gas_laws_stay_finite_and_smooth_where_a_solver_may_try_them():
    for name in ("mean_density", "choked"):
        q = _law(name)
        assert q(0.0, 0.0) == 0.0 and math.isfinite(q(-150.0, -140.0)) and math.isfinite(q(-300.0, 0.0))
        f = sp.lambdify((cg.pa, cg.pb, cg.c, cg.b_crit, cg.sqeps), cg.orifice_gas_flow(name))
        slope0 = (f(1e-7, 0.0, C, B, 1e-3) - f(-1e-7, 0.0, C, B, 1e-3)) / 2e-7
        assert slope0 == pytest.approx(C / math.sqrt(1e-3), rel=1e-3)  # the regularised root's slope at 0


def test_a_chamber_from_its_volume_isothermal_is_c0_and_adiabatic_is_c0_over_gamma():
    assert Chamber("c", "n", volume_ml=101.325).c == pytest.approx(
        0.06, rel=1e-12
    )  # docs/model.md: C0 = 0.06 is 1 mL/kPa
    assert Chamber("c", "n", volume_ml=101.325, process="adiabatic").c == pytest.approx(0.06 / 1.4, rel=1e-12)
    assert Chamber("c", "n").c == 0.06 and Chamber("c", "n", 0.1).c == 0.1
    # the same number as the tube volume's capacitance (air.isothermal_capacitance at 20 °C)
    from analog.model import air

    assert Chamber("c", "n", volume_ml=7.1).c == pytest.approx(air.isothermal_capacitance(7.1e-6), rel=1e-12)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Orifice("o", "n", "atm", 1.0, gas="sonic"), "o.gas: expected one of"),
        (lambda: Orifice("o", "n", "atm", 1.0, gas="choked", critical_ratio=1.0), "o.critical_ratio: a critical"),
        (lambda: RoundOrifice("o", "n", "atm", 1.0, cd=0.6, critical_ratio=-0.1), "o.critical_ratio: must be >= 0"),
        (lambda: Chamber("c", "n", 0.06, volume_ml=100.0), "c: give c or volume_ml, not both"),
        (lambda: Chamber("c", "n", process="adiabatic"), "c.process: a process needs the chamber's volume_ml"),
        (lambda: Chamber("c", "n", volume_ml=100.0, process="polytropic"), "c.process: expected one of"),
        (lambda: Chamber("c", "n", volume_ml=-1.0), "c.volume_ml: must be > 0"),
    ],
)
def test_bad_gas_values_are_refused_with_one_line(make, message):
    with pytest.raises(ParameterError, match=re.escape(message)) as info:
        make()
    assert "\n" not in str(info.value)


def _circuit(gas="choked", b=0.45):
    return Circuit(
        (
            PressureSource("sup", "s", Profile(((0.0, 0.0), (0.5, 250.0)))),
            RoundOrifice("feed", "s", "n", 0.8, cd=0.61, gas=gas, critical_ratio=b),
            Chamber("ch", "n", volume_ml=100.0, process="adiabatic"),
            Orifice("vent", "n", "atm", 2.0, gas="mean_density"),
        ),
        title="gas",
    )


def test_the_netlist_uses_the_gas_subcircuits_and_reads_back_to_the_same_laws():
    text = circuit_netlist(_circuit(), 2.0)
    assert "orifice_choked r=" in text and "bcrit=0.45" in text and "Xvent n 0 orifice_mean_density" in text
    assert ".subckt orifice_choked a b params: r=1 sqeps=0.001 bcrit=0.528" in text
    # without the '* analog element' lines, the library forms: the round orifice as an orifice
    bare = "\n".join(ln for ln in text.splitlines() if not ln.startswith("* analog element"))
    back, _, _ = read_netlist(bare)
    feed, vent = back.element("feed"), back.element("vent")
    assert (feed.KIND, feed.gas, feed.critical_ratio) == ("orifice", "choked", 0.45)
    assert feed.r == pytest.approx(_circuit().element("feed").r) and vent.gas == "mean_density"
    assert back.element("ch").c == pytest.approx(_circuit().element("ch").c)
    # with them, every element as it was written
    assert {e.name: e for e in read_netlist(text)[0].elements} == {e.name: e for e in _circuit().elements}


@pytest.mark.spice
def test_the_gas_netlist_runs_in_plain_ngspice(tmp_path, plain_ngspice):
    path = tmp_path / "gas.cir"
    path.write_text(circuit_netlist(_circuit(), 2.0))
    plain_ngspice(path)


def _scene_data(**gas):
    data = tomllib.loads(builtin_scene_files()["gas-supply"].read_text())
    if gas:
        data["gas"] = gas
    return data


def test_gas_supply_is_off_by_default_and_a_gas_table_sets_the_orifices_and_chambers():
    plain = parse_scene(_scene_data()).circuit
    assert plain.element("feed").gas == "incompressible" and plain.element("c0").process == "isothermal"
    scene = parse_scene(_scene_data(orifice_law="choked", critical_ratio=0.3, chamber_process="adiabatic"))
    feed, chamber = scene.circuit.element("feed"), scene.circuit.element("c0")
    assert (feed.gas, feed.critical_ratio, chamber.process) == ("choked", 0.3, "adiabatic")
    assert chamber.c == pytest.approx(plain.element("c0").c / 1.4)


def test_an_element_keeps_its_own_gas_law_over_the_scene_default():
    data = _scene_data(orifice_law="choked")
    data["elements"][1]["gas"] = "mean_density"
    assert parse_scene(data).circuit.element("feed").gas == "mean_density"


@pytest.mark.parametrize(
    "gas, message",
    [
        ({"orifice_law": "sonic"}, "gas.orifice_law: expected one of ('incompressible', 'mean_density', 'choked')"),
        ({"chamber_process": "cold"}, "gas.chamber_process: expected one of"),
        ({"critical_ratio": -1}, "gas.critical_ratio: must be >= 0"),
        ({"density": "mean"}, "gas: unknown key(s) ['density']"),
    ],
)
def test_bad_gas_tables_are_refused(gas, message):
    with pytest.raises(ParameterError, match=re.escape(message)):
        parse_scene(_scene_data(**gas))


def test_a_gas_key_that_reaches_no_element_is_refused():
    data = _scene_data(chamber_process="adiabatic")
    data["elements"][2] = {"kind": "chamber", "name": "c0", "node": "chamber", "c": 0.06}
    with pytest.raises(
        ParameterError, match=re.escape("gas.chamber_process: the scene has no chamber given by volume_ml")
    ):
        parse_scene(data)


def test_the_cli_refuses_a_bad_gas_law_with_exit_2_and_one_line(tmp_path, capsys):
    path = tmp_path / "gas.toml"
    text = builtin_scene_files()["gas-supply"].read_text() + '\n[gas]\norifice_law = "supersonic"\n'
    path.write_text(text)
    assert main(["simulate", str(path)]) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert out == "" and len(lines) == 1 and "Traceback" not in err, err
    assert "gas.orifice_law: expected one of" in lines[0]
    path.write_text(
        text.replace('[gas]\norifice_law = "supersonic"\n', "").replace("cd = 0.61", 'cd = 0.61\ngas = "x"')
    )
    assert main(["simulate", str(path)]) == 2
    assert "feed.gas: expected one of" in capsys.readouterr().err


def test_analog_gas_effects_prints_the_table_of_each_effect(tmp_path, capsys):
    out_file = tmp_path / "gas.md"
    assert main(["gas-effects", "--backend", "scipy", "--out", str(out_file)]) == 0
    out = capsys.readouterr().out
    assert out == out_file.read_text()
    rows = [ln for ln in out.splitlines() if ln.startswith("| ") and "effect" not in ln]
    assert len(rows) == 5 and all("oscillation" in r for r in rows)
    # choked, the feed is a constant flow source C_s P_u whatever the chamber does: 12.71 SLPM
    cs = RoundOrifice("f", "a", "b", 0.8, cd=0.61).r ** -0.5 * math.sqrt((1 - B) / (2 * P_ATM))
    assert f"{cs * (P_ATM + 250.0):.2f}" in rows[2] and f"{cs * (P_ATM + 250.0):.2f}" in rows[4]


def test_a_critical_ratio_that_no_choked_law_uses_is_refused():
    # in [gas] without a choked orifice, on an element whose law does not use it, or >= 1
    with pytest.raises(
        ParameterError,
        match=re.escape("gas.critical_ratio: the scene has no orifice or round_orifice with the choked law"),
    ):
        parse_scene(_scene_data(critical_ratio=0.3))
    with pytest.raises(ParameterError, match=re.escape("gas.critical_ratio: the scene has no orifice")):
        parse_scene(_scene_data(orifice_law="mean_density", critical_ratio=0.3))
    data = _scene_data()
    data["elements"][1].update(gas="mean_density", critical_ratio=0.3)
    with pytest.raises(ParameterError, match=re.escape("feed.critical_ratio: only the choked law uses it")):
        parse_scene(data)
    with pytest.raises(
        ParameterError, match=re.escape("gas.critical_ratio: a critical pressure ratio must be below 1")
    ):
        parse_scene(_scene_data(orifice_law="choked", critical_ratio=2.0))


def test_gas_effects_keeps_to_the_effects_that_reach_the_scene_and_refuses_element_settings(tmp_path, capsys):
    text = builtin_scene_files()["gas-supply"].read_text()
    orifice_only = tmp_path / "orifice-only.toml"  # the chamber given by c: no process to vary
    orifice_only.write_text(text.replace("volume_ml = 101.325", "c = 0.06"))
    assert main(["gas-effects", str(orifice_only)]) == 0
    rows = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| ") and "effect" not in ln]
    assert [r.split(" | ")[0] for r in rows] == [
        "| none (the analogue)",
        "| orifice density at the mean pressure",
        "| choked orifice flow (ISO 6358)",
    ]
    own = tmp_path / "own.toml"  # an element's own law would hold in every row
    own.write_text(text.replace("cd = 0.61", 'cd = 0.61\ngas = "choked"'))
    assert main(["gas-effects", str(own)]) == 2
    assert "element feed of scene" in capsys.readouterr().err
    assert main(["gas-effects", "pinch-damping"]) == 2
    assert "no effect of [gas] reaches it" in capsys.readouterr().err


def test_gas_effects_writes_its_file_again_and_refuses_a_bad_one_before_running(tmp_path, capsys):
    out_file = tmp_path / "gas.md"
    orifice_only = tmp_path / "orifice-only.toml"
    orifice_only.write_text(builtin_scene_files()["gas-supply"].read_text().replace("volume_ml = 101.325", "c = 0.06"))
    for _ in range(2):  # a second run rewrites the table
        assert main(["gas-effects", str(orifice_only), "--out", str(out_file)]) == 0
        assert capsys.readouterr().out == out_file.read_text()
    for bad, message in ((tmp_path, "is a folder"), (tmp_path / "no" / "x.md", "does not exist")):
        assert main(["gas-effects", str(orifice_only), "--out", str(bad)]) == 2
        out, err = capsys.readouterr()
        assert out == "" and message in err and len(err.strip().splitlines()) == 1  # refused before any run
