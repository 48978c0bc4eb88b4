"""The fold of limit cycles in damping (modified model) at the analysis's default tolerances
and 100x tighter, bisected to 1e-6 relative: the numbers of docs/robustness.md, "Grazing".

    PYTHONPATH=. python3 docs/benchmarks/grazing_folds.py 12:200:300 15:200:240 20:60:100

Each argument is Q_in:b_lo:b_hi (SLPM, N s/mm; the stable cycle exists at b_lo, not at b_hi).
Run on a checkout before the grazing search (PYTHONPATH pointing at it) for the "before" columns.
"""

from __future__ import annotations

import sys
import time

from analog.analysis.bifurcation import cycle_fold
from analog.analysis.trajectory import FlowSettings
from analog.model.params import ValveSystem, preset


def main(argv: list[str]) -> int:
    default = FlowSettings()
    tight = FlowSettings(rtol=default.rtol / 100, atol=default.atol / 100)
    print("| Q_in (SLPM) | default | 100x tighter | relative difference | wall (s) |")
    print("|---|---:|---:|---:|---:|")
    for arg in argv:
        q, lo, hi = (float(v) for v in arg.split(":"))
        t0 = time.perf_counter()
        b = [cycle_fold(ValveSystem(preset("modified"), q), "damping", lo, hi, st, rel_tol=1e-6)
             for st in (default, tight)]
        print(f"| {q:g} | {b[0]:.7g} | {b[1]:.7g} | {abs(b[0] - b[1]) / b[1]:.2g} | "
              f"{time.perf_counter() - t0:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
