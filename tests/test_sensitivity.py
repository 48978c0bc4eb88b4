"""``analog analyze sensitivity`` and ``analysis.sensitivity``: the rounding
interval of the printed constants, derivatives with a known analytic value, the claim
about psi_cusp and b_min over the k_s x k_R box, the global indices of b_min against its
one-at-a-time spans, and bad input. Boxes of one to three parameters and few or no global
samples keep each test to seconds."""

from __future__ import annotations

import json
import math

import pytest

from analog.analysis.sensitivity import make_ranges, parse_param, sensitivity
from analog.cli.main import main
from analog.model.params import C0_DEFAULT, PRESETS, ParameterError, ValveSystem, preset
from analog.model.printed import TABLES, printed_interval, rounding_interval, shortest_digits


@pytest.mark.parametrize(
    "text, lo, hi",
    [
        ("2.9e7", 2.85e7, 2.95e7),
        ("3.6e8", 3.55e8, 3.65e8),
        ("3.0e7", 2.95e7, 3.05e7),  # Table 2: "3.0", two figures
        ("4.5", 4.45, 4.55),
        ("0.06", 0.055, 0.065),
        ("-3.9", -3.95, -3.85),
        ("1", 0.5, 1.5),
        ("10", 9.5, 10.5),
    ],
)
def test_rounding_interval_is_half_a_unit_of_the_last_printed_digit(text, lo, hi):
    got = rounding_interval(text)
    assert got == pytest.approx((lo, hi), rel=1e-15)


def test_unprinted_values_round_at_the_shortest_repr():
    assert shortest_digits(2.9e7) == "2.9E+7"
    assert shortest_digits(12.0) == "12"
    assert shortest_digits(20.0) == "2E+1"  # trailing zeros of an integer are not significant
    assert shortest_digits(1.25) == "1.25"
    lo, hi, source = printed_interval("initial", "k_s", 3.0e7)  # overridden: not Table 1's value
    assert (lo, hi) == (2.5e7, 3.5e7) and "not printed" in source
    assert printed_interval("initial", "damping", 20.0)[:2] == (15.0, 25.0)


@pytest.mark.parametrize("model", sorted(TABLES))
def test_the_tables_as_printed_are_the_presets(model):
    for name, text in TABLES[model].items():
        if name == "A_v":
            assert float(text) == pytest.approx(PRESETS[model].area_mm2, abs=0.05)
            continue
        value = C0_DEFAULT if name == "c0" else getattr(PRESETS[model], name)
        assert float(text) == value, name
        lo, hi, source = printed_interval(model, name, value)
        assert lo < value < hi and "prints" in source


def test_b0_takes_the_interval_of_the_printed_area():
    lo, hi, source = printed_interval("initial", "b0_mm", 12.0)
    assert math.pi * lo**2 == pytest.approx(452.35) and math.pi * hi**2 == pytest.approx(452.45)
    assert "A_v" in source


def _box(system, model, *names):
    return make_ranges(system, model, [parse_param(n) for n in names])


def test_b_min_is_proportional_to_c0():
    """Eq. 35: b_min = -(2 A_v C0 / c_v) p_S' sqrt(p_S) at an x_eq that Eq. 19 fixes without C0:
    d ln b_min / d ln C0 = 1 exactly, and the one-at-a-time span is b_min (C0_hi - C0_lo)/C0."""
    s = ValveSystem(preset("initial"), 15.0)
    res = sensitivity(s, "b_min", _box(s, "initial", "c0"), samples=0)
    e = res.effects[0]
    assert e.elasticity == pytest.approx(1.0, abs=1e-9)
    assert e.span == pytest.approx(res.nominal_value * 0.01 / 0.06, rel=1e-9)
    assert e.derivative_error < 1e-6 * abs(e.derivative)


def test_q_reg_minus_is_linear_in_c_i_and_rho():
    """Eq. 38: Q-_reg = rho c_i sqrt(p_S(x_open)): elasticity 1 in c_i and in rho, 0 in psi."""
    s = ValveSystem(preset("modified", rho=0.5), 4.0)
    res = sensitivity(s, "q_reg_minus", _box(s, "modified", "c_i", "rho=0.4:0.6", "psi"), samples=0)
    el = {e.name: e.elasticity for e in res.effects}
    assert el["c_i"] == pytest.approx(1.0, abs=1e-9)
    assert el["rho"] == pytest.approx(1.0, abs=1e-9)
    assert el["psi_per_mm"] == pytest.approx(0.0, abs=1e-12)


def test_period_scales_with_c0_and_b_together():
    """Eqs. 14-15: C0 -> l C0 with b -> l b only slows time by l, so T(l C0, l b) = l T and the
    elasticities of the period in C0 and in b sum to 1 (the analysis's own cycle, no transient)."""
    s = ValveSystem(preset("modified"), 15.0)
    res = sensitivity(s, "period", _box(s, "modified", "c0", "b=19:21"), samples=0)
    el = {e.name: e.elasticity for e in res.effects}
    assert el["c0"] + el["damping"] == pytest.approx(1.0, abs=1e-3)
    assert res.nominal_value == pytest.approx(0.4946, abs=1e-4)


