"""What each orifice gas law costs ngspice: the circuit of ``equivalence.gas_circuit`` (a supply
ramped to 250 kPa feeding a 100 mL chamber through a 0.8 mm orifice, venting through a 0.6 mm
one; choked while the supply is high) with each law, default ngspice settings, wall time of the
whole ``simulate`` call in interleaved rounds; the ratios are medians of per-round ratios
against the incompressible law.

    python3 docs/benchmarks/gas_spice_cost.py --rounds 5
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
LAWS = ("incompressible", "mean_density", "choked")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out-json", default=str(HERE / "gas_spice_cost.json"))
    ap.add_argument("--out-md", default=str(HERE / "gas_spice_cost.md"))
    args = ap.parse_args(argv)
    from analog.backends.simulate import simulate
    from analog.studies.equivalence import gas_circuit

    circuits = {law: gas_circuit(law) for law in LAWS}
    points = {}
    for law, (circuit, duration) in circuits.items():   # warm-up
        points[law] = len(simulate(circuit, duration, "spice").raise_for_status().t_s)
    times = {law: [] for law in LAWS}
    for k in range(args.rounds):
        for law in LAWS[k % 3:] + LAWS[:k % 3]:
            circuit, duration = circuits[law]
            t0 = time.perf_counter()
            simulate(circuit, duration, "spice").raise_for_status()
            times[law].append(time.perf_counter() - t0)
    ratios = {law: statistics.median(a / b for a, b in zip(times[law], times["incompressible"])) for law in LAWS}
    report = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "nproc": os.cpu_count(), "rounds": args.rounds,
              "command": "python3 docs/benchmarks/gas_spice_cost.py " + " ".join(argv or sys.argv[1:]),
              "median_s": {law: statistics.median(v) for law, v in times.items()}, "ratio": ratios,
              "time_points": points}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = ["# What each orifice gas law costs ngspice (equivalence.gas_circuit, 5 s)", "",
             f"- Command: `{report['command']}`",
             f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} interleaved rounds, medians", "",
             "| law | median wall [s] | time points | against incompressible |", "|---|---:|---:|---:|"]
    lines += [f"| {law} | {report['median_s'][law]:.3f} | {points[law]} | {ratios[law]:.2f}x |" for law in LAWS]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
