"""A circuit as a PySpice ``Circuit`` that a PySpice user extends and simulates with PySpice's own API.

``to_pyspice(circuit)`` carries, as raw SPICE text: the whole subcircuit library (valve.lib and
elements.lib, by default inline so that the deck runs anywhere later, or ``.include``d from a
folder the library is written to), the circuit's element lines exactly as the one netlist writer
writes them (``netlist.written``), the ``.ic`` of its control nodes and the solver ``.options``.
The analysis is PySpice's: ``simulator.transient(**transient_args(duration_s))`` (``uic``
always: these circuits have no operating point).

Running it through PySpice, two facts of PySpice 1.5 (docs/api.md says more):

- its own ngspice instance fails on ngspice 42 and newer (every stderr line that does not start
  with ``Warning:`` counts as failure, and ngspice prints ``Using SPARSE 1.3 ...``; PySpice issues
  379/392), looks for ``libngspice.so`` (Debian ships ``libngspice.so.0``), and cannot live in
  one process beside analog's (both declare ngspice's C API to cffi: "duplicate declaration of
  struct ngcomplex"). ``ngspice_shared()`` hands PySpice analog's instance, which has none of the
  three problems: ``circuit.simulator(ngspice_shared=ngspice_shared())``;
- ``simulator.save_internal_parameters`` drops its ``all`` (the deck is printed twice and the first
  print removes it), so save the vectors by name: ``simulator.save(save_vectors(circuit))``.

``run_from_analysis`` turns PySpice's analysis back into a ``Run``, so ``Run.valve`` and the
metrics read a PySpice run as any other. ``pyspice_deck`` is the text PySpice sends to ngspice for
a transient; ``analog.scenes.reader.read_netlist`` reads it back into a Circuit.
PySpice is imported only inside these functions (``import analog`` stays light).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from analog import __version__
from analog.backends.result import Run
from analog.backends.settings import SpiceSettings
from analog.backends.spice import library as lib
from analog.backends.spice.netlist import context, options_lines, probes, written
from analog.backends.spice.render import fmt
from analog.circuit.circuit import Circuit
from analog.model.checks import check_number
from analog.model.params import ParameterError

#: The library files ``to_pyspice(..., library_folder=...)`` writes and includes.
LIBRARY_FILES = ("valve.lib", "elements.lib")


def library_text() -> str:
    """Every subcircuit of the library (``library.library_subcircuits``), with a header that says
    what the analogue's units are."""
    head = [
        f"* softvalve-analog {__version__} subcircuit library (valve.lib and elements.lib):",
        "* node voltage = gauge pressure [kPa], current = flow [SLPM], 1 F = 1 SLPM*s/kPa,",
        "* dome position x [mm] = voltage of the valve's internal node dome.",
    ]
    return "\n".join(head + [""] + ["\n".join([t, ""]) for t in lib.library_subcircuits().values()])


