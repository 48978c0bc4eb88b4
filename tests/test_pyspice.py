"""A circuit as a PySpice Circuit: extended and simulated through PySpice's own API, and its
deck read back through the netlist reader to the same circuit (the round trip of docs/api.md)."""

import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from analog.backends.simulate import simulate
from analog.backends.spice.library import library_subcircuits
from analog.backends.spice.netlist import circuit_netlist
from analog.backends.spice.pyspice import (
    ngspice_shared,
    pyspice_deck,
    run_from_analysis,
    save_vectors,
    to_pyspice,
    transient_args,
)
from analog.circuit import Circuit, Chamber, FlowSource, Orifice, Profile, Tube, Valve, single_valve_circuit
from analog.model.params import INITIAL, InitialState, ParameterError, ValveSystem
from analog.results.metrics import compute_metrics
from analog.scenes.reader import NetlistError, read_netlist
from analog.scenes.scene import load_scene

ROOT = Path(__file__).resolve().parent.parent
#: a PySpice run against the scipy back end on the circuit read back from its deck: peaks of a
#: relaxation oscillation on different time points (as tests/test_circuit_reader.py)
PEAK_KPA = 0.5
DURATION_S = 6.0


def _valve_circuit() -> Circuit:
    s = ValveSystem(INITIAL, 4.0)
    return single_valve_circuit(s, InitialState.closed(s.valve))


def _extended(circuit: Circuit):
    """What a PySpice user does: add a leak of their own (a resistor, a tube in analog's terms)
    from the chamber to the atmosphere, through PySpice's API."""
    pc = to_pyspice(circuit)
    pc.R("leak", "chamber", pc.gnd, 100)
    return pc


def _element_lines(netlist: str) -> list[str]:
    return [ln for ln in netlist.splitlines()[1:] if ln[:1].isalpha()]


def test_the_pyspice_circuit_holds_the_library_and_the_writers_lines():
    circuit = load_scene("sequencer").circuit
    text = str(to_pyspice(circuit))
    assert text.startswith(f".title {circuit.title}\n")
    for name, block in library_subcircuits().items():
        assert block in text, name
    subckt_lines = {ln for block in library_subcircuits().values() for ln in block.splitlines()}
    ours, theirs = (
        [ln for ln in _element_lines(t) if ln not in subckt_lines] for t in (circuit_netlist(circuit, 1.0), text)
    )
    assert theirs == ours and len(ours) == len(circuit.elements)


@pytest.mark.spice
def test_a_pyspice_user_extends_and_simulates_it_through_pyspice_and_reads_the_metrics():
    circuit = _valve_circuit()
    pc = _extended(circuit)
    sim = pc.simulator(ngspice_shared=ngspice_shared())
    sim.save(save_vectors(circuit) + ["@rleak[i]"])
    analysis = sim.transient(**transient_args(DURATION_S))
    run = run_from_analysis(analysis, circuit)
    m = compute_metrics(run.valve("valve"), circuit.element("valve").valve)
    assert m.mode == "oscillation"
    leak = np.asarray(analysis.internal_parameters["@rleak[i]"])
    assert leak == pytest.approx(run.pressure("chamber") / 100, rel=1e-6, abs=1e-9)  # Ohm's law, SLPM

    # the same deck read back, run in scipy: the same oscillation with the leak
    back, duration, settings = read_netlist(pyspice_deck(sim, DURATION_S), "pyspice deck")
    assert back.element("leak") == Tube("leak", "chamber", "atm", 100.0)
    r = simulate(back, duration, "scipy").raise_for_status()
    ms = compute_metrics(r.valve("valve"), back.element("valve").valve)
    assert ms.mode == "oscillation"
    assert ms.dp_max_kpa == pytest.approx(m.dp_max_kpa, abs=PEAK_KPA)
    assert ms.dp_min_kpa == pytest.approx(m.dp_min_kpa, abs=PEAK_KPA)
    # and PySpice runs alternate with analog's spice back end in one process (one ngspice instance)
    assert simulate(back, 1.0, "spice").ok
    assert float(sim.transient(**transient_args(1.0)).time[-1]) == pytest.approx(1.0)


@pytest.mark.spice
@pytest.mark.parametrize("scene", ["sequencer", "pinch-tube", "pinch-damping", "original-valve"])
def test_the_pyspice_deck_reads_back_to_the_same_circuit(scene):
    """Every built-in kind the writer has a form for, control nodes (pinch, damping schedule)
    included, through PySpice's own deck and back."""
    from tests.test_circuit_reader import _plain

    sc = load_scene(scene)
    sim = to_pyspice(sc.circuit, sc.settings_of("spice")).simulator(ngspice_shared=ngspice_shared())
    back, duration, settings = read_netlist(pyspice_deck(sim, sc.duration_s, sc.settings_of("spice")), "pyspice deck")
    assert duration == sc.duration_s and settings == sc.settings_of("spice")
    assert {e.name: _plain(e) for e in back.elements} == {e.name: _plain(e) for e in sc.circuit.elements}
    assert {n: back.p0(n) for n in back.nodes} == {n: sc.circuit.p0(n) for n in sc.circuit.nodes}


