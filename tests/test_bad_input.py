"""Bad input gets a clear error and loses nothing: every flag, field and parameter is checked
where it enters; the message names the field, the value and what is allowed; a user error
exits with status 2 and no traceback. Property-based: hypothesis feeds malformed and extreme
values."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import fields

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from analog.cli.main import main
from analog.model.params import INITIAL, P_ATM_KPA, PRESETS, ParameterError, ValveParams, preset
from analog.backends.settings import SCIPY_METHODS, SPICE_METHODS, ScipySettings, SpiceSettings
from analog.studies.sweep import SingleValveCase, parse_axis

#: Few examples per property: each CLI example builds a netlist (sympy rendering, ~10 ms).
#: No "explain" phase: it imports modules that warn, and warnings are errors here.
FEW = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
    phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink],
)

#: Anything a user or a file could hand over in place of a number.
ANY_VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, -0.0, 1e-320, 1e308, -1e308, True, False, None, "1", "", "nan", [1.0], {}]),
    st.text(max_size=12),
)
#: Text in place of a number on the command line: numbers, words, control characters.
NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(
        [
            "nan",
            "inf",
            "-inf",
            "1e400",
            "-1e400",
            "",
            " ",
            "0",
            "-0",
            "-1",
            "2",
            "1e-320",
            "1,5",
            "0x10",
            "1\n.control",
            "4; shell ls",
            "1e308",
            "-1e308",
        ]
    ),
    st.text(max_size=10),
)

#: Command-line flag -> the field its message must name (argparse names the flag itself).
NUMERIC_FLAGS = {
    "--qin": "q_in_slpm",
    "--damping": "damping",
    "--rho": "rho",
    "--c0": "c0",
    "--duration": "duration",
    "--dp0": "dp0_kpa",
    "--x0": "x0_mm",
    "--reltol": "reltol",
    "--tstep": "tstep_s",
    "--tmax": "tmax_s",
    "--rtol": "rtol",
    "--atol": "atol",
}
#: What each flag allows (the documented ranges): an accepted value must lie inside.
ALLOWED = {
    "--qin": lambda v: v >= 0,
    "--damping": lambda v: v > 0,
    "--rho": lambda v: 0 <= v <= 1,
    "--c0": lambda v: v > 0,
    "--duration": lambda v: v > 0,
    "--dp0": lambda v: v >= -P_ATM_KPA,
    "--x0": lambda v: INITIAL.travel_mm[0] <= v <= INITIAL.travel_mm[1],
    "--reltol": lambda v: 0 < v < 1,
    "--tstep": lambda v: v > 0,
    "--tmax": lambda v: v > 0,
    "--rtol": lambda v: 0 < v < 1,
    "--atol": lambda v: v > 0,
}
VALVE_FIELDS = [f.name for f in fields(ValveParams)]


def _assert_names(message: str, *names: str) -> None:
    assert any(n in message for n in names), f"message does not name {names}: {message!r}"


def _check_value_named(message: str, name: str, value) -> None:
    """A single-field message ("name: ... got X") shows the value that was refused; a rule
    between fields ("a and b: ...") names them all instead."""
    if not message.startswith(f"{name}:") or "got" not in message:
        return
    shown = message.rsplit("got", 1)[1]
    candidates = {repr(value), str(value)}
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        candidates.add(repr(float(value)))
    assert any(c in shown for c in candidates), f"{message!r} does not show {value!r}"


@FEW
@given(name=st.sampled_from(VALVE_FIELDS), value=ANY_VALUE, model=st.sampled_from(sorted(PRESETS)))
def test_valve_fields_are_accepted_finite_or_refused_by_name(name, value, model):
    try:
        valve = preset(model, **{name: value})
    except ParameterError as exc:
        _assert_names(str(exc), name)
        _check_value_named(str(exc), name, value)
        return
    for f in fields(valve):
        v = getattr(valve, f.name)
        assert v is None or (isinstance(v, float) and math.isfinite(v)), (f.name, v)


@FEW
@given(
    name=st.sampled_from(["reltol", "abstol", "vntol", "chgtol", "tstep_s", "tmax_s", "method", "maxord"]),
    value=st.one_of(ANY_VALUE, st.sampled_from(SPICE_METHODS)),
)
def test_spice_settings_refuse_by_name(name, value):
    try:
        s = SpiceSettings(**{name: value})
    except ParameterError as exc:
        _assert_names(str(exc), name)
        _check_value_named(str(exc), name, value)
        return
    assert s.method in SPICE_METHODS and s.maxord in range(1, 7) and 0 < s.reltol < 1
    assert all(math.isfinite(getattr(s, n)) and getattr(s, n) > 0 for n in ("abstol", "vntol", "chgtol", "tstep_s"))


@FEW
@given(
    name=st.sampled_from(["method", "rtol", "atol", "max_step_s"]),
    value=st.one_of(ANY_VALUE, st.sampled_from(SCIPY_METHODS)),
)
def test_scipy_settings_refuse_by_name(name, value):
    try:
        s = ScipySettings(**{name: value})
    except ParameterError as exc:
        _assert_names(str(exc), name)
        _check_value_named(str(exc), name, value)
        return
    assert s.method in SCIPY_METHODS and 0 < s.rtol < 1 and s.atol > 0


@FEW
@given(flag=st.sampled_from(sorted(NUMERIC_FLAGS)), text=NUMBER_TEXT)
def test_cli_numeric_flags_exit_2_naming_the_flag(flag, text, capsys):
    try:
        rc = main(["netlist", f"{flag}={text}"])
    except SystemExit as exc:  # argparse: usage error
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc in (0, 2)
    if rc == 0:
        assert out.rstrip().endswith(".end") and err == ""
        value = float(text)  # accepted: it was a finite number, in range
        assert math.isfinite(value) and ALLOWED[flag](value), (flag, text)
    else:
        assert "Traceback" not in err and "error:" in err
        _assert_names(err, flag, NUMERIC_FLAGS[flag])


@FEW
@given(name=st.one_of(st.sampled_from(VALVE_FIELDS), st.text(max_size=12)), text=NUMBER_TEXT)
def test_cli_set_refuses_unknown_names_and_bad_values(name, text, capsys):
    try:
        rc = main(["netlist", "--model", "modified", f"--set={name}={text}"])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc in (0, 2)
    if rc == 0:
        assert name.strip() in VALVE_FIELDS and out.rstrip().endswith(".end")
    else:
        assert "Traceback" not in err and "error:" in err
        _assert_names(err, "--set", repr(name.strip()), name.strip() or "--set")


@FEW
@given(text=st.one_of(st.text(max_size=24), st.from_regex(r"\A[a-z_]{1,8}=[-0-9.e:,a-z]{0,14}\Z")))
def test_grid_specs_parse_to_finite_values_or_name_the_axis(text):
    try:
        name, values = parse_axis(text)
    except ParameterError as exc:
        assert str(exc).startswith("grid")
        return
    assert values and all(isinstance(v, float) and math.isfinite(v) for v in values)
    assert name == text.partition("=")[0].strip()


@pytest.mark.parametrize(
    "field, value, named, words",
    [
        ("model", "initiall", "model", "unknown preset"),
        ("start", "open", "start", "'closed' or 'equilibrium'"),
        ("backend", "ngspice", "backend", "expected one of"),
        ("duration_s", -1.0, "duration_s", "must be > 0"),
        ("duration_s", float("inf"), "duration_s", "finite"),
        ("q_in_slpm", -4.0, "q_in_slpm", ">= 0"),
        ("c0", 0.0, "c0", "> 0"),
        ("dp0_kpa", float("nan"), "dp0_kpa", "finite"),
        ("overrides", (("dampin", 1.0),), "dampin", "unknown valve parameter"),
    ],
)
def test_sweep_case_fields_are_checked_where_they_enter(field, value, named, words):
    with pytest.raises(ParameterError, match=words) as info:
        SingleValveCase(**{field: value})
    _assert_names(str(info.value), named)


USER_ERRORS = [
    (["simulate", "--qin", "four"], "--qin"),
    (["simulate", "--duration=-1", "--backend", "scipy"], "--duration"),
    (["netlist", "--duration=0"], "--duration"),
    (["simulate", "--set", "psi=3", "--backend", "scipy", "--duration", "1"], "psi"),
    (["netlist", "--model", "modified", "--set", "h0_mm=1"], "h0_mm"),
    (["sweep", "--grid", "damping=1:10:0"], "--grid"),
    (["sweep", "--grid", "damping=1,2", "--workers", "0"], "--workers"),
    (["sweep", "--grid", "damping=1,2", "--timeout", "-3"], "--timeout"),
    (["sweep", "--grid", "damping=1,2", "--scheduler", "localhost; rm -rf /"], "scheduler"),
    (["sweep", "--grid", "damping=-5,20"], "damping"),
    (["sweep", "--grid", "damping=5", "--grid", "b=6"], "given twice"),
]


@pytest.mark.parametrize("argv, names", USER_ERRORS)
def test_user_errors_exit_2_naming_the_field(argv, names, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == 2 and out == "" and "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert "error:" in last and names in last, last


@pytest.mark.parametrize("argv, names", [USER_ERRORS[0], USER_ERRORS[4], USER_ERRORS[-2]])
def test_the_console_script_exits_2_without_traceback(argv, names):
    proc = subprocess.run([sys.executable, "-m", "analog.cli.main", *argv], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr, proc.stderr
    assert names in proc.stderr.strip().splitlines()[-1]


def test_set_damping_is_not_silently_replaced_by_the_default(capsys):
    assert main(["netlist", "--set", "damping=5"]) == 0
    assert "bdamp=5 " in capsys.readouterr().out


def test_out_that_is_a_file_is_refused_and_left_alone(tmp_path, capsys):
    victim = tmp_path / "results.txt"
    victim.write_text("precious\n")
    for argv in (
        ["simulate", "--backend", "scipy", "--duration", "1", "--out", str(victim)],
        ["sweep", "--grid", "damping=20", "--out", str(victim)],
    ):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2 and "--out" in capsys.readouterr().err
    assert victim.read_text() == "precious\n"


@pytest.mark.parametrize(
    "argv, field",
    [
        (["analyze", "modes", "--qmin", "10", "--qmax", "5"], "qmin/qmax"),
        (["analyze", "modes", "--n", "1"], "n:"),
        (["analyze", "bifurcation", "--n", "0"], "n:"),
        (["analyze", "bifurcation", "--from", "100", "--to", "10"], "from/to"),
        (["analyze", "inflow", "--qmin", "10", "--qmax", "5"], "qmin/qmax"),
        (["analyze", "inflow", "--n", "1"], "n:"),
    ],
)
def test_reversed_or_empty_ranges_are_refused(argv, field, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0]


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and "softvalve-analog" in capsys.readouterr().out


def test_an_argparse_error_is_one_line():
    proc = subprocess.run(
        [sys.executable, "-m", "analog.cli.main", "simulate", "--qin=-4"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "analog simulate: error: argument --qin: must be >= 0, got '-4' (see analog simulate --help)"
    ]


def test_a_parameter_given_twice_is_refused(capsys):
    assert main(["simulate", "--set", "damping=5", "--damping", "50", "--duration", "1"]) == 2
    assert "--damping and --set damping=...: the same parameter twice" in capsys.readouterr().err


def test_an_absurd_ngspice_run_is_refused_with_its_size(capsys):
    assert main(["simulate", "--duration", "1e9", "--backend", "spice"]) == 2
    err = capsys.readouterr().err
    assert "at least 1e+12 time points" in err and "GB of saved vectors" in err


def test_a_circuit_parameter_name_without_its_element_is_refused_with_an_example():
    # the message's example names the circuit's first valve (it once called the valves property)
    from analog.circuit.parameters import split_name
    from analog.scenes.scene import load_scene

    circuit = load_scene("pinch-damping").circuit
    valve = circuit.valves[0].name
    with pytest.raises(ParameterError, match=rf"param: expected ELEMENT__FIELD \(e\.g\. {valve}__damping\)"):
        split_name(circuit, "damping")
