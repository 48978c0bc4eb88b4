"""The actuator with a measured pressure-volume curve (analog/circuit/elements/actuator.py):
its interpolation (pchip of the stored standard volume), a flat curve as a chamber, constant
inflow against the closed form in every back end, the checks of a curve (tables, CSV files,
scenes, the CLI), the SPICE form and what reads it back."""

from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from analog.backends.simulate import simulate
from analog.backends.spice.netlist import circuit_netlist
from analog.backends.spice.render import UnsupportedExpression, render
from analog.circuit import KINDS, Chamber, Circuit, FlowSource, Profile
from analog.circuit.elements.actuator import Actuator
from analog.cli.main import main
from analog.model import air, pv_curve
from analog.model.params import ParameterError
from analog.scenes.reader import NetlistError, read_netlist
from analog.scenes.scene import builtin_scene_files, load_scene, parse_scene

#: a measured-looking bellows: stiff at first, then levelling off (kPa, mL)
CURVE = ((0.0, 20.0), (10.0, 25.0), (20.0, 40.0), (40.0, 60.0), (60.0, 65.0))
Q, P0 = 5.0, 5.0  # SLPM, kPa


def test_registry_finds_the_kind():
    assert KINDS["actuator"] is Actuator


def test_stored_volume_and_the_chamber_convention():
    # 101.325 mL rigid: C0 = 0.06 SLPM s/kPa (docs/model.md), as air.isothermal_capacitance
    assert pv_curve.rigid_capacitance(101.325) == pytest.approx(0.06, rel=1e-15)
    assert pv_curve.rigid_capacitance(50.0) == pytest.approx(air.isothermal_capacitance(50e-6), rel=1e-12)
    # 1 mL at 1 atm gauge holds 2 standard mL = 0.12 SLPM s
    assert float(pv_curve.stored_slpm_s(air.P_ATM_KPA, 1.0)) == pytest.approx(0.12)


@pytest.mark.spice
def test_a_flat_curve_is_a_chamber_in_every_back_end():
    flat = Actuator("act", "n", ((0.0, 101.325), (50.0, 101.325), (100.0, 101.325)))
    p = np.linspace(-20.0, 150.0, 50)
    assert np.allclose(flat.capacitance(p), 0.06, rtol=1e-13, atol=0)
    assert np.allclose(flat.volume_ml(p), 101.325, rtol=1e-12)
    src = FlowSource("src", "n", Profile.constant(Q))
    for backend in ("scipy", "spice"):
        a = simulate(Circuit((src, flat), {"n": P0}), 1.0, backend).raise_for_status()
        c = simulate(Circuit((src, Chamber("act", "n", 0.06)), {"n": P0}), 1.0, backend).raise_for_status()
        assert np.interp(1.0, a.t_s, a.traces["p(n)"]) == pytest.approx(P0 + Q / 0.06, abs=1e-6)
        assert np.max(np.abs(a.traces["p(n)"] - np.interp(a.t_s, c.t_s, c.traces["p(n)"]))) < 1e-6


def test_the_slopes_are_scipys_pchip_where_the_floor_does_not_act():
    # a gently curving table: scipy's end slopes stay above the rigid capacitance there
    points = ((0.0, 50.0), (20.0, 58.0), (40.0, 64.0), (70.0, 69.0), (100.0, 71.0))
    a = Actuator("act", "n", points)
    p, v = np.array(points).T
    ref = PchipInterpolator(p, pv_curve.stored_slpm_s(p, v))
    x = np.linspace(0.0, 100.0, 1001)
    assert np.allclose(a.pieces.value(x), ref(x), rtol=1e-13, atol=1e-13)
    assert np.allclose(a.capacitance(x), ref(x, 1), rtol=1e-12, atol=1e-14)
    assert np.allclose(a.volume_ml(p), v, rtol=1e-13)


def _scipy(points):
    p, v = np.array(points).T
    return PchipInterpolator(p, pv_curve.stored_slpm_s(p, v))


def test_an_end_slope_is_held_at_the_rigid_capacitance():
    # a flat start then a steep rise: scipy's three-point end slope turns negative and is set to 0
    steep = ((0.0, 10.0), (10.0, 10.0), (12.0, 40.0))
    assert _scipy(steep)(0.0, 1) == 0.0
    assert Actuator("act", "n", steep).capacitance(0.0) == pytest.approx(pv_curve.rigid_capacitance(10.0))
    # CURVE's first end slope by scipy is positive but below what the gas alone gives (dV/dp < 0 there)
    assert 0 < _scipy(CURVE)(0.0, 1) < pv_curve.rigid_capacitance(20.0)


