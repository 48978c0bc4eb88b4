"""The compiled back end against scipy's default and ngspice's ``balanced`` preset on the 30 s
oscillator (initial model, Q_in 4 SLPM, b 20 N s/mm, closed start), warm, in one process.

Rounds are interleaved (compiled, scipy, spice, order rotated each round); each run is timed
with ``perf_counter`` around ``simulate_valve`` (set-up, run and traces: what a user waits for);
the ratios are medians of per-round ratios. Errors: worst of period and peaks against a DOP853
reference (rtol 1e-13) over the second half, as in the work-precision study. Cold costs: a fresh
process with an empty compile cache (compile + run), and a fresh process with the cache filled
(load + run), each from the outside.

    python3 docs/benchmarks/compiled_speed.py --rounds 7
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

COLD = ("import time; t0 = time.perf_counter();"
        "from analog.model.params import ValveSystem, preset, InitialState;"
        "from analog.backends.simulate import simulate_valve;"
        "from analog.backends.presets import solver_preset;"
        "s = ValveSystem(preset('initial', damping=20.0), 4.0);"
        "t1 = time.perf_counter();"
        "simulate_valve(s, InitialState.closed(s.valve), 30.0, 'compiled', settings={'compiled': solver_preset('accurate').settings['compiled']}).raise_for_status();"
        "print(time.perf_counter() - t1)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--out-json", default=str(HERE / "compiled_speed.json"))
    ap.add_argument("--out-md", default=str(HERE / "compiled_speed.md"))
    args = ap.parse_args(argv)
    from analog.backends.presets import solver_preset
    from analog.backends.settings import CompiledSettings, ScipySettings
    from analog.backends.simulate import simulate_valve
    from compare import cases as cs
    from compare.errors import errors, headline
    from compare.reference import reference

    case = cs.oscillator(30.0)
    ref = reference(case.system, case.start, case.duration_s, case.t_from_s, case.t_to_s)
    runs = {
        "compiled accurate": lambda: simulate_valve(case.system, case.start, 30.0, "compiled",
                                                    settings={"compiled": solver_preset("accurate").settings["compiled"]}),
        "compiled balanced": lambda: simulate_valve(case.system, case.start, 30.0, "compiled",
                                                    settings={"compiled": solver_preset("balanced").settings["compiled"]}),
        # the target point: the loosest tolerance whose error is <= 1e-4
        "compiled rtol 1e-5": lambda: simulate_valve(case.system, case.start, 30.0, "compiled",
                                                     settings={"compiled": CompiledSettings(rtol=1e-5, atol=1e-7)}),
        "compiled rodas4 rtol 1e-6": lambda: simulate_valve(case.system, case.start, 30.0, "compiled",
                                                            settings={"compiled": CompiledSettings(
                                                                rtol=1e-6, atol=1e-8, method="rodas4")}),
        "scipy default": lambda: simulate_valve(case.system, case.start, 30.0, "scipy",
                                                settings={"scipy": ScipySettings()}),
        "spice balanced": lambda: simulate_valve(case.system, case.start, 30.0, "spice",
                                                 settings={"spice": solver_preset("balanced").settings["spice"]}),
    }
    err = {}
    for name, fn in runs.items():   # warm-up, and the error of each
        r = fn().raise_for_status()
        err[name] = headline(errors(r, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s),
                             ref.features.mode)
    names = list(runs)
    times = {n: [] for n in names}
    load = [os.getloadavg()[0]]
    for k in range(args.rounds):
        order = names[k % len(names):] + names[:k % len(names)]
        for n in order:
            t0 = time.perf_counter()
            runs[n]().raise_for_status()
            times[n].append(time.perf_counter() - t0)
    load.append(os.getloadavg()[0])
    med = {n: statistics.median(v) for n, v in times.items()}
    ratios = {f"{b} / {a}": statistics.median([tb / ta for ta, tb in zip(times[a], times[b])])
              for a in ("compiled accurate", "compiled rtol 1e-5", "compiled balanced")
              for b in ("scipy default", "spice balanced")}
    cold = []
    for fresh_cache in (True, False):
        with tempfile.TemporaryDirectory() as tmp:
            env = dict(os.environ)
            if fresh_cache:
                env["SOFTVALVE_CACHE_DIR"] = tmp
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", COLD], env=env, check=True, capture_output=True, text=True)
            cold.append({"cache": "empty" if fresh_cache else "filled", "process_s": time.perf_counter() - t0,
                         "first_call_s": float(out.stdout.strip().splitlines()[-1])})
    report = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "nproc": os.cpu_count(), "rounds": args.rounds, "command": "python3 docs/benchmarks/compiled_speed.py "
              + " ".join(argv or sys.argv[1:]), "load_avg_1min": load, "median_wall_s": med, "error": err, "ratios": ratios,
              "times_s": times, "cold": cold}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = ["# Compiled back end: speed on the 30 s oscillator", "",
             f"- Command: `{report['command']}`", f"- Date: {report['date']}; cores: {report['nproc']}; "
             f"{args.rounds} interleaved rounds after a warm-up, one process; load (1 min) "
             f"{load[0]:.1f} before the rounds, {load[1]:.1f} after", "",
             "| run | median wall [ms] | error (period, peaks) |", "|---|---:|---:|"]
    for n in names:
        lines.append(f"| {n} | {med[n] * 1e3:.1f} | {err[n]:.1e} |")
    lines += ["", "| ratio (median of per-round ratios) | value |", "|---|---:|"]
    lines += [f"| {k} | {v:.0f}x |" for k, v in ratios.items()]
    lines += ["", "| fresh process, compile cache | first compiled call [s] | whole process [s] |", "|---|---:|---:|"]
    lines += [f"| {c['cache']} | {c['first_call_s']:.2f} | {c['process_s']:.2f} |" for c in cold]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
