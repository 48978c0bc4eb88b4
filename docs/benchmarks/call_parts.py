"""Where the time of one compiled call goes, on the 30 s oscillator (initial model, Q_in 4 SLPM,
b 20 N s/mm, closed start, rtol 1e-5, atol 1e-7: the loosest setting within 1e-4), warm, in one
process, parts measured in interleaved rounds (medians):

- the whole ``simulate_valve`` call, and its parts: making the circuit, preparing it (laws,
  assembled ODE, arrays), the kernel called directly and through ``interruptible``, which keeps
  Ctrl-C working (on the main thread, a watcher thread setting the stop flag on SIGINT; it
  handed each call to a kernel thread until that cost 2 ms a call on a loaded host; that hand-off,
  ``on_kernel_thread``, is measured beside it), the traces;
- (the kernel with the field inlined against the field called, once measured here, is now
  ``first_compile.py``'s run table: the integrators are compiled once per installation and call
  each circuit's field through a function pointer).

    python3 docs/benchmarks/call_parts.py --rounds 21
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=21)
    ap.add_argument("--out-json", default=str(HERE / "call_parts.json"))
    ap.add_argument("--out-md", default=str(HERE / "call_parts.md"))
    args = ap.parse_args(argv)
    from analog.backends.compiled.backend import interruptible, prepare, run_kernel
    from analog.backends.compiled.interrupt import on_kernel_thread
    from analog.backends.settings import CompiledSettings
    from analog.backends.simulate import simulate_valve
    from analog.circuit.single_valve import single_valve_circuit
    from compare import cases as cs

    case = cs.oscillator(30.0)
    settings = CompiledSettings(rtol=1e-5, atol=1e-7)
    circuit = single_valve_circuit(case.system, case.start)
    p = prepare(circuit)
    t, y = run_kernel(p, 30.0, settings)[:2]
    saves = circuit.check_saves(None)
    parts = {
        "whole simulate_valve call": lambda: simulate_valve(case.system, case.start, 30.0, "compiled",
                                                            settings={"compiled": settings}),
        "circuit (single_valve_circuit)": lambda: single_valve_circuit(case.system, case.start),
        "prepare a new circuit (laws, ODE, arrays)": lambda: prepare(single_valve_circuit(case.system, case.start)),
        "kernel, direct": lambda: run_kernel(p, 30.0, settings),
        "kernel, through interruptible": lambda: interruptible(lambda control: run_kernel(p, 30.0, settings, control)),
        "kernel, on the kernel thread (the hand-off before)": lambda: on_kernel_thread(
            lambda control: run_kernel(p, 30.0, settings, control)),
        "traces": lambda: {n: p.ode.trace(n, t, y) for n in saves},
    }
    for fn in parts.values():
        fn()
    times = {n: [] for n in parts}
    names = list(parts)
    for k in range(args.rounds):
        for n in names[k % len(names):] + names[:k % len(names)]:
            t0 = time.perf_counter()
            parts[n]()
            times[n].append(time.perf_counter() - t0)
    direct = times["kernel, direct"]
    watched = statistics.median(a - b for a, b in zip(times["kernel, through interruptible"], direct))
    thread = statistics.median(a - b for a, b in zip(times["kernel, on the kernel thread (the hand-off before)"], direct))
    report = {"date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
              "nproc": os.cpu_count(), "rounds": args.rounds,
              "command": "python3 docs/benchmarks/call_parts.py " + " ".join(argv or sys.argv[1:]),
              "load_avg_1min": os.getloadavg()[0],
              "median_ms": {n: 1e3 * statistics.median(v) for n, v in times.items()},
              "interruptible_overhead_ms": 1e3 * watched, "kernel_thread_overhead_ms": 1e3 * thread}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = ["# One compiled call, part by part (30 s oscillator, rtol 1e-5)", "",
             f"- Command: `{report['command']}`",
             f"- Date: {report['date']}; cores: {report['nproc']}; load (1 min) {report['load_avg_1min']:.1f}; "
             f"{args.rounds} interleaved rounds, medians", "",
             "| part | median [ms] |", "|---|---:|"]
    lines += [f"| {n} | {v:.3f} |" for n, v in report["median_ms"].items()]
    lines += ["", f"Against the direct call (medians of per-round differences): interruptible adds {1e3 * watched:.3f} ms "
              f"a call, the hand-off to the kernel thread (how interruptible ran a call before) {1e3 * thread:.3f} ms."]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
