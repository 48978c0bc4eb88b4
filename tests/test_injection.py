"""No netlist injection: text from a flag, a parameter, a sweep axis, a scene file or a
hand-written netlist never reaches ngspice unquoted. Names are checked against a strict pattern
and values must be numbers; a ``.control`` block with a ``shell`` line never runs.

The control experiment shows the hazard is real: ngspice runs the ``shell`` line of a
``.control`` block as soon as the netlist is loaded, so each test's "no marker file" can fail.
"""

from __future__ import annotations
from analog.backends.spice.netlist import circuit_netlist

import re
import shlex
import tomllib
from pathlib import Path

import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

from analog.cli.main import main
from analog.backends.spice.netlist import system_netlist
from analog.model.params import ParameterError, ValveSystem, preset
from analog.backends.settings import SpiceSettings
from analog.scenes.single_valve import start_state
from analog.backends.spice.runner import NgspiceSession, SpiceError
from analog.studies.sweep import SingleValveCase, check_grid, parse_axis

PROPERTY = settings(max_examples=40, deadline=None, phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink])


def payloads(marker: Path) -> list[str]:
    """Texts that would run ``touch marker`` if they reached a netlist."""
    cmd = f"shell touch {shlex.quote(str(marker))}"
    return [
        f"x\n.control\n{cmd}\n.endc",
        f"1\n.control\n{cmd}\n.endc\n",
        f"a .control {cmd}",
        f"\r.control\r{cmd}\r.endc",
        f"valve;{cmd}",
    ]


#: The lines a generated netlist may hold: comments, the element letters used (C, B, I, X),
#: these dot-commands, and a subcircuit's named constants (``.param kN={expression}``, the
#: constant subexpressions of its laws). Nothing else, in particular no .control, .exec or shell.
ALLOWED_LINE = re.compile(
    r"^(\*.*|[CBIXcbix]\w+ .*|\.(subckt|ends|options|tran|save|meas|end|include)\b.*|\.end"
    r"|\.param k\d+=\{[\w.+\-*/() ]+\})$"
)


@pytest.mark.spice
def test_control_experiment_ngspice_runs_shell_lines_on_load(tmp_path):
    marker = tmp_path / "control-marker"
    evil = f"* evil\nV1 a 0 1\nR1 a 0 1k\n.control\nshell touch {marker}\n.endc\n.tran 1m 10m\n.end\n"
    try:
        NgspiceSession.get()._load(evil)
    except SpiceError:
        pass
    finally:
        NgspiceSession.get()._clear()
    assert marker.exists(), "ngspice no longer runs .control on load: the tests below prove less"


@pytest.mark.parametrize("where", ["--set name", "--set value", "--qin", "--model", "--start", "--spice-method"])
def test_flags_carrying_control_lines_are_refused_and_nothing_runs(where, tmp_path, capsys):
    marker = tmp_path / "marker"
    for text in payloads(marker):
        argv = {
            "--set name": ["--set", f"{text}=1"],
            "--set value": ["--set", f"damping={text}"],
            "--qin": [f"--qin={text}"],
            "--model": ["--model", text],
            "--start": ["--start", text],
            "--spice-method": ["--spice-method", text],
        }[where]
        try:
            rc = main(["simulate", "--backend", "spice", "--duration", "1", *argv])
        except SystemExit as exc:
            rc = exc.code
        assert rc == 2, where
        assert "error:" in capsys.readouterr().err
    assert not marker.exists()


def test_python_api_refuses_text_where_numbers_and_names_belong(tmp_path):
    marker = tmp_path / "marker"
    for text in payloads(marker):
        with pytest.raises(ParameterError, match="damping: expected a number"):
            preset("initial", damping=text)
        with pytest.raises(ParameterError, match="unknown valve parameter"):
            preset("initial", **{text: 1.0})
        with pytest.raises(ParameterError, match="q_in_slpm"):
            ValveSystem(preset("initial"), text)
        with pytest.raises(ParameterError, match="reltol"):
            SpiceSettings(reltol=text)
        with pytest.raises(ParameterError, match="method"):
            SpiceSettings(method=text)
        with pytest.raises(ParameterError):
            SingleValveCase(model=text)
        with pytest.raises(ParameterError, match="grid"):
            check_grid(SingleValveCase(), {text: [1.0]})
        with pytest.raises(ParameterError, match="grid"):
            parse_axis(f"damping={text}")
    assert not marker.exists()


