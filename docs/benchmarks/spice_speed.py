"""ngspice on the 30 s oscillator (initial model, Q_in 4 SLPM, b 20 N s/mm, closed start): the
netlist of commit 7b77848 ("before") against today's ("after"), at the ``balanced`` and
``accurate`` presets, warm, in one process.

"before" is rendered by the package as it was at 7b77848, checked out with ``git archive``
into a temporary folder and asked for its ``system_netlist`` in a subprocess; "after" by this
package. Both texts then run in this process's ngspice (``NgspiceSession.run``: load, run and
fetch, timed with ``perf_counter``) and read back through the same probes, so only the netlist
differs. Rounds are interleaved (order rotated each round); ratios are medians of per-round
ratios, for the wall time, for the process's CPU time over the same call (``process_time``,
ngspice's thread included: less sensitive than the wall to other jobs on the shared cores) and
for ngspice's own "Total analysis time". Errors: worst of period
and peaks against a DOP853 reference (rtol 1e-13) over the second half, as in the work-precision
study (compare/errors.py).

    PYTHONPATH=. python3 docs/benchmarks/spice_speed.py --rounds 7     # from the checkout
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
REPO = HERE.parents[1]
BEFORE = "7b77848"
PRESETS = ("balanced", "accurate")

#: Run in the old package's folder: prints its netlist of the case at one preset.
OLD_NETLIST = ("import sys; from analog.backends.presets import solver_preset;"
               "from analog.backends.spice.netlist import system_netlist;"
               "from analog.model.params import InitialState, ValveSystem, preset;"
               "s = ValveSystem(preset('initial', damping=20.0), 4.0);"
               "sys.stdout.write(system_netlist(s, InitialState.closed(s.valve), 30.0, solver_preset(sys.argv[1]).settings['spice']))")


def old_netlists(commit: str) -> dict[str, str]:
    """Preset -> the netlist the package at ``commit`` writes for the case."""
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(REPO), "archive", commit, "analog"], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=archive, check=True)
        return {p: subprocess.run([sys.executable, "-c", OLD_NETLIST, p], cwd=tmp, check=True, capture_output=True,
                                  text=True, env={**os.environ, "PYTHONPATH": tmp}).stdout for p in PRESETS}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--out-json", default=str(HERE / "spice_speed.json"))
    ap.add_argument("--out-md", default=str(HERE / "spice_speed.md"))
    args = ap.parse_args(argv)
    from analog.backends.presets import solver_preset
    from analog.backends.result import Run
    from analog.backends.spice.netlist import probes, system_netlist
    from analog.backends.spice.runner import NgspiceSession
    from analog.circuit.single_valve import single_valve_circuit
    from compare import cases as cs
    from compare.errors import errors, headline
    from compare.reference import reference

    case = cs.oscillator(30.0)
    circuit = single_valve_circuit(case.system, case.start)
    saves = circuit.default_saves()
    vectors = probes(circuit)
    valves = {v.name: (v.inlet, v.outlet) for v in circuit.valves}
    ref = reference(case.system, case.start, case.duration_s, case.t_from_s, case.t_to_s)
    after = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], check=True, capture_output=True,
                           text=True).stdout.strip()
    old = old_netlists(BEFORE)
    texts = {}
    for p in PRESETS:
        texts[f"before {p}"] = old[p]
        texts[f"after {p}"] = system_netlist(case.system, case.start, case.duration_s, solver_preset(p).settings["spice"])
        assert texts[f"before {p}"] != texts[f"after {p}"], "the old package wrote today's netlist"
    session = NgspiceSession.get()

    def run(name: str) -> tuple[Run, float, float, float, int]:
        t0, c0 = time.perf_counter(), time.process_time()
        data, stats = session.run(texts[name], [vectors[s] for s in saves])
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        return (Run("spice", data["time"], {s: data[vectors[s]] for s in saves}, wall, valves=valves),
                wall, cpu, stats.analysis_s, stats.accepted_steps)

    err, steps = {}, {}
    for name in texts:   # warm-up, and the error of each
        r, _, _, _, steps[name] = run(name)
        err[name] = headline(errors(r, case.system.valve, ref.features, ref.dense, case.t_from_s, case.t_to_s),
                             ref.features.mode)
    names = list(texts)
    wall = {n: [] for n in names}
    cpu = {n: [] for n in names}
    analysis = {n: [] for n in names}
    for k in range(args.rounds):
        for n in names[k % len(names):] + names[:k % len(names)]:
            _, w, c, a, _ = run(n)
            wall[n].append(w)
            cpu[n].append(c)
            analysis[n].append(a)

    def ratio(times, p):
        per_round = [b / a for a, b in zip(times[f"after {p}"], times[f"before {p}"])]
        return {"median": statistics.median(per_round), "min": min(per_round), "max": max(per_round)}

    ratios = {p: {"wall": ratio(wall, p), "cpu": ratio(cpu, p), "analysis": ratio(analysis, p)} for p in PRESETS}
    med = {n: statistics.median(v) for n, v in wall.items()}
    med_cpu = {n: statistics.median(v) for n, v in cpu.items()}
    med_analysis = {n: statistics.median(v) for n, v in analysis.items()}
    report = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
              "nproc": os.cpu_count(), "rounds": args.rounds, "before": BEFORE, "after": after, "ngspice": session.version,
              "command": "PYTHONPATH=. python3 docs/benchmarks/spice_speed.py " + " ".join(argv or sys.argv[1:]),
              "median_wall_s": med, "median_cpu_s": med_cpu, "median_analysis_s": med_analysis, "accepted_steps": steps, "error": err,
              "ratios_before_over_after": ratios, "wall_s": wall, "cpu_s": cpu, "analysis_s": analysis}
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = ["# ngspice: netlist speed on the 30 s oscillator", "",
             f"- Command: `{report['command']}`",
             f"- Date: {report['date']}; cores: {report['nproc']}; ngspice {session.version}; "
             f"{args.rounds} interleaved rounds after a warm-up, one process",
             f"- before: the netlist of commit {BEFORE}; after: the checkout's (HEAD {after})", "",
             "| netlist | median wall [ms] | median CPU [ms] | median ngspice analysis [ms] | accepted steps "
             "| error (period, peaks) |", "|---|---:|---:|---:|---:|---:|"]
    for n in names:
        lines.append(f"| {n} | {med[n] * 1e3:.1f} | {med_cpu[n] * 1e3:.1f} | {med_analysis[n] * 1e3:.1f} | "
                     f"{steps[n]} | {err[n]:.2e} |")

    def cell(r):
        return f"{r['median']:.2f}x ({r['min']:.2f}..{r['max']:.2f})"

    lines += ["", "before / after: median of per-round ratios (range over rounds)", "",
              "| preset | wall | CPU | ngspice analysis |", "|---|---:|---:|---:|"]
    lines += [f"| {p} | {cell(r['wall'])} | {cell(r['cpu'])} | {cell(r['analysis'])} |" for p, r in ratios.items()]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
