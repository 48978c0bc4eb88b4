"""Plot a run with matplotlib: the chamber pressure and the dome position, two back ends overlaid.

The figure goes into a temporary folder (printed), never into the repository. A scene has its
own figure, ``analog.scenes.plot.plot_scene(scene, results)`` (PNG bytes). Run:
python3 examples/plot.py
"""

import tempfile
from pathlib import Path

from analog.backends.simulate import simulate
from analog.circuit import single_valve_circuit
from analog.model.params import INITIAL, InitialState, ValveSystem
from analog.results.plots import pyplot

plt = pyplot()   # matplotlib's pyplot on the Agg back end, as every figure of the package: no display needed

system = ValveSystem(INITIAL, 4.0)   # Q_in = 4 SLPM into C0 = 0.06
circuit = single_valve_circuit(system, InitialState.closed(INITIAL))

fig, (ax_p, ax_x) = plt.subplots(2, 1, sharex=True, figsize=(7, 4.5))
for backend, style in (("spice", "-"), ("scipy", "--")):
    run = simulate(circuit, 5.0, backend).raise_for_status()
    ax_p.plot(run.t_s, run.pressure("chamber"), style, label=backend)
    ax_x.plot(run.t_s, run.traces["x(valve)"], style, label=backend)
ax_p.set_ylabel("p(chamber) [kPa]")
ax_x.set_ylabel("x(valve) [mm]")
ax_x.set_xlabel("t [s]")
ax_p.legend()
out = Path(tempfile.mkdtemp(prefix="softvalve-plot-")) / "single_valve.png"
fig.savefig(out, dpi=100)
print(f"wrote {out}")
