"""Circuit netlists without ngspice: what goes in (only the effects asked for), what stays out
(user text), and the generated element library being current."""

import re

import pytest

from analog.model import physics as ph
from analog.circuit import Bellows, Chamber, Circuit, FlowSource, Orifice, Pinch, PressureSource, Profile, Tube, Valve
from analog.backends.spice.library import LIBRARY_FILE, controlled_valve_subcircuit, element_library
from analog.scenes.scene import load_scene
from analog.backends.spice.library import NETLIST_DIR, valve_subcircuit
from analog.backends.spice.netlist import circuit_netlist
from analog.model.params import MODIFIED, ParameterError, preset


def _single(valve=None, **valve_kw):
    v = valve or preset("initial")
    return Circuit(
        (
            FlowSource("qin", "chamber", Profile.constant(4.0)),
            Chamber("c0", "chamber", 0.06),
            Valve("valve", "chamber", "atm", v, **valve_kw),
        )
    )


def _element_lines(netlist: str) -> list[str]:
    """Top-level element lines (outside .subckt blocks)."""
    out, inside = [], False
    for line in netlist.splitlines():
        if line.startswith(".subckt"):
            inside = True
        elif line.startswith(".ends"):
            inside = False
        elif not inside and line and not line.startswith(("*", ".")):
            out.append(line)
    return out


def test_free_venting_valve_has_no_outlet_node_and_constant_inflow_is_dc():
    text = circuit_netlist(_single(), 10.0)
    lines = _element_lines(text)
    assert lines == [
        "Iqin 0 chamber DC 4",
        "Cc0 chamber 0 0.06 ic=0",
        "xvalve chamber valve_initial_vent b0=12 h0=9.2 ks=29000000 kr=360000000 xopen=1 psi=10 ci=4.5 "
        "sinf=0.7 bdamp=20 rho=0 sqeps=0.001 x0=-9.2",
    ]
    assert "PWL" not in text and "valve_modified" not in text and "orifice" not in text
    assert "V(inlet,outlet)" not in text  # the _vent form reads V(inlet): no derivative w.r.t. ground
    assert text.count(".subckt") == 1


def test_only_requested_vectors_are_saved():
    text = circuit_netlist(_single(), 10.0, saves=["p(chamber)", "x(valve)"])
    assert re.findall(r"^\.save .*$", text, re.M) == [".save v(chamber) v(xvalve.dome)"]


def test_unknown_trace_is_refused():
    with pytest.raises(ParameterError, match="unknown trace"):
        circuit_netlist(_single(), 10.0, saves=["p(nowhere)"])


def test_damping_pulse_adds_only_the_damping_port():
    sched = Profile.pulse(20.0, 1e4, 20.0, 30.0, 1e-3)
    text = circuit_netlist(_single(preset("modified"), damping=sched), 60.0)
    lines = _element_lines(text)
    assert lines[0] == "Iqin 0 chamber DC 4"
    assert lines[2] == "Vvalve__b valve__b 0 PWL(0 20 20 20 20.001 10000 30 10000 30.001 20)"
    assert lines[3].startswith("xvalve chamber valve__b valve_modified_bctl_vent ")
    assert "pgain" not in text and "Bpush" not in text and text.count(".subckt") == 1


def test_everything_on_switches_every_effect_on():
    text = circuit_netlist(_single(), 10.0, lean=False)
    assert "Iqin 0 chamber PWL(0 4)" in text
    assert "valve_initial_bctl_push" in text and "Vvalve__out valve__out 0 DC 0" in text
    assert re.search(r"^\.save all ", text, re.M)


def test_controlled_variant_is_the_plain_dome_law_with_bdamp_as_a_port():
    """The _bctl variant's dome line, with V(bctl) read back as the parameter, is the dome line
    of netlist.valve_subcircuit: the valve law is not written a second time."""
    plain = {ln.split()[0]: ln for ln in valve_subcircuit(MODIFIED).splitlines()}
    variant = {ln.split()[0]: ln for ln in controlled_valve_subcircuit(MODIFIED, True, True).splitlines()}
    damping = ph.P["damping"].name
    assert variant["Bdome"].replace("V(bctl)", damping) == plain["Bdome"]
    assert variant["Bflow"] == plain["Bflow"]
    params = [ln for ln in valve_subcircuit(MODIFIED).splitlines() if ln.startswith(".param")]
    assert params and params == [
        ln for ln in controlled_valve_subcircuit(MODIFIED, True, True).splitlines() if ln.startswith(".param")
    ]  # bdamp is never folded into a constant
    assert variant["Bpush"] == "Bpush 0 dome I = V(pgain)*(V(ptarget) - V(dome))"


