"""What a compiled run keeps beside the compiled code (``backends/compiled/run_cache``): a circuit
is made and validated without sympy, its canonical text is exact, the layout rebuilt from an
entry is the assembled ODE's (states, constants, inputs, every trace), and an entry that cannot
be read is ignored. (That a run with a kept layout loads no sympy: tests/test_import_sets.py.)"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from analog.backends.compiled import run_cache
from analog.backends.ode.assemble import assemble
from analog.circuit import (
    KINDS,
    Actuator,
    Bellows,
    Chamber,
    CheckValve,
    Circuit,
    Custom,
    FlowSource,
    Leak,
    Orifice,
    Pinch,
    PressureSource,
    Profile,
    RoundOrifice,
    RoundTube,
    Tube,
    Valve,
    single_valve_circuit,
)
from analog.circuit.symbols import CircuitSymbols
from analog.model.law_constants import OPEN
from analog.model.params import INITIAL, MODIFIED, InitialState, ValveSystem
from analog.scenes.scene import builtin_scenes

#: at least one element of every kind, with the variants that change where capacitance sits
ELEMENTS = (
    FlowSource("q", "n", 2.0),
    PressureSource("ps", "s", Profile(((0.0, 5.0), (1.0, 8.0)))),
    Chamber("c", "n"),
    Chamber("cv", "m", volume_ml=50.0, process="adiabatic"),
    Bellows("b", "m", 0.02, 1e-4),
    Actuator("act", "k", ((0.0, 10.0), (10.0, 14.0), (20.0, 20.0))),
    Orifice("o", "n", "m", 4.0),
    RoundOrifice("ro", "s", "n", 0.8, cd=0.7),
    Tube("t0", "m", "atm", 3.0),
    Tube("tc", "n", "k", 2.0, c=0.01),
    Tube("ta", "k", "atm", 2.0, c=0.01),
    RoundTube("rt", "m", "k", 2.0, 300.0, volume=True),
    RoundTube("rt0", "k", "atm", 2.0, 300.0),
    Pinch("p", "n", "atm", Profile(((0.0, 1.0), (2.0, 9.0)))),
    Leak("l", "m", 0.01),
    CheckValve("cv1", "k", "atm", 2.0, 0.1),
    Custom("cu", "n", "atm", "g * sign(dp) * abs(dp)**1.5", {"g": 0.01}),
    Valve("v", "n", "atm", INITIAL),
)


def test_every_kind_declares_the_nodes_its_laws_put_capacitance_on():
    assert {e.KIND for e in ELEMENTS} == set(KINDS)
    s = CircuitSymbols({"s": Profile.constant(5.0)})
    for e in ELEMENTS:
        assert e.capacitance_nodes() == tuple(n for n, _ in e.laws(s).capacitances), e.name


def test_making_and_keying_a_circuit_loads_no_sympy():
    code = (
        "import sys\n"
        "from analog.circuit import single_valve_circuit\n"
        "from analog.model.params import INITIAL, InitialState, ValveSystem\n"
        "from analog.backends.compiled import run_cache\n"
        "c = single_valve_circuit(ValveSystem(INITIAL, 4.0), InitialState.closed(INITIAL))\n"
        "assert run_cache.entry_path(c) is not None\n"
        "print(sorted(k for k in sys.modules if k.split('.')[0] in ('sympy', 'scipy')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_a_circuit_without_capacitance_is_still_refused_where_it_is_made():
    with pytest.raises(Exception, match="has no capacitance"):
        Circuit((FlowSource("q", "n", 1.0), Orifice("o", "n", "atm", 2.0)))


def _valve(qin=4.0, damping=None):
    valve = INITIAL if damping is None else dataclasses.replace(INITIAL, damping=damping)
    return single_valve_circuit(ValveSystem(valve, qin), InitialState.closed(valve))


def test_the_canonical_text_is_equal_exactly_for_equal_circuits():
    assert run_cache.circuit_text(_valve()) == run_cache.circuit_text(_valve())
    texts = {run_cache.circuit_text(c) for c in (_valve(), _valve(qin=4.000000000000001), _valve(damping=21.0))}
    assert len(texts) == 3  # one ulp of Q_in is another circuit
    assert run_cache.entry_path(_valve()) == run_cache.entry_path(_valve())
    # a law given as a sympy expression is not keyed (its text is not this cache's to write)
    import sympy as sp

    dp = sp.Symbol("dp", real=True)
    custom = Circuit((FlowSource("q", "n", 1.0), Chamber("c", "n"), Custom("cu", "n", "atm", 0.1 * dp)))
    assert run_cache.circuit_text(custom) is None and run_cache.entry_path(custom) is None


def _circuits():
    yield "single valve, modified", single_valve_circuit(ValveSystem(MODIFIED, 15.0), InitialState(3.0, 0.5))
    for scene in builtin_scenes():
        yield scene.name, scene.circuit


@pytest.mark.parametrize("name, circuit", list(_circuits()), ids=[n for n, _ in _circuits()])
def test_the_kept_layout_is_the_assembled_ode(name, circuit):
    ode = assemble(circuit)
    code0 = sum(1 << j for j, b in enumerate(ode.initial_branches()) if b == OPEN)
    entry = json.loads(json.dumps(run_cache.layout(ode, code0)))  # through the file's JSON
    kept = run_cache.cached_ode(circuit, entry)
    assert kept.state_names == ode.state_names and kept.valve_names == ode.valve_names
    assert kept.y0.tolist() == ode.y0.tolist() and kept.constants == ode.constants
    assert kept.switch_index == ode.switch_index and kept.x_open_mm == ode.x_open_mm and kept.code0 == code0
    assert [p.points for p in kept.inputs] == [p.points for p in ode.inputs]
    # every trace on states that cross each valve's x_open, both branches taken
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 3.0, 64)
    y = np.empty((len(ode.state_names), len(t)))
    for i, sname in enumerate(ode.state_names):
        y[i] = rng.uniform(-1.0, 1.0, len(t)) * 3.0 + (1.0 if sname.startswith("x(") else 20.0)
    for trace in circuit.trace_names():
        np.testing.assert_allclose(kept.trace(trace, t, y), ode.trace(trace, t, y), rtol=1e-13, atol=0, err_msg=trace)


def test_an_entry_that_cannot_be_read_is_ignored(tmp_path, monkeypatch):
    monkeypatch.setenv("SOFTVALVE_CACHE_DIR", str(tmp_path))
    circuit = _valve()
    path = run_cache.entry_path(circuit)
    path.parent.mkdir(parents=True)
    ode = assemble(circuit)
    good = dict(run_cache.layout(ode, 0), module="softvalve_circuit_0000")
    for text in (
        "{not json",
        json.dumps({"module": "softvalve_circuit_0000"}),  # torn, or another layout
        json.dumps(good),  # its module is gone
        json.dumps(dict(good, module="os")),
    ):  # not a generated module
        path.write_text(text)
        assert run_cache.load(circuit) is None


def test_an_entry_is_read_once_a_process_for_its_folder(tmp_path, monkeypatch):
    # a study runs one circuit many times: its entry file is read on the first run only, each
    # run gets the layout with its own circuit, and another cache folder is another entry
    monkeypatch.setattr(run_cache, "_READ", {})
    monkeypatch.setenv("SOFTVALVE_CACHE_DIR", str(tmp_path / "a"))
    circuit = _valve()
    path = run_cache.entry_path(circuit)
    path.parent.mkdir(parents=True)
    name = "softvalve_circuit_read_once_test"
    (tmp_path / "a" / f"{name}.py").write_text("")
    path.write_text(json.dumps(dict(run_cache.layout(assemble(circuit), 0), module=name)))
    module, first = run_cache.load(circuit)
    path.unlink()
    again = _valve()
    module2, second = run_cache.load(again)
    assert module2 is module and second.circuit is again and first.circuit is circuit
    assert second.state_names == first.state_names and not second.y0.flags.writeable  # shared: read-only
    monkeypatch.setenv("SOFTVALVE_CACHE_DIR", str(tmp_path / "b"))
    assert run_cache.load(again) is None
    run_cache.LOADED.pop(name, None)
    sys.modules.pop(name, None)


def test_the_entries_are_bounded(tmp_path, monkeypatch):
    monkeypatch.setattr(run_cache, "MAX_ENTRIES", 8)
    for i in range(9):
        (tmp_path / f"{i}.json").write_text("{}")
        os.utime(tmp_path / f"{i}.json", (1000 + i, 1000 + i))
    run_cache.bound_entries(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{i}.json" for i in range(2, 9)]  # the oldest quarter gone


@pytest.mark.compiled
def test_the_shared_kernel_is_named_by_its_code(tmp_path, monkeypatch):
    # the integrators are compiled once for all circuits from a copy of kernel.py: a changed
    # kernel, records.py (whose status codes numba folds into the machine code) or numba is
    # another module, never another kernel's machine code; the entries' key covers the same code
    from pathlib import Path

    from analog.backends.compiled import kernel
    from analog.backends.compiled.circuit_code import kernel_name, shared_kernel

    names = {kernel_name(*parts) for parts in (("k", "r", "1"), ("k2", "r", "1"), ("k", "r2", "1"), ("k", "r", "2"))}
    assert len(names) == 4 and kernel_name("k", "r", "1") in names
    monkeypatch.setenv("SOFTVALVE_CACHE_DIR", str(tmp_path))
    assert Path(shared_kernel().__file__).read_text() == Path(kernel.__file__).read_text()
    digest = run_cache.code_digest()
    run_cache.code_digest.cache_clear()
    try:
        monkeypatch.setattr(run_cache, "_CODE", tuple(c for c in run_cache._CODE if c != "backends/compiled"))
        assert run_cache.code_digest() != digest  # the kernel's folder is part of the entries' key
    finally:
        run_cache.code_digest.cache_clear()
