"""The compiled kernel's steps without numba's reference counts, against a base checkout: warm
kernel calls (``integrate``, ``integrate_stiff``) in one process, timed by the thread's CPU.

Why: ``perf`` on the 30 s oscillator's Rodas4 run put two thirds of its samples in numba's
``NRT_incref`` and ``NRT_decref`` (each an atomic instruction; about 250 a step: every array a
compiled function is passed is counted on entry and on exit, and a tuple of arrays on each
unpacking). The kernel's step loops and every function they call that makes no array, the
circuit's generated ones among them, are now compiled with the counting off (``kernel.uncounted``,
``codegen.UNCOUNTED``).

Runs: the 30 s oscillator's valve (initial model, Q_in 4 SLPM, b 20 N s/mm, 2 states, closed
start) by Dormand-Prince, Rodas4 and auto at rtol 1e-5 and 1e-4 (atol rtol / 100); the sequencer
scene (5 states, 2 valves) by Rodas4 at its own tolerances (rtol 1e-8, atol 1e-10) and by
Dormand-Prince and auto at rtol 1e-5. Each round runs one process per checkout (the order
swapped every round), each its own code (kernel and generated modules): 3 calls of each run to
warm up, then 15 timed calls, interleaved; the process reports each run's median and a hash of
its output points and counts, which must be equal in the two checkouts (the same numbers to the
bit). Two ratios: of the medians over the rounds (this / base), and this checkout's median over
the base's in the same round, its median and range over the rounds (the processes of a round
differ as much as the checkouts do on this shared host: the ratio of the medians is the steadier).
A first round, not counted, compiles what either checkout lacks.

    git worktree add /tmp/base-tree <commit>
    python3 docs/benchmarks/reference_counts.py --base /tmp/base-tree --rounds 7
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import checkouts  # docs/benchmarks: this script's folder

CHILD = """
import hashlib, json, statistics, time
import numpy as np
from analog.backends.compiled.backend import kernel_args, prepare
from analog.backends.compiled.records import KernelStats
from analog.backends.settings import CompiledSettings
from analog.circuit.single_valve import single_valve_circuit
from analog.scenes.scene import load_scene
from compare import cases as cs

case = cs.oscillator(30.0)
valve = single_valve_circuit(case.system, case.start)
scene = load_scene("sequencer")
own = scene.settings_of("compiled")
AUTO = -1  # kernel.AUTO
plan = [("oscillator", valve, 30.0, r, r / 100, m) for r in (1e-5, 1e-4) for m in ("dopri5", "rodas4", "auto")]
plan += [("sequencer", scene.circuit, scene.duration_s, own.rtol, own.atol, "rodas4")]
plan += [("sequencer", scene.circuit, scene.duration_s, 1e-5, 1e-7, m) for m in ("dopri5", "auto")]
calls = {}
for name, circuit, duration, rtol, atol, method in plan:
    p = prepare(circuit)
    args = kernel_args(p, duration, CompiledSettings(rtol=rtol, atol=atol), np.zeros(1, np.int64))
    if method == "dopri5":
        f = lambda p=p, a=args: p.module.integrate(*a, False)
    else:
        f = lambda p=p, a=args, s=(1 if method == "rodas4" else AUTO): p.module.integrate_stiff(*a, s)
    calls[f"{name}, {method}, rtol {rtol:g}"] = f
out = {}
for key, f in calls.items():
    for _ in range(3):
        t, y, stats, status, t_end = f()
    digest = hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in (t, y, stats))).hexdigest()[:16]
    c = KernelStats.from_array(stats)
    out[key] = {"digest": digest, "status": int(status), "steps": c.steps + c.rejected,
                "rosenbrock_steps": c.rosenbrock_steps, "times": []}
for _ in range(15):
    for key, f in calls.items():
        t0 = time.thread_time()
        f()
        out[key]["times"].append(time.thread_time() - t0)
for v in out.values():
    v["median_s"] = statistics.median(v.pop("times"))
print(json.dumps(out))
"""


def _child(tree: Path) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", CHILD], cwd=tree, env=checkouts.env(tree), capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)


def main(argv=None) -> int:
    ap = checkouts.parser(__doc__, "reference_counts", 7)
    args = ap.parse_args(argv)
    trees = checkouts.trees(args.base)
    for k in trees:  # compiles what is missing; not counted
        _child(trees[k])
    res, load = checkouts.interleaved(trees, args.rounds, _child)
    rows = {}
    for key, first in res["this"][0].items():
        base = res["base"][0][key]
        same = all(x[key]["digest"] == first["digest"] for x in res["this"] + res["base"])
        same = same and first["steps"] == base["steps"] and first["status"] == base["status"] == 0
        times = checkouts.compared([x[key]["median_s"] for x in res["this"]], [x[key]["median_s"] for x in res["base"]])
        rows[key] = {
            "same_points": same,
            "steps": first["steps"],
            "rosenbrock_steps": first["rosenbrock_steps"],
            "this_ns_per_step": 1e6 * times["this_ms"] / first["steps"],
            **times,
        }
    report = checkouts.report("reference_counts", argv, args.rounds, load, trees, rows)
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = [
        "# The compiled kernel's steps without reference counts, against a base checkout",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} rounds, one process per checkout "
        f"a round (order swapped every round), 15 calls of each run a process; thread CPU; load (1 min) "
        f"{load[0]:.1f} before, {load[1]:.1f} after",
        f"- this: `{report['this']}` (with the changes in the working tree, if any); base: `{report['base']}`",
        "",
        "| run | same points as base | tries (accepted + rejected; accepted Rodas4) | this [ms] | base [ms] "
        "| this per try [ns] | ratio of the medians this/base | ratio this/base per round (median, range) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for key, row in rows.items():
        lo, hi = row["ratio_range"]
        lines.append(
            f"| {key} | {'yes' if row['same_points'] else 'NO'} | {row['steps']} ({row['rosenbrock_steps']}) "
            f"| {row['this_ms']:.3f} | {row['base_ms']:.3f} | {row['this_ns_per_step']:.0f} "
            f"| {row['ratio_of_medians']:.2f} | {row['ratio']:.2f} ({lo:.2f}-{hi:.2f}) |"
        )
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