def test_element_library_file_is_current():
    """netlists/elements.lib is generated; regenerate with `analog scenes --write-lib`."""
    assert (NETLIST_DIR / LIBRARY_FILE).read_text() == element_library()


def test_every_element_kind_renders():
    """Golden lines of every element; the tube's capacitance on the node of the pressure-
    dependent bellows is folded into the bellows (ngspice cannot hold a capacitor in parallel
    with the bellows' pressure source)."""
    sched = Profile(((0.0, 0.3), (1.0, 30.0), (2.0, 0.3)))
    c = Circuit(
        (
            PressureSource("supply", "src", Profile(((0.0, 0.0), (1.0, 50.0)))),
            Orifice("o1", "src", "a", 0.5),
            Chamber("ca", "a", 0.05),
            Tube("t1", "a", "b", 2.0, 0.01),
            Bellows("act", "b", 0.05, 0.001),
            Pinch("p1", "b", "atm", sched, "orifice"),
        )
    )
    lines = _element_lines(circuit_netlist(c, 5.0))
    assert lines == [
        "Vsupply src 0 PWL(0 0 1 50)",
        "Xo1 src a orifice r=0.5 sqeps=0.001",
        "Cca a 0 0.05 ic=0",
        "Rt1 a b 2",
        "Ct1_a a 0 0.005 ic=0",
        "Xact b bellows c0=0.055 c1=0.001 p0=0",  # the tube's half volume at b folded in
        "Vp1__r p1__r 0 PWL(0 0.3 1 30 2 0.3)",
        "Xp1 b 0 p1__r pinch_orifice sqeps=0.001",
    ]


@pytest.mark.parametrize("bad", ["a\n.control", "shell rm", "Valve", "x;y", "v__1", "1v", "a" * 30, ""])
def test_names_are_checked_against_the_strict_pattern(bad):
    with pytest.raises(ParameterError, match="not a valid name"):
        Chamber(bad, "n1", 0.06)
    with pytest.raises(ParameterError, match="not a valid name"):
        Chamber("c1", bad, 0.06)


def test_values_must_be_numbers():
    with pytest.raises(ParameterError, match="expected a number"):
        Chamber("c1", "n1", "0.06 ic=0\n.control")
    with pytest.raises(ParameterError, match="must be finite"):
        Tube("t1", "n1", "atm", float("inf"))


def test_title_with_a_line_break_is_refused():
    with pytest.raises(ParameterError, match="title"):
        Circuit((FlowSource("q", "n", Profile.constant(1.0)), Chamber("c", "n", 0.1)), title="ok\n.control")


def test_node_without_capacitance_is_refused_by_name():
    with pytest.raises(ParameterError, match="node tube .*no capacitance"):
        Circuit(
            (
                FlowSource("q", "n", Profile.constant(1.0)),
                Chamber("c", "n", 0.1),
                Valve("v", "n", "tube", preset("initial")),
                Tube("t", "tube", "atm", 1.0),
            )
        )


def test_scene_netlists_hold_only_their_effects():
    """Each built-in scene's lean netlist: PWL only where the scene has a profile or an event,
    control ports only for the events it declares."""
    expect = {  # scene -> (PWL sources, valve variant suffix)
        "pinch-damping": (1, "_bctl"),
        "sweep-from-regulation": (1, ""),
        "original-valve": (3, "_push"),
        "pinch-tube": (1, ""),
        "sequencer": (0, ""),
    }
    for name, (n_pwl, suffix) in expect.items():
        scene = load_scene(name)
        text = circuit_netlist(scene.circuit, scene.duration_s, scene.settings_of("spice"), scene.saves)
        assert text.count("PWL(") == n_pwl, name
        for v in scene.circuit.valves:
            line = next(ln for ln in _element_lines(text) if ln.startswith(f"x{v.name} "))
            vent = "_vent" if v.outlet == "atm" else ""
            assert f" valve_{'modified' if v.valve.piecewise else 'initial'}{suffix}{vent} " in line, name
        saves = re.search(r"^\.save (.*)$", text, re.M).group(1).split()
        assert len(saves) == len(scene.saves), name


def test_a_misspelt_node_is_named_with_its_likely_meaning():
    from analog.model.params import ParameterError

    with pytest.raises(ParameterError, match="node actt: only t connects to it; did you mean 'act'"):
        Circuit(
            (
                FlowSource("q", "act", Profile.constant(1.0)),
                Chamber("c", "act", 0.1),
                Tube("t", "act", "actt", 1.0, 0.01),
            )
        )
