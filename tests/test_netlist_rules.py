"""The netlist reader's contract, "what plain ngspice would run", checked against ``ngspice -b``
on the same file: where a node starts (``.ic``, a device's ``ic=``, several capacitors on one
node), one ``.tran``, the deck's own ``.options``, the netlist ``--out`` writes (it runs in
``ngspice -b`` as it is and gives the user's ``.meas`` results), ``.print``, and the one-line
messages of what is refused."""

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from analog.backends.simulate import simulate
from analog.backends.spice.library import NETLIST_DIR
from analog.scenes.reader import NetlistError, number, read_netlist, scene_from_netlist

#: a ``.meas`` result line of ngspice's batch output: ``name = value [at= t]``
_MEAS = re.compile(r"^(\w+)\s+=\s+([-+0-9.eE]+)(?:\s+(?:at|from)=.*)?\s*$", re.M)
#: ngspice's default reltol (1e-3) on the RC node's 0.1 to 1 kPa at 2 ms, against scipy at rtol
#: 1e-8 and against itself on another time grid; the defects these tests catch are 0.7 to 10 kPa
START_KPA = 2e-3
#: the spice back end against ngspice -b on the same deck: the same settings, the same steps,
#: so they agree to the 7 significant digits ngspice prints a .meas with (the defect was
#: 0.04 kPa of 73 kPa, 5e-4)
SAME_RUN_REL = 1e-6


def ngspice_meas(path: Path) -> tuple[dict[str, float], str]:
    """The ``.meas`` results of ``ngspice -b`` on ``path`` as it is (no raw file), and its output."""
    proc = subprocess.run(["ngspice", "-b", path.name], cwd=path.parent, capture_output=True, text=True, timeout=120)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-2000:]
    return {k.lower(): float(v) for k, v in _MEAS.findall(proc.stdout)}, text


def deck(folder: Path, name: str, body: str, libs=()) -> Path:
    """``body`` as ``folder/name``, with the library files it includes beside it."""
    for lib in libs:
        shutil.copy(NETLIST_DIR / lib, folder / lib)
    path = folder / name
    path.write_text(body)
    return path


RC = "Iin 0 a DC 4\nRout a 0 2\n"


@pytest.mark.spice
@pytest.mark.parametrize(
    "caps",
    [
        "Ca a 0 0.06 ic=0\n.ic v(a)=10\n",  # the device's ic= takes precedence over .ic
        "Ca a 0 0.06 ic=0\nCb a 0 0.01 IC=5\n",  # two starts on one node: their charge is kept
        "Ca a 0 0.06 ic=0\nCb a 0 0.01\n.ic v(a)=5\n",  # .ic reaches the capacitor without ic=
        "Ca a 0 0.06\n.ic v(a)=10\n",
    ],
    ids=["ic-over-dot-ic", "two-ics", "dot-ic-for-the-other", "dot-ic"],
)
def test_a_node_starts_where_ngspice_starts_it(tmp_path, caps):
    path = deck(tmp_path, "start.cir", f"start\n{RC}{caps}.tran 1m 20m uic\n.meas tran pa FIND v(a) AT=2m\n.end\n")
    meas, _ = ngspice_meas(path)
    scene = scene_from_netlist(path)
    for backend in ("scipy", "spice"):
        r = simulate(scene.circuit, scene.duration_s, backend, scene.solver).raise_for_status()
        assert np.interp(2e-3, r.t_s, r.traces["p(a)"]) == pytest.approx(meas["pa"], abs=START_KPA), backend


def test_dot_ic_on_a_bellows_node_is_refused_as_ngspice_ignores_it(tmp_path):
    text = "t\n.include elements.lib\nIin 0 a DC 4\nXb a bellows c0=0.03 c1=0.0005\n.ic v(a)=5\n.tran 1m 1 uic\n.end\n"
    with pytest.raises(NetlistError, match=r"line 5: .*does not reach the bellows Xb.*p0") as info:
        read_netlist(text, "user.cir")
    assert "\n" not in str(info.value)


def test_a_second_tran_is_refused_naming_both_lines():
    text = f"t\n{RC}Ca a 0 0.06\n.tran 1m 20m uic\n.tran 1m 50m uic\n.end\n"
    with pytest.raises(NetlistError, match=r"line 6: a second \.tran \(the first on line 5\)") as info:
        read_netlist(text, "user.cir")
    assert "\n" not in str(info.value)


OSCILLATOR = """two valves, an orifice, numeric nodes and the deck's own reltol
.include valve.lib
.include elements.lib
Iin 0 1 DC 4
C1 1 0 0.06 ic=0
X1 1 out valve_initial bdamp=20
Cout out 0 0.004
Rout out 0 0.3
Xo 1 side orifice r=2
Cside side 0 0.01
Xv2 side valve_modified_vent
.ic v(side)=3
.options reltol=1e-4
.tran 1m 6 uic
.meas tran p1_max MAX v(1) from=3 to=6
.meas tran dp_min MIN par('v(1)-v(out)') from=3 to=6
.meas tran x1_end FIND v(x1.dome) AT=6
.meas tran side_avg AVG v(side) from=3 to=6
.end
"""


