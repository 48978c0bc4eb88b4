"""The 10 000-point compiled mode map from a fresh ``analog sweep`` process, end to end (Python's
start, the imports, the cache loads, the points, the table written), this checkout against
another one in interleaved rounds: what a user of the command line waits for.

The map is ``mode_map.py``'s large one (the modified model from the closed start, b 2-2000
N s/mm in 100 log steps x Q_in 1-40 SLPM in 100 steps, 30 s, rtol 1e-4, atol 1e-6), into a new
``--out`` folder each time. Both checkouts run on this machine's compile cache, warmed by one
run of each before the rounds (so that a layout or a valve's bounds the base keeps in another
form are kept before timing). Each round runs both, the order swapped every round; the ratio is
this checkout's wall time over the base's in the same round.

    git worktree add /tmp/base-tree <commit>
    python3 docs/benchmarks/fresh_map.py --base /tmp/base-tree --rounds 5
"""

from __future__ import annotations

import datetime
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import checkouts  # docs/benchmarks: this script's folder

MAP = ["sweep", "--model", "modified", "--start", "closed", "--duration", "30"]
MAP += ["--grid", "damping=2:2000:100:log", "--grid", "qin=1:40:100", "--backend", "compiled"]
MAP += ["--rtol", "1e-4", "--atol", "1e-6"]
POINTS = 10_000


def _run(tree: Path, out: Path) -> float:
    shutil.rmtree(out, ignore_errors=True)
    env = checkouts.env(tree)
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "analog.cli.main", *MAP, "--out", str(out)],
        cwd=tree,
        env=env,
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = checkouts.parser(__doc__, "fresh_map", 5)
    args = ap.parse_args(argv)
    trees = checkouts.trees(args.base)
    walls: dict[str, list[float]] = {k: [] for k in trees}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "map"
        for tree in trees.values():  # warm-up: each keeps what it keeps
            _run(tree, out)
        load = [os.getloadavg()[0]]
        for r in range(args.rounds):
            for k in list(trees) if r % 2 == 0 else list(trees)[::-1]:
                walls[k].append(_run(trees[k], out))
        load.append(os.getloadavg()[0])
    ratios = [a / b for a, b in zip(walls["this"], walls["base"])]
    report = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": "python3 docs/benchmarks/fresh_map.py " + " ".join(argv or sys.argv[1:]),
        "nproc": os.cpu_count(),
        "rounds": args.rounds,
        "load_1min": load,
        "this": checkouts.commit(trees["this"]),
        "base": checkouts.commit(trees["base"]),
        "cli": "analog " + " ".join(MAP) + " --out DIR",
        "wall_s": walls,
        "points_per_s": {k: POINTS / statistics.median(v) for k, v in walls.items()},
        "ratio_this_over_base": {"median": statistics.median(ratios), "range": [min(ratios), max(ratios)]},
    }
    Path(args.out_json).write_text(json.dumps(report, indent=2) + "\n")
    lo, hi = report["ratio_this_over_base"]["range"]
    lines = [
        "# The 10 000-point compiled map from a fresh process, against a base checkout",
        "",
        f"- Command: `{report['command']}`",
        f"- Date: {report['date']}; cores: {report['nproc']}; {args.rounds} rounds after a warm-up run of each, "
        f"order swapped every round; load (1 min) {load[0]:.1f} before, {load[1]:.1f} after",
        f"- this: `{report['this']}` (with the changes in the working tree, if any); base: `{report['base']}`",
        f"- The map: `{report['cli']}`",
        "",
        "| checkout | wall per round [s] | median [points/s] |",
        "|---|---|---:|",
    ]
    for k, v in walls.items():
        lines.append(f"| {k} | {', '.join(f'{w:.2f}' for w in v)} | {report['points_per_s'][k]:.0f} |")
    lines += [
        "",
        f"Wall time this/base in the same round: median {report['ratio_this_over_base']['median']:.2f} "
        f"(range {lo:.2f}-{hi:.2f}).",
    ]
    Path(args.out_md).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
