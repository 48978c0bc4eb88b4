"""The circuit's functions passed to an integrator as machine-code addresses (``circuit_code._Address``,
how a call passes them now) against numba dispatchers (how it passed them before), in one process:
``integrate_stiff`` (auto) on the 30 s oscillator (initial model, Q_in 4 SLPM, b 20 N s/mm,
closed start, rtol 1e-5, atol 1e-7) and on 1 us of model time, which is the call's own cost.

Rounds interleave the two ways (the order swapped every round); each round times a batch of
calls of each (200 of 1 us, 20 of 30 s) and keeps the mean per call; the report gives the medians
over the rounds, their difference and the median of the per-round ratios. Both ways give the same
runs to the bit (checked before the rounds).

    python3 docs/benchmarks/call_addresses.py --rounds 21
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

import numpy as np

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=21)
    ap.add_argument("--out-json", default=str(HERE / "call_addresses.json"))
    ap.add_argument("--out-md", default=str(HERE / "call_addresses.md"))
    args = ap.parse_args(argv)
    from analog.backends.compiled import circuit_code, kernel
    from analog.backends.compiled.backend import kernel_args, prepare, run_kernel
    from analog.backends.settings import CompiledSettings
    from analog.circuit.single_valve import single_valve_circuit
    from compare import cases as cs

    case = cs.oscillator(30.0)
    settings = CompiledSettings(rtol=1e-5, atol=1e-7)
    p = prepare(single_valve_circuit(case.system, case.start))
    run_kernel(p, 30.0, settings)  # compiles or loads everything
    functions = circuit_code._functions_of(p.module, "integrate_stiff")
    ways = {"dispatchers": functions, "addresses": circuit_code._addresses(functions, "integrate_stiff")}
    entry = circuit_code.entry(p.module.kernel, "integrate_stiff")
    lengths = {"1 us of model time": (1e-6, 200), "30 s oscillator": (30.0, 20)}
    calls = {n: kernel_args(p, d, settings) + (kernel.AUTO,) for n, (d, _) in lengths.items()}
    for n, a in calls.items():
        runs = [entry(*f, *a) for f in ways.values()]
        assert all(np.array_equal(x, y) for x, y in zip(runs[0][:3], runs[1][:3])), n
    times: dict[str, dict[str, list[float]]] = {n: {w: [] for w in ways} for n in lengths}
    load = [os.getloadavg()[0]]
    for r in range(args.rounds):
        for n, (_, repeats) in lengths.items():
            for w in list(ways) if r % 2 == 0 else list(ways)[::-1]:
                f, a = ways[w], calls[n]
                t0 = time.perf_counter()
                for _ in range(repeats):
                    entry(*f, *a)
                times[n][w].append((time.perf_counter() - t0) / repeats)
    load.append(os.getloadavg()[0])
    rows = {}
    for n, t in times.items():
        d, a = statistics.median(t["dispatchers"]), statistics.median(t["addresses"])
        rows[n] = {
            "dispatchers_us": 1e6 * d,
            "addresses_us": 1e6 * a,
            "difference_us": 1e6 * (d - a),
            "ratio": statistics.median(x / y for x, y in zip(t["addresses"], t["dispatchers"])),
        }
    report = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": "python3 docs/benchmarks/call_addresses.py " + " ".join(argv or sys.argv[1:]),
        "nproc": os.cpu_count(),
        "rounds": args.rounds,
        "load_1min": load,
        "rows": rows,
        "times_s": times,
    }
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = [
        "# An integrator's call with the circuit's functions as addresses or as dispatchers",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} interleaved rounds in one process; "
        f"load (1 min) {load[0]:.1f} before, {load[1]:.1f} after",
        "- `integrate_stiff` (auto) called directly with the kernel's arguments; the same runs to the bit either way",
        "",
        "| call | dispatchers, median [us] | addresses, median [us] | difference [us] | addresses / dispatchers |",
        "|---|---:|---:|---:|---:|",
    ]
    for n, row in rows.items():
        lines.append(
            f"| {n} | {row['dispatchers_us']:.1f} | {row['addresses_us']:.1f} | {row['difference_us']:.1f} | "
            f"{row['ratio']:.3f} |"
        )
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