@PROPERTY
@given(data=st.data())
def test_every_netlist_line_is_generated_grammar(data):
    """Whatever valid numbers the parameters take, the netlist is only known line kinds and
    every parameter value in it is a number."""
    model = data.draw(st.sampled_from(["initial", "modified"]))
    positive = st.floats(min_value=1e-12, max_value=1e12, allow_nan=False)
    overrides = {
        "damping": data.draw(positive),
        "c_i": data.draw(positive),
        "k_s": data.draw(positive),
        "rho": data.draw(st.floats(min_value=0, max_value=1)),
        "sqrt_eps_kpa": data.draw(st.floats(1e-9, 1.0)),
    }
    system = ValveSystem(preset(model, **overrides), data.draw(st.floats(0, 1e5)))
    # any valid start: gauge pressures at or above a perfect vacuum (lower ones are refused)
    start = start_state(system, "closed", data.draw(st.floats(-101.325, 1e5)), None)
    text = system_netlist(system, start, data.draw(st.floats(1e-6, 1e4)), SpiceSettings())
    for line in text.splitlines():
        assert ALLOWED_LINE.match(line), line
        assert "control" not in line.lower() and "shell" not in line.lower()
    x_line = next(ln for ln in text.splitlines() if ln.lower().startswith("xvalve "))
    for assignment in x_line.split()[4:]:
        name, _, value = assignment.partition("=")
        assert re.fullmatch(r"[a-z_0-9]+", name) and float(value) == float(value), assignment


def _toml_string(text: str) -> str:
    """``text`` as a TOML basic string (escapes for quotes, backslashes and line breaks)."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\r", "\\r") + '"'


def _write_scene(path: Path, name="inj", element="valve", title="t", description="d", damping=20.0) -> Path:
    """A scene file: flow source, chamber, valve; every string quoted as TOML."""
    damping_text = _toml_string(damping) if isinstance(damping, str) else repr(damping)
    path.write_text(f"""
name = {_toml_string(name)}
title = {_toml_string(title)}
description = {_toml_string(description)}
duration_s = 1.0

[[elements]]
kind = "flow_source"
name = "qin"
node = "chamber"
q_slpm = 4.0

[[elements]]
kind = "chamber"
name = "c0"
node = "chamber"
c = 0.06

[[elements]]
kind = "valve"
name = {_toml_string(element)}
inlet = "chamber"
outlet = "atm"
model = "initial"
set = {{ damping = {damping_text} }}
""")
    return path


def test_scene_names_and_values_carrying_control_lines_are_refused(tmp_path):
    from analog.scenes.scene import load_scene

    marker = tmp_path / "marker"
    for i, text in enumerate(payloads(marker)):
        for key, named in (("name", "name"), ("element", "elements"), ("damping", "damping")):
            path = _write_scene(tmp_path / f"s{i}-{key}.toml", **{key: text})
            assert tomllib.loads(path.read_text())  # the file itself is valid TOML
            with pytest.raises(ParameterError) as info:
                load_scene(path)
            assert named in str(info.value), str(info.value)
    assert not marker.exists()


@pytest.mark.spice
def test_scene_free_text_never_reaches_the_netlist_and_the_run_executes_nothing(tmp_path):
    from analog.scenes.run import run_scene
    from analog.scenes.scene import load_scene

    marker = tmp_path / "marker"
    text = payloads(marker)[0]
    scene = load_scene(_write_scene(tmp_path / "free.toml", title=text, description=text))
    assert scene.title == text  # free text is kept as text (for plots), never as netlist
    netlist = circuit_netlist(scene.circuit, scene.duration_s, scene.settings_of("spice"), scene.saves)
    assert ".control" not in netlist and "shell" not in netlist
    result = run_scene(scene, ("spice",))["spice"]
    assert result.status == "ok"
    assert not marker.exists()


def test_hand_written_netlist_with_control_block_is_refused_before_ngspice(tmp_path):
    from analog.scenes.reader import scene_from_netlist

    marker = tmp_path / "marker"
    cir = tmp_path / "evil.cir"
    cir.write_text(
        f"* evil\nIin 0 chamber DC 4\nCchamber chamber 0 0.06\n"
        f".control\nshell touch {marker}\n.endc\n.tran 1m 1\n.end\n"
    )
    with pytest.raises(ParameterError, match="control"):
        scene_from_netlist(cir)
    assert not marker.exists()


def test_sweep_table_keeps_hostile_messages_as_data(tmp_path):
    """A message with commas, quotes and newlines stays one CSV cell (the table reads back)."""
    from analog.studies.sweep import csv_line, read_table

    columns = ["index", "status", "message"]
    hostile = 'bad, "quoted"\n.control\nshell touch x'
    (tmp_path / "t.csv").write_text(
        "index,status,message\n" + csv_line(columns, {"index": 0, "status": "failed", "message": hostile})
    )
    _, rows = read_table(tmp_path / "t.csv")
    assert len(rows) == 1 and rows[0]["message"] == hostile.replace("\n", " | ")


def test_scene_sweeps_refuse_hostile_scene_names_and_axes(tmp_path):
    from analog.studies.sweep import SceneCase

    marker = tmp_path / "marker"
    for text in payloads(marker):
        with pytest.raises(ParameterError, match="scene"):
            SceneCase(text)
        with pytest.raises(ParameterError, match="grid"):
            check_grid(SceneCase("original-valve"), {f"valve__{text}": [1.0]})
    assert not marker.exists()