def write_library(folder: str | Path) -> list[Path]:
    """Write ``valve.lib`` and ``elements.lib`` into ``folder`` (made if missing); their paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in zip(LIBRARY_FILES, (lib.valve_library(), lib.element_library())):
        path = folder / name
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
        paths.append(path)
    return paths


def circuit_lines(circuit: Circuit, settings: SpiceSettings = SpiceSettings()) -> list[str]:
    """The circuit's element lines as the netlist writer writes them, then its ``.ic`` line (the
    control nodes' values at t = 0) and the solver ``.options``; no subcircuits, analysis or
    ``.end``."""
    ctx = context(circuit)
    lines: list[str] = []
    ics: dict[str, float] = {}
    for e in circuit.elements:
        w = written(e, ctx)
        lines += w.lines
        ics.update(w.ics)
    if ics:
        lines.append(".ic " + " ".join(f"v({node})={fmt(v)}" for node, v in ics.items()))
    lines.append(options_lines(settings, 1.0)[0])  # the .options line; PySpice writes the .tran
    return lines


def to_pyspice(
    circuit: Circuit, settings: SpiceSettings = SpiceSettings(), *, library_folder: str | Path | None = None
):
    """A PySpice ``Circuit`` (``PySpice.Spice.Netlist.Circuit``) of ``circuit``, titled as it.

    It holds the library's subcircuits (every valve form, orifice, pinches, bellows), so PySpice
    elements added to it may use them too (``pc.X("v2", "valve_initial", "a", "b", bdamp=20)``),
    and ``settings``' ``.options``. ``library_folder``: write the library files there and
    ``.include`` them (PySpice writes absolute paths) instead of carrying the text inline; the
    deck then runs only while the files stay. Units: nodes in kPa, currents in SLPM, C in
    SLPM s/kPa, R in kPa/SLPM.
    """
    from PySpice.Spice.Netlist import Circuit as PyCircuit

    if not isinstance(circuit, Circuit):
        raise ParameterError(f"circuit: expected a Circuit, got {type(circuit).__name__}")
    pc = PyCircuit(circuit.title)
    raw = circuit_lines(circuit, settings)
    if library_folder is None:
        raw = [library_text()] + raw
    else:
        for path in write_library(library_folder):
            pc.include(str(path))
    pc.raw_spice = "\n".join(raw) + "\n"
    return pc


def transient_args(duration_s: float, settings: SpiceSettings = SpiceSettings()) -> dict:
    """Keyword arguments of PySpice's ``simulator.transient`` for a run of ``duration_s`` (s):
    the settings' TSTEP and TMAX (s), and ``use_initial_condition`` (``uic``, always)."""
    duration_s = check_number("duration_s", duration_s, positive=True)
    return {
        "step_time": settings.tstep_s,
        "end_time": duration_s,
        "max_time": settings.tmax_s,
        "use_initial_condition": True,
    }


def save_vectors(circuit: Circuit, saves: Sequence[str] | None = None) -> list[str]:
    """The SPICE vectors of the traces ``saves`` (None: node pressures, dome positions, valve
    flows), for ``simulator.save(...)``; add a PySpice element's own vectors to the list."""
    vectors = probes(circuit)
    return [vectors[s] for s in circuit.check_saves(saves)]


def ngspice_shared():
    """analog's ngspice shared-library instance (a PySpice ``NgSpiceShared``), for
    ``circuit.simulator(ngspice_shared=ngspice_shared())``: it judges ngspice's stderr by
    ``runner.error_lines`` (so ngspice 42+ runs), finds Debian's ``libngspice.so.0``, and is the
    process's only instance, so PySpice runs and analog's spice back end can alternate."""
    from analog.backends.spice.runner import NgspiceSession

    return NgspiceSession.get().shared


def pyspice_deck(simulator, duration_s: float, settings: SpiceSettings = SpiceSettings()) -> str:
    """The deck PySpice sends to ngspice for ``simulator.transient(**transient_args(...))``,
    without running it (PySpice prints the deck only while its analysis is set)."""
    from PySpice.Spice.Simulation import CircuitSimulation

    CircuitSimulation.transient(simulator, **transient_args(duration_s, settings))
    try:
        return str(simulator)
    finally:
        simulator.reset_analysis()


def _vector(analysis, spice_name: str) -> np.ndarray:
    """One vector of a PySpice analysis by its SPICE name (``v(node)`` or ``@dev[param]``)."""
    name = spice_name.lower()
    if name.startswith("v(") and name.endswith(")"):
        table, key = analysis.nodes, name[2:-1]
    else:
        table, key = analysis.internal_parameters, name
    if key not in table:
        raise ParameterError(
            f"the PySpice analysis has no vector {spice_name!r}: save it with "
            "simulator.save(save_vectors(circuit)) before the run"
        )
    return np.asarray(table[key], dtype=float)


def run_from_analysis(
    analysis, circuit: Circuit, saves: Sequence[str] | None = None, wall_s: float = float("nan")
) -> Run:
    """A ``Run`` (backend ``pyspice``) of the traces ``saves`` (None: the default saves) from a
    PySpice transient analysis of ``to_pyspice(circuit)``; ``wall_s``: the run's wall time (s)."""
    saves = circuit.check_saves(saves)
    vectors = probes(circuit)
    traces = {s: _vector(analysis, vectors[s]) for s in saves}
    return Run(
        "pyspice",
        np.asarray(analysis.time, dtype=float),
        traces,
        wall_s,
        valves={v.name: (v.inlet, v.outlet) for v in circuit.valves},
        circuit=circuit,
    )
