"""The fold of limit cycles in damping (modified model) at the analysis's default tolerances
and 100x tighter, bisected to 1e-6 relative: the numbers of docs/robustness.md, "Grazing".

    PYTHONPATH=. python3 docs/benchmarks/grazing_folds.py 12:200:300 15:200:240 20:60:100

Each argument is Q_in:b_lo:b_hi[:rho] (SLPM, N s/mm; the stable cycle exists at b_lo, not at b_hi;
rho the Eq. 37 minimum-opening factor, default 0). The output of

    PYTHONPATH=. python3 docs/benchmarks/grazing_folds.py 8:700:1000 12:200:300 16:150:250 20:60:100 \
        15:200:240:0 15:220:260:0.25 15:250:300:0.5 15:500:600:0.75

is committed as docs/benchmarks/grazing_folds.md.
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
    print(f"rtol = atol = {default.rtol:g} (default) and {tight.rtol:g} (100x tighter); bisection to 1e-6 relative")
    print()
    print("| Q_in (SLPM) | rho | default | 100x tighter | relative difference | wall (s) |")
    print("|---|---:|---:|---:|---:|---:|")
    for arg in argv:
        q, lo, hi, *rest = (float(v) for v in arg.split(":"))
        rho = rest[0] if rest else 0.0
        valve = preset("modified", rho=rho) if rho else preset("modified")
        t0 = time.perf_counter()
        b = [cycle_fold(ValveSystem(valve, q), "damping", lo, hi, st, rel_tol=1e-6)
             for st in (default, tight)]
        print(f"| {q:g} | {rho:g} | {b[0]:.7g} | {b[1]:.7g} | {abs(b[0] - b[1]) / b[1]:.2g} | "
              f"{time.perf_counter() - t0:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
