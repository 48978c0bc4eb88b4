"""Build the paper's single valve from elements and run it in each back end.

A constant inflow of 4 SLPM fills a chamber (C0 = 0.06 SLPM s/kPa) that vents through one
valve (initial model, Table 1) to the atmosphere; every back end should report the same
relaxation oscillation. Prints one line per back end. Run: python3 examples/build_and_run.py
"""

from analog.backends.simulate import simulate
from analog.circuit import Chamber, Circuit, FlowSource, Profile, Valve
from analog.model.params import INITIAL
from analog.results.metrics import compute_metrics

circuit = Circuit((
    FlowSource("in", "chamber", Profile.constant(4.0)),    # SLPM from the atmosphere into node "chamber"
    Chamber("chamber", "chamber", 0.06),                   # SLPM s/kPa
    Valve("valve", "chamber", "atm", INITIAL),             # inlet, outlet; the dome starts at rest (x = -h0)
), title="single valve from elements")

for backend in ("spice", "scipy", "compiled"):
    run = simulate(circuit, 10.0, backend).raise_for_status()   # 10 s of simulated time
    m = compute_metrics(run.valve("valve"))              # over the last half; valve parameters from the run
    print(f"{backend:8s} {m.mode}: period {m.period_s:.3f} s, Delta p {m.dp_min_kpa:.1f} to "
          f"{m.dp_max_kpa:.1f} kPa, {len(run.t_s)} points in {run.wall_s:.2f} s")