def test_the_capacitance_stays_positive_and_the_curve_monotone():
    a = Actuator("act", "n", CURVE)
    p, v = np.array(CURVE).T
    assert a.capacitance(0.0) == pytest.approx(pv_curve.rigid_capacitance(20.0))  # the floor: gas compresses
    low, _ = a.pieces.min_slope()
    x = np.linspace(-50.0, 200.0, 5001)
    assert low > 0 and np.min(a.capacitance(x)) >= low * (1 - 1e-12)
    # monotone, through the measured points, and straight beyond the table (C constant)
    assert np.all(np.diff(a.pieces.value(x)) > 0)
    assert np.allclose(a.volume_ml(p), v, rtol=1e-13)
    assert a.capacitance(100.0) == a.pieces.d[-1] == pytest.approx(a.capacitance(60.0), rel=1e-12)
    assert a.capacitance(-30.0) == a.capacitance(0.0) == a.pieces.d[0]


def _closed_form(a: Actuator, t: np.ndarray) -> np.ndarray:
    """p(t) of a constant inflow Q into the actuator alone: n(p(t)) = n(p0) + Q t (SLPM s)."""
    n0 = float(a.pieces.value(P0))
    return np.array(
        [brentq(lambda p, ti=ti: float(a.pieces.value(p)) - n0 - Q * ti, -50.0, 500.0, xtol=1e-12) for ti in t]
    )


@pytest.mark.parametrize("backend, tol_kpa", [("scipy", 2e-4), ("compiled", 2e-4), ("spice", 5e-3)])
def test_constant_inflow_matches_the_closed_form_in_every_back_end(backend, tol_kpa):
    """Into the table, through its knots and beyond its end (64 kPa at 1 s; the table ends at 60)."""
    a = Actuator("act", "n", CURVE)
    r = simulate(
        Circuit((FlowSource("src", "n", Profile.constant(Q)), a), {"n": P0}), 1.0, backend, saves=["p(n)", "v(act)"]
    ).raise_for_status()
    exact = _closed_form(a, r.t_s)
    assert exact[-1] > CURVE[-1][0]
    assert np.max(np.abs(r.traces["p(n)"] - exact)) < tol_kpa
    # the stroke: the volume trace is the curve at the trace's pressure
    assert np.allclose(r.traces["v(act)"], a.volume_ml(r.traces["p(n)"]), rtol=1e-6, atol=1e-6)


BAD_TABLES = [
    (((0, 10),), "at least 2 points"),
    (((0, 10), (0, 12)), "point 2: pressures must increase strictly"),
    (((0, 10), (10, 12), (5, 13)), "point 3: pressures must increase strictly"),
    (((0, 10), (10, 9)), "point 2: volumes must not decrease"),
    (((0, 0), (10, 1)), "point 1: volumes must be > 0 mL"),
    (((-120, 5), (10, 6)), "above vacuum"),
    (((0, 10), (10, float("nan"))), "point 2: expected two finite numbers"),
    (((0, 10), (10, "x")), "point 2: expected two numbers"),
    (((0, 10), (10, 12, 3)), "point 2: expected [p_kpa, v_ml]"),
    (((0, 10), (True, 12)), "point 2: expected two finite numbers"),
    (3.0, "expected a CSV file or a table"),
]


@pytest.mark.parametrize("curve, message", BAD_TABLES)
def test_a_bad_table_is_refused_naming_the_point(curve, message):
    with pytest.raises(ParameterError, match="act.curve") as info:
        Actuator("act", "n", curve)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_the_atmosphere_is_refused():
    with pytest.raises(ParameterError, match="node other than atm"):
        Actuator("act", "atm", CURVE)


BAD_FILES = [
    ("volume_ml,pressure_kpa\n0,10\n10,12\n", "row 1: expected the header pressure_kpa,volume_ml"),
    ("pressure_kpa,volume_ml\n0,10\n10,abc\n", "row 3: '10,abc' is not two numbers"),
    ("# a comment\npressure_kpa,volume_ml\n0,10\n\n10,12,1\n", "row 5: expected 2 columns"),
    ("pressure_kpa,volume_ml\n0,10\n10,12\n5,13\n", "row 4: pressures must increase strictly"),
    ("pressure_kpa,volume_ml\n", "at least 2 points"),
    ("# only a comment\n", "is empty"),
]


@pytest.mark.parametrize("text, message", BAD_FILES)
def test_a_bad_csv_is_refused_naming_the_file_and_row(tmp_path, text, message):
    path = tmp_path / "curve.csv"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        Actuator("act", "n", str(path))
    assert message in str(info.value) and str(path) in str(info.value)


def test_a_missing_file_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="cannot read the curve file .*nope.csv"):
        Actuator("act", "n", tmp_path / "nope.csv")


def test_a_csv_with_comments_reads_as_the_table(tmp_path):
    path = tmp_path / "curve.csv"
    path.write_text("# measured 2026-12-16\npressure_kpa, volume_ml\n" + "".join(f"{p},{v}\n" for p, v in CURVE))
    assert Actuator("act", "n", path) == Actuator("act", "n", CURVE)


