"""Per-valve metrics of a circuit with two valves: the sequencer, built in Python.

A constant inflow fills a chamber; valve v1 opens into actuator act1, valve v2 from act1 into
actuator act2, which vents through a tube. ``Run.valve(name)`` is one valve's view (Delta p
over it, dome position, flow) and ``compute_metrics`` summarises it. Prints one line per valve.
Run: python3 examples/valve_metrics.py
"""

from analog.backends.simulate import simulate
from analog.circuit import Bellows, Chamber, Circuit, FlowSource, Profile, Tube, Valve
from analog.model.params import preset
from analog.results.metrics import compute_metrics

valve = preset("initial", damping=20.0)   # Table 1 with the damping b = 20 N s/mm
circuit = Circuit((
    FlowSource("qin", "chamber", Profile.constant(4.0)),   # SLPM
    Chamber("c0", "chamber", 0.06),                         # SLPM s/kPa
    Valve("v1", "chamber", "act1", valve),
    Bellows("act1", "act1", 0.3),                           # c0 = 0.3 SLPM s/kPa (c1 = 0: rigid)
    Valve("v2", "act1", "act2", valve),
    Bellows("act2", "act2", 0.1),
    Tube("vent", "act2", "atm", 2.0),                       # r = 2 kPa/SLPM
), title="sequencer")

run = simulate(circuit, 20.0, "scipy").raise_for_status()
for name in ("v1", "v2"):
    m = compute_metrics(run.valve(name), t_from_s=8.0)   # window 8 s to the end
    print(f"{name}: {m.mode}, {m.n_cycles} cycles, period {m.period_s:.2f} s, "
          f"Delta p max {m.dp_max_kpa:.1f} kPa, open {m.t_open_s:.3f} s per cycle")
print(f"act1 ends at {run.pressure('act1')[-1]:.1f} kPa, act2 at {run.pressure('act2')[-1]:.1f} kPa")
