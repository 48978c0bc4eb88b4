"""Hand-written netlists read back into circuits: the subset, the refusals, the round trip, and
the example netlist run in plain ``ngspice -b`` against the scipy back end."""

import re
import shutil
import subprocess
from analog.backends.spice.netlist import circuit_netlist

import pytest

from analog.backends.simulate import simulate
from analog.circuit import Circuit
from analog.circuit.elements import Bellows, Chamber, FlowSource, Orifice, Pinch, Tube, Valve
from analog.scenes.reader import NetlistError, number, read_netlist
from analog.scenes.scene import load_scene
from analog.backends.spice.library import NETLIST_DIR
from analog.model.params import preset

EXAMPLE = NETLIST_DIR / "example-circuit.cir"
LIBS = ["valve.lib", "elements.lib"]
#: ngspice -b (the user's own text) against the scipy back end on the parsed circuit: peaks of
#: a relaxation oscillation sampled on different time points, 0.5 kPa of a 70 kPa swing.
PEAK_KPA = 0.5
#: the dome position at the end of an oscillating run: both back ends agree in phase to a few
#: ms over 30 s (the periods agree to 1e-4), the dome moves about 5 mm/s at that point.
X_FINAL_MM = 0.1


def test_example_netlist_is_read_into_its_elements():
    circuit, duration, settings = read_netlist(EXAMPLE.read_text(), EXAMPLE.name)
    kinds = {e.name: type(e) for e in circuit.elements}
    assert kinds == {
        "qin": FlowSource,
        "c0": Chamber,
        "hose": Tube,
        "act": Bellows,
        "valve": Valve,
        "tube": Chamber,
        "rtube": Tube,
    }
    assert duration == 30.0 and settings.tmax_s == 1e-3 and settings.method == "gear"
    valve = circuit.element("valve")
    assert valve.valve == preset("initial", damping=20.0) and valve.x0_mm == -9.2
    assert circuit.element("act").c1 == 0.0005
    assert circuit.element("qin").q_slpm.points == ((0.0, 0.0), (2.0, 4.0), (30.0, 4.0))


@pytest.mark.parametrize(
    "line, message",
    [
        (".control", "line 3: .control is not in the subset"),
        ("Bx a 0 I=V(a)", "line 3: element 'Bx' is not in the subset"),
        (".param r=1", "line 3: .param"),
        ("Rt a 0 {r}", "line 3: '{r}' is not a number"),
        ("C1 a b 0.1", "line 3: a chamber is C<name> <node> 0"),
        (".include /etc/passwd", "line 3: only .include valve.lib"),
        ("Xv a 0 valve_initial evil=1", "line 3: valve_initial has no parameter"),
        ("Xv a 0 mysub", "line 3: Xv uses no subcircuit"),
        ("I1 a 0 DC 1", "line 3: a flow source is I<name> 0 <node>"),
    ],
)
def test_lines_outside_the_subset_are_refused_by_line(line, message):
    text = f"* title\nCa a 0 0.06\n{line}\n.tran 1m 1 0 1m uic\n.end\n"
    with pytest.raises(NetlistError, match=re.escape(message)):
        read_netlist(text, "user.cir")


def test_spice_numbers():
    assert number("10m", "x") == pytest.approx(0.01)
    assert number("1meg", "x") == 1e6
    assert number("2.5e-3", "x") == 2.5e-3
    with pytest.raises(NetlistError):
        number("1+1", "x")


def _plain(e):
    """A linear bellows is written as a plain capacitor, so it reads back as a chamber."""
    return Chamber(e.name, e.node, e.c0) if isinstance(e, Bellows) and e.c1 == 0 else e


def test_generated_netlists_read_back_to_the_same_circuit():
    """Every element kind (and every built-in scene) written by the circuit layer reads back
    to equal elements: the reader and the writer speak the same subset."""
    scenes = [load_scene(n) for n in ("pinch-damping", "original-valve", "pinch-tube", "sequencer")]
    extra = Circuit(
        (
            FlowSource("q", "a", scenes[0].circuit.element("qin").q_slpm),
            Chamber("ca", "a", 0.05),
            Orifice("o1", "a", "b", 0.5),
            Chamber("cb", "b", 0.02),
            Tube("t1", "b", "atm", 2.0),
        )
    )
    for circuit, duration in [(s.circuit, s.duration_s) for s in scenes] + [(extra, 3.0)]:
        back, d, _ = read_netlist(circuit_netlist(circuit, duration, include=LIBS), "generated")
        assert d == duration
        assert {e.name: _plain(e) for e in back.elements} == {e.name: _plain(e) for e in circuit.elements}
        p0 = {n: back.p0(n) for n in back.nodes}
        assert p0 == {n: circuit.p0(n) for n in circuit.nodes}