def test_issue_claim_psi_cusp_is_ill_conditioned_b_min_is_not():
    """Over Table 1's k_s x k_R box (+-0.05e7, +-0.05e8) psi_cusp spans about
    0.27-0.74 /mm with Table 1's c_i, s_inf, while b_min moves only 1202-1279 N s/mm.
    Measured: 0.2692..0.7429 /mm and 1201.8..1278.8 N s/mm, both at corners. psi_cusp depends
    on k_R/k_s only (scaling p_S scales Q_eq and moves no fold), with elasticity -+14.4;
    b_min's are 0.84 and 1.19. The box's smallest psi_cusp, 0.269, stays above the paper's 0.22."""
    s = ValveSystem(preset("initial"), 15.0)
    box = _box(s, "initial", "k_s", "k_r")
    cusp = sensitivity(s, "psi_cusp", box, samples=0)
    assert (cusp.minimum, cusp.maximum) == pytest.approx((0.2692, 0.7429), abs=5e-4)
    assert cusp.at_minimum == {"k_s": 2.95e7, "k_r": 3.55e8}
    el = {e.name: e.elasticity for e in cusp.effects}
    assert el["k_s"] == pytest.approx(-el["k_r"], rel=1e-3) and 14 < el["k_r"] < 15
    assert cusp.minimum > 0.22
    b = sensitivity(s, "b_min", box, samples=0)
    assert (b.minimum, b.maximum) == pytest.approx((1201.8, 1278.8), abs=0.1)
    assert b.nominal_value == pytest.approx(1240.0, abs=0.05)
    assert all(0.8 < e.elasticity < 1.2 for e in b.effects)


def test_global_indices_of_b_min_agree_with_its_one_at_a_time_spans():
    """Over Table 1's x_open x C0 x k_R box b_min's one-at-a-time spans are 542, 207 and 41
    N s/mm (x_open dominant), nearly additive: the Sobol' indices are shares in [0, 1] up to
    their intervals, S1 sums to about 1 (little interaction) and ST ranks the parameters as
    the spans do; Morris mu* (per full interval) is close to each span, and for C0, in which
    b_min is proportional (Eq. 35), within 10 % of it. Measured at N = 32, seeds 0-2: S1 sums
    0.90-1.05, ST 0.83-0.87, 0.13-0.15, 0.005; mu*(C0) 193-205 against a span of 206.7."""
    s = ValveSystem(preset("initial"), 15.0)
    res = sensitivity(s, "b_min", _box(s, "initial", "x_open", "c0", "k_r"), samples=32, seed=0)
    assert res.global_note == "" and res.n_saltelli == 32 * 5 and res.n_morris == 32 * 4
    eff = {e.name: e for e in res.effects}
    for e in res.effects:
        assert -e.s1_conf <= e.s1 <= 1 + e.s1_conf and -e.st_conf <= e.st <= 1 + e.st_conf, e
    assert sum(e.s1 for e in res.effects) <= 1.1
    assert res.dominant == res.dominant_total == res.dominant_morris == "x_open_mm"
    assert eff["x_open_mm"].st > eff["c0"].st > eff["k_r"].st
    assert eff["c0"].mu_star == pytest.approx(eff["c0"].span, rel=0.1)
    assert all(e.mu_star == pytest.approx(e.span, rel=0.2) for e in res.effects)


def test_cli_json_and_figure(capsys, tmp_path):
    rc = main(
        [
            "analyze",
            "sensitivity",
            "--output",
            "b_min",
            "--param",
            "k_s",
            "--param",
            "c0=0.055:0.065",
            "--samples",
            "4",
            "--json",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["model"] == "initial" and out["q_in_slpm"] == 15.0  # the paper's point for b_min
    assert out["dominant"] == "c0" and out["n_corners"] == 4
    assert out["n_base"] == 4 and out["n_saltelli"] == 4 * 4 and out["n_morris"] == 4 * 3  # N (d + 2), N (d + 1)
    assert out["dominant_morris"] == "c0"
    assert all(e["st"] is not None and e["mu_star"] is not None for e in out["effects"])
    assert {e["name"] for e in out["effects"]} == {"k_s", "c0"}
    assert "Richardson" in out["method"] and "Saltelli" in out["method"]
    assert (tmp_path / "sensitivity.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "sensitivity.json").read_text())["nominal_value"] == out["nominal_value"]


@pytest.mark.parametrize(
    "argv",
    [
        ["--output", "nonsense"],
        ["--param", "nonsense"],
        ["--param", "k_s=3e7:2e7"],
        ["--param", "k_s=abc"],
        ["--param", "rho"],  # 0 has no digits to round
        ["--param", "rho=0.5:1.5"],  # beyond rho's valid values
        ["--param", "k_s", "--param", "k_s"],
        ["--param", "k_s_soft"],  # the initial model leaves the soft spring unset
        ["--samples", "-1"],
        ["--samples", "6"],  # the Sobol' sequence's base must be a power of 2
        ["--seed", "-1"],
        ["--output", "b_min", "--rho", "1", "--qin", "1"],  # below Q-_reg (Eq. 38): no equilibrium to take b_min of
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv):
    try:
        rc = main(
            ["analyze", "sensitivity", "--param", "c_i", *argv]
            if "--param" not in argv
            else ["analyze", "sensitivity", *argv]
        )
    except SystemExit as exc:  # argparse's own errors
        rc = exc.code
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and "error" in err


def test_parse_param_refuses_bad_ranges():
    with pytest.raises(ParameterError, match="LO:HI"):
        parse_param("k_s=1e7")
    assert parse_param("b=10:30") == ("damping", 10.0, 30.0)
