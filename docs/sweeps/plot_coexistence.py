"""docs/sweeps/coexistence.png from the two mode maps of the modified model.

    python docs/sweeps/plot_coexistence.py
"""

from pathlib import Path

from analog.results.files import write_atomic
from analog.studies.sweep import read_table
from analog.studies.sweep_plot import plot_two_starts

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    _, closed = read_table(HERE / "modified-closed" / "points.csv")
    _, equilibrium = read_table(HERE / "modified-equilibrium" / "points.csv")
    png = plot_two_starts(closed, equilibrium, "damping", "q_in_slpm", ("closed start", "equilibrium start"),
                          "modified model, 30 s ngspice runs: two starts")
    write_atomic(HERE / "coexistence.png", png)
    print(f"wrote {HERE / 'coexistence.png'}")