@pytest.mark.spice
def test_the_spice_back_end_runs_the_decks_own_options_and_out_carries_its_meas(tmp_path):
    """Options not in the deck are ngspice's defaults (not analog's), so the spice back end's
    peaks are ngspice's; the netlist ``--out`` writes runs in ``ngspice -b`` as it is and gives
    the deck's own ``.meas`` results (numeric node 1 written as n1, X1's dome as xx1.dome)."""
    from analog.cli.main import main

    path = deck(tmp_path, "osc.cir", OSCILLATOR, ["valve.lib", "elements.lib"])
    want, _ = ngspice_meas(path)
    assert set(want) == {"p1_max", "dp_min", "x1_end", "side_avg"}
    scene = scene_from_netlist(path)
    r = simulate(scene.circuit, scene.duration_s, "spice", scene.solver).raise_for_status()
    late = r.t_s >= 3.0
    assert r.traces["p(n1)"][late].max() == pytest.approx(want["p1_max"], rel=SAME_RUN_REL)
    assert main(["simulate", str(path), "--backend", "spice", "--out", str(tmp_path / "out")]) == 0
    got, text = ngspice_meas(tmp_path / "out" / "netlist.cir")
    assert set(got) == set(want), text[-2000:]
    for name, value in want.items():
        assert got[name] == pytest.approx(value, rel=SAME_RUN_REL, abs=1e-9), name


@pytest.mark.spice
def test_a_preset_replaces_the_decks_options(tmp_path, capsys):
    from analog.backends.presets import solver_preset
    from analog.cli.main import main
    from analog.scenes.reader import read_deck

    path = deck(tmp_path, "osc.cir", OSCILLATOR.replace("tran 1m 6", "tran 1m 1"), ["valve.lib", "elements.lib"])
    assert main(["simulate", str(path), "--backend", "spice", "--preset", "fast", "--out", str(tmp_path / "out")]) == 0
    written = read_deck((tmp_path / "out" / "netlist.cir").read_text(), "netlist.cir")
    assert written.spice == solver_preset("fast").settings["spice"]
    assert read_deck(path.read_text(), "osc.cir").spice.reltol == 1e-4


@pytest.mark.spice
def test_print_is_read_as_a_save_and_carried_to_the_written_netlist(tmp_path):
    from analog.cli.main import main

    path = deck(tmp_path, "rc.cir", f"rc\n{RC}Ca a 0 0.06\n.tran 1m 20m uic\n.print tran v(a)\n.end\n")
    scene = scene_from_netlist(path)
    assert "p(a)" in scene.saves
    assert main(["simulate", str(path), "--backend", "spice", "--out", str(tmp_path / "out")]) == 0
    _, text = ngspice_meas(tmp_path / "out" / "netlist.cir")
    assert re.search(r"^Index\s+time\s+v\(a\)", text, re.M), text[-2000:]
    with pytest.raises(NetlistError, match=r"line 5: \.print: node 'b' is not a node of the netlist"):
        read_netlist(f"rc\n{RC}Ca a 0 0.06\n.print tran v(b)\n.tran 1m 20m uic\n.end\n", "user.cir")


@pytest.mark.spice
def test_a_scenes_written_netlist_runs_in_plain_ngspice(tmp_path):
    from analog.cli.main import main

    scene = tmp_path / "one.toml"
    scene.write_text(
        'name = "one"\ntitle = "t"\ndescription = "d"\nduration_s = 2.0\n\n'
        '[[elements]]\nkind = "flow_source"\nname = "qin"\nnode = "chamber"\nq_slpm = 4.0\n\n'
        '[[elements]]\nkind = "chamber"\nname = "c0"\nnode = "chamber"\nc = 0.06\n\n'
        '[[elements]]\nkind = "valve"\nname = "valve"\ninlet = "chamber"\noutlet = "atm"\n'
        'model = "initial"\n'
    )
    assert main(["simulate", str(scene), "--backend", "spice", "--out", str(tmp_path / "out")]) == 0
    got, text = ngspice_meas(tmp_path / "out" / "netlist.cir")
    assert {"valve_w1_dp_max", "valve_w1_dp_min", "valve_w1_x_end"} <= set(got), text[-2000:]


@pytest.mark.parametrize(
    "line, words, absent",
    [
        ("Ca a 0 0.06", ["line 4: element name Ca", "first on line 3"], []),
        ("Bx a 0 I=V(a)", ["line 4: element 'Bx'", "behavioural source", "expression", "custom"], ["actuator"]),
        ("Ex b 0 a 0 1", ["line 4: element 'Ex'", "voltage-controlled", "actuator"], []),
        ("Rt a 0 1M", ["line 4: '1M'", "milli", "1meg"], []),
        ("Cb a 0 60M", ["line 4: '60M'", "milli", "60meg"], []),
    ],
)
def test_refusals_name_what_and_why_in_one_line(line, words, absent):
    text = f"t\nIin 0 a DC 4\nCa a 0 0.06\n{line}\n.tran 1m 1 uic\n.end\n"
    with pytest.raises(NetlistError) as info:
        read_netlist(text, "user.cir")
    message = str(info.value)
    assert "\n" not in message and all(w in message for w in words) and not any(w in message for w in absent), message


def test_lower_case_m_stays_milli():
    assert number("10m", "x") == pytest.approx(0.01) and number("2meg", "x") == 2e6