def test_a_csv_saved_by_a_spreadsheet_with_a_byte_order_mark_reads_as_the_table(tmp_path):
    path = tmp_path / "curve.csv"  # Excel's "CSV UTF-8" starts with U+FEFF
    path.write_bytes(("\ufeffpressure_kpa,volume_ml\n" + "".join(f"{p},{v}\n" for p, v in CURVE)).encode("utf-8"))
    assert Actuator("act", "n", path) == Actuator("act", "n", CURVE)


def _scene(curve) -> dict:
    return {
        "name": "act",
        "duration_s": 1.0,
        "elements": [
            {"kind": "flow_source", "name": "src", "node": "n", "q_slpm": Q},
            {"kind": "actuator", "name": "act", "node": "n", "curve": curve},
        ],
        "outputs": {"save": ["p(n)", "v(act)"]},
    }


def test_a_scene_takes_the_curve_inline_or_from_a_file_next_to_it(tmp_path, monkeypatch):
    (tmp_path / "curve.csv").write_text("pressure_kpa,volume_ml\n" + "".join(f"{p},{v}\n" for p, v in CURVE))
    scene_file = tmp_path / "act.toml"
    scene_file.write_text(
        'name = "act"\nduration_s = 1.0\n'
        '[[elements]]\nkind = "flow_source"\nname = "src"\nnode = "n"\nq_slpm = 5.0\n'
        '[[elements]]\nkind = "actuator"\nname = "act"\nnode = "n"\ncurve = "curve.csv"\n'
    )
    monkeypatch.chdir(Path(__file__).parent)  # the path is the scene file's, not the working folder's
    from_file = load_scene(scene_file).circuit.element("act")
    inline = parse_scene(_scene([list(pt) for pt in CURVE])).circuit.element("act")
    assert from_file == inline == Actuator("act", "n", CURVE)


def test_a_scene_with_a_bad_curve_exits_2_with_one_line(tmp_path, capsys):
    (tmp_path / "curve.csv").write_text("pressure_kpa,volume_ml\n0,10\n10,9\n")
    scene_file = tmp_path / "bad.toml"
    scene_file.write_text(
        'name = "bad"\nduration_s = 1.0\n'
        '[[elements]]\nkind = "flow_source"\nname = "src"\nnode = "n"\nq_slpm = 5.0\n'
        '[[elements]]\nkind = "actuator"\nname = "act"\nnode = "n"\ncurve = "curve.csv"\n'
    )
    assert main(["simulate", str(scene_file), "--backend", "scipy"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "act.curve" in err and "row 3: volumes must not decrease" in err


def test_the_built_in_scene_reads_its_csv():
    assert "bellows-curve.csv" in builtin_scene_files()["actuator-oscillator"].read_text()
    act = load_scene("actuator-oscillator").circuit.element("act")
    assert len(act.curve) == 12 and act.curve[0] == (0.0, 60.0)


def test_the_spice_form_and_the_reader_refuses_it_in_one_line():
    c = Circuit((FlowSource("src", "n", Profile.constant(Q)), Actuator("act", "n", CURVE)), {"n": P0})
    text = circuit_netlist(c, 1.0, saves=["p(n)", "v(act)"])
    lines = text.splitlines()
    assert "Eact act__p 0 n 0 1" in lines and "Cact act__p 0 1 ic=5" in lines
    b = next(ln for ln in lines if ln.startswith("Bact "))
    assert b.startswith("Bact 0 n I = i(Eact) * (0 > V(n) ? ") and b.count("?") == len(CURVE)
    assert ".save v(n) v(act__v)" in lines
    with pytest.raises(
        NetlistError, match=r"line \d+: element 'Eact' is not in the subset.*cannot be read back"
    ) as info:
        read_netlist(text, "deck")
    assert "\n" not in str(info.value)


def test_the_pyspice_circuit_carries_the_actuator():
    from analog.backends.spice.pyspice import to_pyspice

    c = Circuit((FlowSource("src", "n", Profile.constant(Q)), Actuator("act", "n", CURVE)), {"n": P0})
    text = str(to_pyspice(c))
    assert "Eact act__p 0 n 0 1" in text and "Bact__v act__v 0 V = " in text


def test_render_writes_a_piecewise_as_nested_ternaries():
    p = sp.Symbol("p", real=True)
    e = sp.Piecewise((1 + p, p < 2), (3 * p, p <= 5), (7, True))
    # ngspice's ternary nests to the right and binds loosest: no parentheses needed
    assert render(e, {p: "V(n)"}) == "V(n) < 2 ? 1 + V(n) : V(n) <= 5 ? 3*V(n) : 7"
    with pytest.raises(UnsupportedExpression, match="otherwise"):
        render(sp.Piecewise((p, p < 2)), {p: "V(n)"})
    with pytest.raises(UnsupportedExpression, match="condition"):
        render(sp.Piecewise((p, (p < 2) & (p > 0)), (0, True)), {p: "V(n)"})