@pytest.mark.spice
def test_a_valve_added_through_pyspice_uses_the_library_and_reads_back():
    c = Circuit(
        (
            FlowSource("q", "a", Profile.constant(2.0)),
            Chamber("ca", "a", 0.05),
            Orifice("o", "a", "b", 0.5),
            Chamber("cb", "b", 0.05),
            Tube("t", "b", "atm", 2.0),
        )
    )
    pc = to_pyspice(c)
    pc.X("v2", "valve_initial", "b", pc.gnd, bdamp=30)  # a valve of the user's, parameters as in valve.lib
    back, _, _ = read_netlist(pyspice_deck(pc.simulator(ngspice_shared=ngspice_shared()), 1.0), "deck")
    assert back.element("v2") == Valve("v2", "b", "atm", INITIAL.with_overrides(damping=30.0))


@pytest.mark.spice
def test_the_library_can_be_included_from_a_folder(tmp_path):
    pc = to_pyspice(_valve_circuit(), library_folder=tmp_path / "lib")
    text = pyspice_deck(pc.simulator(ngspice_shared=ngspice_shared()), 1.0)
    assert f".include {(tmp_path / 'lib' / 'valve.lib').resolve()}" in text and ".subckt" not in text
    back, _, _ = read_netlist(text, "deck", tmp_path)
    assert back.elements == _valve_circuit().elements


@pytest.mark.spice
@pytest.mark.parametrize(
    "edit, message",
    [
        (
            lambda t: t.replace("Bq a b I = V(a,b)/", "Bq a b I = 2*V(a,b)/", 1),
            "subckt orifice differs from the library",
        ),
        (
            lambda t: t.replace(".subckt orifice", ".subckt orifice2", 1).replace(
                ".ends orifice\n", ".ends orifice2\n", 1
            ),
            "'orifice2' is not a subcircuit of valve.lib",
        ),
        (lambda t: t.replace(".ends orifice\n", "\n", 1), ".subckt orifice has no .ends before"),
        (lambda t: t.replace(".ends valve_modified_bctl_push_vent\n", "\n", 1), ".subckt without .ends"),
    ],
)
def test_an_inline_subcircuit_other_than_the_librarys_is_refused(edit, message):
    text = pyspice_deck(to_pyspice(_valve_circuit()).simulator(ngspice_shared=ngspice_shared()), 1.0)
    with pytest.raises(NetlistError, match=re.escape(message)):
        read_netlist(edit(text), "edited")


@pytest.mark.spice
def test_a_vector_that_was_not_saved_is_named():
    circuit = _valve_circuit()
    sim = to_pyspice(circuit).simulator(ngspice_shared=ngspice_shared())
    sim.save(["v(chamber)"])
    analysis = sim.transient(**transient_args(0.1))
    with pytest.raises(ParameterError, match=r"no vector 'v\(xvalve.dome\)'.*save_vectors"):
        run_from_analysis(analysis, circuit)


@pytest.mark.spice
def test_pyspice_s_own_ngspice_instance_on_this_ngspice():
    """What docs/api.md says of PySpice 1.5's own instance: it needs NGSPICE_LIBRARY_PATH on Debian
    (only libngspice.so.0), runs this deck on ngspice < 42, and cannot share the process with
    analog's spice back end. In a subprocess: one ngspice library per process."""
    from analog.backends.spice.runner import library_path

    code = textwrap.dedent("""
        import sys
        from analog.backends.simulate import simulate
        from analog.backends.spice.pyspice import to_pyspice, transient_args
        from analog.circuit import single_valve_circuit
        from analog.model.params import INITIAL, InitialState, ValveSystem
        s = ValveSystem(INITIAL, 4.0)
        c = single_valve_circuit(s, InitialState.closed(s.valve))
        sim = to_pyspice(c).simulator()
        print("ngspice", sim.ngspice.ngspice_version)
        a = sim.transient(**transient_args(1.0))
        print("pyspice ran to", float(a.time[-1]))
        try:
            simulate(c, 1.0, "spice")
        except Exception as exc:
            print("then analog:", type(exc).__name__, exc)
    """)
    env = {"PATH": "/usr/bin:/bin", "HOME": str(Path.home()), "PYTHONPATH": str(ROOT)}
    without = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env, cwd=ROOT
    )
    if "cannot load library 'libngspice.so'" not in without.stderr:
        pytest.skip("libngspice.so exists here: PySpice's default name is found")
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
        env={**env, "NGSPICE_LIBRARY_PATH": library_path()},
    )
    version = int(re.search(r"ngspice (\d+)", out.stdout).group(1))
    if version >= 42:
        pytest.skip(f"ngspice {version}: PySpice 1.5's own instance is expected to fail here (issues 379/392)")
    assert "pyspice ran to 1.0" in out.stdout, out.stderr[-2000:]
    assert re.search(r"then analog: CDefError .*duplicate declaration of struct ngcomplex", out.stdout), out.stdout
