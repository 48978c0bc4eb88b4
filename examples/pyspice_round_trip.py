"""A circuit as a PySpice Circuit: extend it and simulate it through PySpice's own API, read the
valve's metrics, then read PySpice's deck back into a Circuit and run that in scipy.

Run: python3 examples/pyspice_round_trip.py
"""

from analog.backends.simulate import simulate
from analog.backends.spice.pyspice import (ngspice_shared, pyspice_deck, run_from_analysis, save_vectors, to_pyspice,
                                           transient_args)
from analog.circuit import single_valve_circuit
from analog.model.params import INITIAL, InitialState, ValveSystem
from analog.results.metrics import compute_metrics
from analog.scenes.reader import read_netlist

circuit = single_valve_circuit(ValveSystem(INITIAL, 4.0), InitialState.closed(INITIAL))
pc = to_pyspice(circuit)                     # a PySpice Circuit with the valve and element subcircuits
pc.R("leak", "chamber", pc.gnd, 100)         # the user's own element: a leak of 100 kPa/SLPM

# analog's ngspice instance: PySpice 1.5's own needs NGSPICE_LIBRARY_PATH on Debian, fails on
# ngspice 42+ and cannot share a process with analog's spice back end (docs/api.md)
simulator = pc.simulator(ngspice_shared=ngspice_shared())
simulator.save(save_vectors(circuit) + ["@rleak[i]"])
analysis = simulator.transient(**transient_args(6.0))      # 6 s, uic
run = run_from_analysis(analysis, circuit)
m = compute_metrics(run.valve("valve"))
print(f"PySpice: {m.mode}, period {m.period_s:.3f} s, Delta p max {m.dp_max_kpa:.1f} kPa, "
      f"leak flow at the end {float(analysis.internal_parameters['@rleak[i]'][-1]):.3f} SLPM")

deck = pyspice_deck(simulator, 6.0)          # the text PySpice sends to ngspice
back, duration, settings = read_netlist(deck, "pyspice deck")
print("read back:", ", ".join(f"{type(e).__name__} {e.name}" for e in back.elements))
r = simulate(back, duration, "scipy").raise_for_status()
ms = compute_metrics(r.valve("valve"))
print(f"scipy on the deck read back: {ms.mode}, period {ms.period_s:.3f} s, Delta p max {ms.dp_max_kpa:.1f} kPa")