def test_pinch_and_scheduled_valve_controls_are_recognised():
    pinch = load_scene("pinch-tube").circuit.element("pinch")
    back, _, _ = read_netlist(circuit_netlist(load_scene("pinch-tube").circuit, 35.0, include=LIBS), "generated")
    assert isinstance(back.element("pinch"), Pinch)
    assert back.element("pinch").r_schedule == pinch.r_schedule


@pytest.mark.spice
def test_example_runs_in_plain_ngspice_and_agrees_with_scipy(tmp_path):
    """The hand-written netlist as the user wrote it, in ``ngspice -b`` (its .meas lines),
    against the scipy back end on the circuit read from it."""
    ngspice = shutil.which("ngspice")
    assert ngspice, "ngspice must be installed for this test"
    out = subprocess.run([ngspice, "-b", str(EXAMPLE)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    meas = dict(re.findall(r"^(\w+)\s+=\s+([-+0-9.e]+)", out.stdout, re.M))
    assert {"p_chamber_max_kpa", "p_chamber_min_kpa", "dp_valve_min_kpa", "x_final_mm"} <= set(meas), out.stdout[-2000:]
    circuit, duration, settings = read_netlist(EXAMPLE.read_text(), EXAMPLE.name)
    r = simulate(circuit, duration, "scipy").raise_for_status()
    late = r.t_s >= 15.0
    assert r.traces["p(chamber)"][late].max() == pytest.approx(float(meas["p_chamber_max_kpa"]), abs=PEAK_KPA)
    assert r.traces["p(chamber)"][late].min() == pytest.approx(float(meas["p_chamber_min_kpa"]), abs=PEAK_KPA)
    # the valve's Delta p, as analog names it (dp_min_kpa of the valve), is the same quantity
    from analog.results.metrics import compute_metrics

    m = compute_metrics(r.valve("valve"), circuit.element("valve").valve, 15.0, 30.0)
    assert m.dp_min_kpa == pytest.approx(float(meas["dp_valve_min_kpa"]), abs=PEAK_KPA)
    assert r.traces["x(valve)"][-1] == pytest.approx(float(meas["x_final_mm"]), abs=X_FINAL_MM)


@pytest.mark.spice
def test_cli_runs_a_hand_written_netlist_in_both_back_ends(capsys):
    from analog.cli.main import main

    assert main(["simulate", str(EXAMPLE), "--backend", "both"]) == 0
    out = capsys.readouterr().out
    rows = [ln.split() for ln in out.splitlines() if ln.strip().startswith(("spice ", "scipy "))]
    assert [r[0] for r in rows] == ["spice", "scipy"] and all(r[5] == "oscillation" for r in rows)


@pytest.mark.parametrize(
    "old, new, message",
    [
        (" uic", "", "without uic"),
        ("0.06", "0.06F", "F means femto"),
    ],
)
def test_the_reader_refuses_what_ngspice_reads_otherwise(tmp_path, old, new, message):
    text = EXAMPLE.read_text()
    line = next(ln for ln in text.splitlines() if old in ln)
    with pytest.raises(NetlistError, match=message):
        read_netlist(text.replace(line, line.replace(old, new, 1), 1), "edited")


def test_an_include_that_ngspice_would_not_find_is_refused(tmp_path):
    from analog.scenes.reader import scene_from_netlist

    path = tmp_path / "elsewhere.cir"
    path.write_text(EXAMPLE.read_text())  # its .include valve.lib is relative: not there
    with pytest.raises(NetlistError, match="ngspice would not find valve.lib"):
        scene_from_netlist(path)


def test_a_field_name_in_place_of_the_subcircuit_parameter_is_named():
    text = EXAMPLE.read_text().replace("bdamp=20", "psi_per_mm=3", 1)
    with pytest.raises(NetlistError, match="the subcircuit parameter is psi"):
        read_netlist(text, "edited")


def test_inline_library_subcircuits_and_pyspice_options_are_read():
    """A deck that carries the library's subcircuits inline (as PySpice decks do) and PySpice's
    ``.options TEMP = 27C`` reads as the same circuit as one that includes the library."""
    from analog.backends.spice.library import library_subcircuits

    circuit = load_scene("sequencer").circuit
    included = circuit_netlist(circuit, 5.0, include=LIBS)
    inline = included.replace(
        ".include valve.lib\n.include elements.lib\n",
        "\n".join(library_subcircuits().values()) + "\n.options TEMP = 27C\n",
    )
    assert read_netlist(inline, "inline") == read_netlist(included, "included")
    edited = inline.replace("Cdome dome 0 1 ic={x0}", "Cdome dome 0 2 ic={x0}", 1)
    with pytest.raises(NetlistError, match="differs from the library's"):
        read_netlist(edited, "edited")


def _one_of_each_kind():
    """A small circuit for every kind of ``KINDS`` (a new kind must add one here): the element
    between node n (fed, with a chamber) and m (a chamber) or the atmosphere."""
    from analog.circuit import Actuator, CheckValve, Custom, Leak, PressureSource, Profile, RoundOrifice, RoundTube

    ramp = Profile(((0.0, 1.0), (0.5, 3.0), (1.0, 3.0)))
    one = {
        "actuator": Actuator("act", "m", ((0.0, 20.0), (10.0, 25.0), (20.0, 40.0))),
        "bellows": Bellows("bel", "m", 0.05, 0.001),
        "chamber": Chamber("ch", "m", 0.03),
        "check_valve": CheckValve("cv", "n", "m", 3.0, 0.5, law="orifice"),
        "custom": Custom("cu", "n", "m", "k * sign(dp) * abs(dp)**1.5 + pa / (1 + pb**2)", {"k": 0.02}),
        "flow_source": FlowSource("q2", "m", ramp),
        "leak": Leak("lk", "m", 0.1),
        "orifice": Orifice("o", "n", "m", 0.5, gas="choked", critical_ratio=0.4),
        "pinch": Pinch("pi", "n", "m", ramp, law="orifice"),
        "pressure_source": PressureSource("ps", "m", ramp),
        "round_orifice": RoundOrifice("ro", "n", "m", 1.0, loss_k=2.5, temperature_c=30.0),
        "round_tube": RoundTube("rt", "n", "m", 2.0, 500.0, volume=True, minor_losses=True),
        "tube": Tube("t", "n", "m", 2.0, 0.01),
        "valve": Valve("v", "n", "m", preset("initial"), x0_mm=-0.5, damping=ramp),
    }
    assert sorted(one) == sorted(KINDS_), "every kind needs its example here"
    out = {}
    for kind, e in one.items():
        base = [FlowSource("q", "n", Profile.constant(2.0)), Chamber("cn", "n", 0.06)]
        if kind not in ("pressure_source", "chamber", "bellows", "actuator"):
            base.append(Chamber("cm", "m", 0.02))
        if kind in ("pressure_source", "flow_source", "chamber", "bellows", "actuator", "leak"):
            base.append(Tube("link", "n", "m", 1.0))
        out[kind] = Circuit(tuple(base) + (e,), {"n": 4.0, "m": 0.0 if kind == "pressure_source" else 2.0})
    return out


from analog.circuit.elements import KINDS as KINDS_  # noqa: E402


@pytest.mark.parametrize("kind", sorted(KINDS_))
def test_every_kind_written_to_a_netlist_reads_back_to_the_same_circuit(kind):
    """One declaration of each field serves the writer and the reader: a kind with its own
    SPICE form reads back from it, any other from its '* analog element' line. The actuator
    alone is refused: its curve is in the netlist only as rendered polynomials."""
    circuit = _one_of_each_kind()[kind]
    text = circuit_netlist(circuit, 1.0)
    if kind == "actuator":
        with pytest.raises(NetlistError, match="cannot be read back"):
            read_netlist(text, "written")
        return
    back, duration, _ = read_netlist(text, "written")
    assert duration == 1.0
    assert {e.name: e for e in back.elements} == {e.name: e for e in circuit.elements}
    assert {n: back.p0(n) for n in back.nodes} == {n: circuit.p0(n) for n in circuit.nodes}
    # and the circuit read back writes the same netlist (but its title)
    assert circuit_netlist(back, 1.0).splitlines()[1:] == text.splitlines()[1:]


@pytest.mark.parametrize(
    "edit",
    [
        lambda t: t.replace("Bcu_0 n m I = ", "Bcu_0 n m I = 2*", 1),  # the law changed
        lambda t: t.replace("params.k=0.02", "params.k=0.03", 1),  # the field changed
        lambda t: t.replace("Bcu_0 n m", "Bcu_0 n 0", 1),  # a node changed
    ],
)
def test_an_annotated_element_whose_lines_were_edited_is_refused_in_one_line(edit):
    text = circuit_netlist(_one_of_each_kind()["custom"], 1.0)
    edited = edit(text)
    assert edited != text
    with pytest.raises(NetlistError, match=r"line \d+: the lines of custom cu differ from what its") as info:
        read_netlist(edited, "edited")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "line, words",
    [
        ("* analog element nozzle cu a=n b=m", ["nozzle", "with a kind of"]),
        ("* analog element leak lk a=m g=0.1 colour=red", ["leak has no field 'colour'"]),
        ("* analog element leak lk a=m g=1k", ["'1k' is not a number"]),
        ("* analog element leak lk a=m g=0.1 g=0.2", ["field g is given twice"]),
    ],
)
def test_a_bad_annotation_line_is_refused_naming_it(line, words):
    text = f"t\nIq 0 m DC 2\nCm m 0 0.06\n{line}\nBlk_0 m 0 I = (0.1*V(m))\n.tran 1m 1 uic\n.end\n"
    with pytest.raises(NetlistError) as info:
        read_netlist(text, "user.cir")
    message = str(info.value)
    assert message.startswith("user.cir line 4: ") and all(w in message for w in words), message
