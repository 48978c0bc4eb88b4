"""A compiled run of a circuit already run in this process (a study's repeats, a scene's runs),
this checkout against another one: the whole ``simulate_valve`` call on the 30 s oscillator
(initial model, Q_in 4 SLPM, b 20 N s/mm, closed start, rtol 1e-5, atol 1e-7: the loosest
setting within 1e-4), and the same call for 1 ms of model time, which is the call's cost beside
the integration.

Each round runs one process per checkout (the order swapped every round): 5 calls to warm up,
then 31 timed calls of each length, interleaved; the process reports their medians. The ratio
is this checkout's over the base's in the same round; medians over the rounds.

    git worktree add /tmp/base-tree <commit>
    python3 docs/benchmarks/repeat_call.py --base /tmp/base-tree --rounds 9
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import checkouts  # docs/benchmarks: this script's folder


CHILD = """
import json, statistics, time
from analog.backends.settings import CompiledSettings
from analog.backends.simulate import simulate_valve
from compare import cases as cs
case = cs.oscillator(30.0)
s = {"compiled": CompiledSettings(rtol=1e-5, atol=1e-7)}
calls = {d: (lambda d=d: simulate_valve(case.system, case.start, d, "compiled", settings=s)) for d in (30.0, 1e-3)}
for _ in range(5):
    for f in calls.values():
        f().raise_for_status()
times = {d: [] for d in calls}
for _ in range(31):
    for d, f in calls.items():
        t0 = time.perf_counter()
        f()
        times[d].append(time.perf_counter() - t0)
print(json.dumps({str(d): statistics.median(v) for d, v in times.items()}))
"""


def _child(tree: Path) -> dict:
    env = checkouts.env(tree)
    out = subprocess.run([sys.executable, "-c", CHILD], cwd=tree, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def main(argv=None) -> int:
    ap = checkouts.parser(__doc__, "repeat_call", 9)
    args = ap.parse_args(argv)
    trees = checkouts.trees(args.base)
    res, load = checkouts.interleaved(trees, args.rounds, _child)
    rows = {}
    for d, label in (("30.0", "30 s oscillator"), ("0.001", "1 ms of model time")):
        rows[label] = checkouts.compared([x[d] for x in res["this"]], [x[d] for x in res["base"]])
    report = checkouts.report("repeat_call", argv, args.rounds, load, trees, rows)
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lines = [
        "# A compiled run of a circuit run before in the process, against a base checkout",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} rounds, one process per checkout "
        f"a round (order swapped every round); load (1 min) {load[0]:.1f} before, {load[1]:.1f} after",
        f"- this: `{report['this']}` (with the changes in the working tree, if any); base: `{report['base']}`",
        "",
        "| whole `simulate_valve` call | this, median [ms] | base, median [ms] | ratio this/base (median, range) |",
        "|---|---:|---:|---:|",
    ]
    for label, row in rows.items():
        lo, hi = row["ratio_range"]
        lines.append(
            f"| {label} | {row['this_ms']:.3f} | {row['base_ms']:.3f} | {row['ratio']:.2f} ({lo:.2f}-{hi:.2f}) |"
        )
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
