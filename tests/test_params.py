"""Parameter sets: presets as printed in Tables 1 and 2, validation where they enter."""

import math

import pytest

from analog.model.params import INITIAL, MODIFIED, InitialState, ParameterError, ValveSystem, preset


def test_presets_match_tables_1_and_2():
    assert (INITIAL.b0_mm, INITIAL.h0_mm, INITIAL.k_s, INITIAL.k_r) == (12.0, 9.2, 2.9e7, 3.6e8)
    assert (INITIAL.x_open_mm, INITIAL.psi_per_mm, INITIAL.c_i, INITIAL.s_inf) == (1.0, 10.0, 4.5, 0.7)
    assert not INITIAL.piecewise
    assert (MODIFIED.k_s, MODIFIED.k_r, MODIFIED.k_s_soft, MODIFIED.k_r_soft) == (3.0e7, 3.7e8, 1.6e7, 2.2e8)
    assert (MODIFIED.x_open_mm, MODIFIED.x_shift_mm, MODIFIED.psi_per_mm) == (-3.9, 3.7, 1.1)
    assert (MODIFIED.c_i, MODIFIED.s_inf) == (3.9, 0.3)
    assert MODIFIED.piecewise
    # Table 1 prints A_v = 452.4 mm^2 for b0 = 12 mm.
    assert INITIAL.area_mm2 == pytest.approx(452.4, abs=0.05)


def test_every_field_can_be_overridden_and_is_validated_again():
    v = preset("modified", damping=1e4, rho=0.5, psi_per_mm=2.0)
    assert (v.damping, v.rho, v.psi_per_mm) == (1e4, 0.5, 2.0)
    assert v.k_s_soft == MODIFIED.k_s_soft  # untouched fields keep the preset's values


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("damping", 0.0, "damping: must be > 0"),
        ("damping", -3.0, "damping: must be > 0"),
        ("rho", 1.5, "rho: must be <= 1"),
        ("rho", -0.1, "rho: must be >= 0"),
        ("c_i", math.nan, "c_i: must be finite"),
        ("psi_per_mm", math.inf, "psi_per_mm: must be finite"),
        ("x_open_mm", -20.0, "x_open_mm: must lie above the rest position"),
        ("sqrt_eps_kpa", 5.0, "sqrt_eps_kpa: must be <= 1"),
        ("k_s", "big", "k_s: expected a number"),
    ],
)
def test_bad_values_name_the_field(field, value, words):
    with pytest.raises(ParameterError, match=words.replace("(", r"\(")):
        preset("initial", **{field: value})


def test_unknown_field_and_unknown_preset_are_refused():
    with pytest.raises(ParameterError, match="unknown valve parameter"):
        preset("initial", dampnig=3.0)
    with pytest.raises(ParameterError, match="unknown preset"):
        preset("final")


def test_soft_spring_needs_both_constants_and_shift_needs_soft_spring():
    with pytest.raises(ParameterError, match="give both"):
        preset("initial", k_s_soft=1e7)
    with pytest.raises(ParameterError, match="only the modified model"):
        preset("initial", x_shift_mm=1.0)


def test_system_and_start_validation():
    with pytest.raises(ParameterError, match="q_in_slpm: must be >= 0"):
        ValveSystem(INITIAL, -1.0)
    with pytest.raises(ParameterError, match="c0: must be > 0"):
        ValveSystem(INITIAL, 1.0, 0.0)
    with pytest.raises(ParameterError, match="dp0_kpa: must be finite"):
        InitialState(math.nan, 0.0)
    assert InitialState.closed(MODIFIED) == InitialState(0.0, -9.2)


def test_every_parameter_has_a_symbol_a_unit_and_a_meaning(capsys):
    from dataclasses import fields

    from analog.cli.main import main
    from analog.model.params import ValveParams

    assert set(ValveParams.DESCRIPTIONS) == {f.name for f in fields(ValveParams)}
    assert all(all(part for part in d) for d in ValveParams.DESCRIPTIONS.values())
    assert main(["params"]) == 0
    out = capsys.readouterr().out
    assert "psi_per_mm    psi       1/mm" in out and "x_open_mm" in out
